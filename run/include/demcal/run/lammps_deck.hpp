#pragma once
// `demcal export lammps`: the programme of a config as LAMMPS input decks (docs/scale-out.md).
//
// The export walks the config's test plans. The box of a strain stage moves independently of the
// particles (dem::strain_stage_path()), so every strain stage becomes an exact number of steps of
// `fix deform ... trate` and every snapshot crossing an exact step; relaxations become `fix halt`
// on demcal's criterion. Every test is its own input deck that starts from the data file of its
// start snapshot, and dumps id, radius, x, v at demcal's sample points, which `demcal import
// lammps` (lammps_import.hpp) measures back into records.
#include <cstddef>
#include <cstdint>
#include <filesystem>

#include "demcal/run/sim_config.hpp"

namespace demcal::run::lammps {

struct ExportSummary {
  std::size_t tests = 0;
  std::size_t particles = 0;
  double dt = 0.0;
};

// Writes into the folder `dir` (which exists; files of an earlier export are overwritten): the
// copy of the config, the gas's data file, the model's commands, one deck per test, run.sh and,
// last, the manifest (lammps_manifest.hpp). `thin`: dump every thin-th of demcal's sample points.
// A test or snapshot name that is not a record name is a std::logic_error (the config reader
// refuses them); a file that cannot be written a std::runtime_error naming it.
ExportSummary write_export(const SimulationConfig& config, const std::filesystem::path& dir,
                           std::int64_t thin);

}  // namespace demcal::run::lammps
