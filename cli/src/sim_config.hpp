#pragma once
// cli's names for the simulation config (demcal/run/sim_config.hpp, docs/config.md).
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
