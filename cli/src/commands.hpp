#pragma once
// Each subcommand of the demcal executable registers itself on the CLI11 application through one
// of these functions; main.cpp calls them all. Only cli/ parses command-line options.
#include <CLI/CLI.hpp>

namespace demcal::cli {

// `demcal smoke`: a short DEM run (gas, isotropic compression, relaxation) that prints the
// measurements; the main job until `demcal run` exists.
void add_smoke_command(CLI::App& app);

// and write the series the DEM records as CSV.

}  // namespace demcal::cli
