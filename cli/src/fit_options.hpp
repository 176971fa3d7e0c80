#pragma once
// The options of `demcal fit`: one table, registered on the command line of `demcal fit` and read
// from the [fit] table of a simulate/run config (docs/config.md, "[fit]"), so that both take the
// same names (--max-inertial-number on the command line, max_inertial_number in the config) with
// the same checks, and `demcal run` calibrates as `demcal fit` does.
#include <functional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "demcal/calibration/calibrate.hpp"
#include "demcal/constitutive/parameters.hpp"
#include "demcal/run/sim_config.hpp"

namespace demcal::cli {

// The values of the fit options, as given (text for the names checked by build_fit_options).
struct FitCliOptions {
  std::string initial;
  std::string modes = "iso";
  std::string anisotropy_modes = "d2,d3";
  std::vector<std::string> fix;
  std::vector<std::string> free;
  std::string global = "on";
  std::string global_algorithm = "crs2";
  int global_evaluations = 0;
  unsigned long seed = 1;
  std::string branch = "both";
  double nu_margin = 0.002;
  double nu_c_guess = 0.0;
  double jammed_p_star = 1e-4;
  // The quasi-static thresholds: the records' (their config's [quasi_static]) unless given; these
  // values apply to records that carry none.
  double max_inertial_number = records::kMaxInertialNumberWithoutThresholds;
  double max_kinetic_ratio = records::kMaxKineticRatioWithoutThresholds;
  std::string max_inertial_number_source = calibration::SelectionOptions::kFromRecords;
  std::string max_kinetic_ratio_source = calibration::SelectionOptions::kFromRecords;
  bool relaxed_only = false;
  std::string nan_policy = "error";
  std::string stress_column = "s_signed";
  std::string fabric_column = "F_signed";
  std::string weighting = "relative";
  std::string anisotropy_weighting = "absolute";
  std::string loss = "none";
  double loss_scale = 0.1;
  std::string criterion = "bic";
  std::string quantities = "C_star,phi_r,p_star";
  bool no_anisotropy = false;
  std::string power_x0 = "0";  // offset of the power form: a number >= 0 (held), or "fit"
  // How an option is named in messages: "--weighting" on the command line; for the config's
  // [fit], a function giving "CONFIG:LINE: fit.weighting".
  std::function<std::string(const std::string& option)> name_of = [](const std::string& option) {
    return option;
  };
  std::string context;  // "" on the command line; "CONFIG: fit" for errors of no one option
};

// Registers every fit option on `cmd`, bound to `o` (the defaults shown in --help).
void add_fit_options(CLI::App& cmd, FitCliOptions& o);

// After parsing the command line of `cmd` (with add_fit_options): the thresholds given there are
// marked as coming from the command line.
void mark_command_line_sources(const CLI::App& cmd, FitCliOptions& o);

// Applies the [fit] settings of a config to `o` through the same option table; an unknown key,
// a value of the wrong kind or one the option refuses is a ConfigError "CONFIG:LINE: fit.KEY:
// ..." (one line). The thresholds set there are marked "CONFIG [fit]".
void apply_fit_settings(const std::vector<run::FitSetting>& settings,
                        const std::string& config_source, FitCliOptions& o);

// The calibration options of the values (names checked; errors name the option by o.name_of).
calibration::CalibrationOptions build_fit_options(const FitCliOptions& o);

// The starting parameters: --initial (a parameter file) or the defaults, with --fix and --free.
constitutive::ModelParameters initial_parameters(const FitCliOptions& o);

// The fit a config's [fit] asks for (apply_fit_settings, build_fit_options, initial_parameters),
// every setting checked: a ConfigError "CONFIG:LINE: fit.KEY: ..." for a bad one.
struct ConfigFit {
  calibration::CalibrationOptions options;
  constitutive::ModelParameters initial;
};
ConfigFit config_fit(const run::SimulationConfig& config);

}  // namespace demcal::cli
