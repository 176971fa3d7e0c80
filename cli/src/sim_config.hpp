#pragma once
// The simulation config (TOML): particles, material, integration, sampling, quasi-static
// thresholds and the programme of element tests. docs/config.md documents every key.
#include <string>
#include <vector>

#include "demcal/dem/generate.hpp"
#include "demcal/dem/programme.hpp"
#include "demcal/dem/protocol.hpp"
#include "demcal/dem/system.hpp"

namespace demcal::cli {

struct QuasiStaticThresholds {
  double max_inertial_number = 1e-3;
  double max_kinetic_ratio = 1e-2;  // E_kin / E_el
  double min_p_star = 1e-5;         // states below this p* (unjammed) are not checked
};

struct SimulationConfig {
  std::string source;   // file name, or "<embedded quick.toml>"
  std::string text;     // the config as given
  dem::GasOptions gas;  // gas.seed: the first of `seeds`
  // Seeds of the replicas: the programme runs once from the random gas of each (one entry: one
  // run, test names as they are; several: every test and snapshot is prefixed "s<seed>.").
  std::vector<std::uint64_t> seeds{1};
  dem::SystemOptions system;
  dem::SamplingOptions sampling;
  QuasiStaticThresholds quasi_static;
  dem::ProgrammeOptions programme;
};

// Parses and validates; throws ConfigError naming file, line, key, value and what is allowed.
SimulationConfig parse_simulation_config(const std::string& text, const std::string& source);
SimulationConfig load_simulation_config(const std::string& path);

// The programme's test plans (t_c of the smallest pair sets the rates given as `_tc`), checked:
// test names are unique and every test starts from a snapshot an earlier test makes. Throws
// ConfigError naming the config. With several seeds, the programme of each replica in turn.
std::vector<dem::TestPlan> build_test_plans(const SimulationConfig& config);

// examples/quick.toml, compiled into the binary.
const std::string& embedded_quick_config();

}  // namespace demcal::cli
