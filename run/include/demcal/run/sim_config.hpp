#pragma once
// The simulation config (TOML): particles, material, contact model, integration, sampling,
// quasi-static thresholds and the programme of element tests. docs/config.md documents every key.
#include <string>
#include <vector>

#include "demcal/dem/generate.hpp"
#include "demcal/dem/programme.hpp"
#include "demcal/dem/protocol.hpp"
#include "demcal/dem/system.hpp"
#include "demcal/records/record.hpp"

namespace demcal::run {

// [quasi_static]: stored in the records (RunHeader::quasi_static), the default of fit and report.
using QuasiStaticThresholds = records::QuasiStaticThresholds;

// One key of the config's [fit] table: the option of `demcal fit` of that name (underscores for
// the dashes of --max-inertial-number), checked and applied by fit_options.hpp, the table of the
// command line, so that config and command line share one set of options and checks.
struct FitSetting {
  std::string key;                  // as written in the config
  std::string location;             // "CONFIG:LINE" of the value, for messages
  std::vector<std::string> values;  // the value as command-line text; an array: one per element
  bool is_array = false;
  bool is_boolean = false;  // true or false (the values "true" / "false")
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
  std::vector<FitSetting> fit;  // [fit], in the config's order; `demcal run` fits with them
};

// Parses and validates; throws ConfigError naming file, line, key, value and what is allowed.
SimulationConfig parse_simulation_config(const std::string& text, const std::string& source);
SimulationConfig load_simulation_config(const std::string& path);

// The config's contact time t_c: that of the contact model over the pairs its radius
// distribution allows (dem::contact_time_step(), docs/theory.md, "Pair oscillator and
// dimensionless groups"); pi sqrt(m_red / k) of the smallest pair for the frictionless linear law.
// It sets the rates given as `_tc`, the banner's dt / t_c and the header's
// contact_time_smallest_pair.
[[nodiscard]] double contact_time(const SimulationConfig& config);

// The programme's test plans (the config's t_c sets the rates given as `_tc`), checked:
// test names are unique and every test starts from a snapshot an earlier test makes. Throws
// ConfigError naming the config. With several seeds, the programme of each replica in turn.
std::vector<dem::TestPlan> build_test_plans(const SimulationConfig& config);

}  // namespace demcal::run
