#pragma once
// cli's names for the simulation config (demcal/run/sim_config.hpp, docs/config.md).
// Only the fuzz targets (tests/fuzz/entry_points.cpp, lammps_entry.cpp) include this header; cli/
// names run:: and common:: itself. It goes when they do too.
#include "demcal/run/sim_config.hpp"
#include "errors.hpp"

namespace demcal::cli {

using run::build_test_plans;
using run::FitSetting;
using run::load_simulation_config;
using run::parse_simulation_config;
using run::QuasiStaticThresholds;
using run::SimulationConfig;

}  // namespace demcal::cli
