#pragma once
// `demcal import lammps`: the dumps of a run of exported decks (lammps_deck.hpp) measured back
// into standard records (docs/scale-out.md). Each dumped state is rebuilt as a dem::System and
// sampled with dem::make_sample(), the code run_test() samples with, so every standard column is
// measured by demcal.
#include <filesystem>

#include "demcal/records/record.hpp"

namespace demcal::run::lammps {

// The records of the export folder `dir` after run.sh: the run's header from the copied config
// (the engine, LAMMPS's version and host, the decks' time step), and per test the samples at the
// dumped sample points, the snapshots and the groups. Prints one line per test on stdout and the
// relaxations that did not meet their tolerance as warnings on stderr (also stored in the test's
// "warnings"). A folder, manifest or dump that does not match the config and its export, or a
// malformed one: ConfigError naming the file (and line, frame or step) and what was expected.
records::RunRecord import_export(const std::filesystem::path& dir);

}  // namespace demcal::run::lammps
