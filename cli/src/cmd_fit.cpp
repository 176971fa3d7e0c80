// `demcal fit RUN.h5 -o PARAMS.toml`: calibrate the constitutive model on DEM records and write
// the parameter file with uncertainties and the calibration report. docs/calibration.md.
#include <charconv>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <memory>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include <CLI/CLI.hpp>

#include "commands.hpp"
#include "demcal/calibration/calibrate.hpp"
#include "demcal/constitutive/parameters.hpp"
#include "option_parsing.hpp"
#include "output_lock.hpp"

namespace demcal::cli {

namespace {

namespace dcal = demcal::calibration;
namespace dc = demcal::constitutive;

struct FitCliOptions {
  std::string records;
  std::string output;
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
  double max_inertial_number = 1e-2;
  double max_kinetic_ratio = 1e-2;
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
  bool overwrite = false;
  std::string max_memory;  // --max-memory, "" for the default budget
  bool quiet = false;
};

std::vector<std::string> SplitList(const std::string& text) {
  std::vector<std::string> out;
  std::size_t start = 0;
  while (start <= text.size()) {
    const std::size_t comma = text.find(',', start);
    const std::string part =
        text.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    if (!part.empty()) {
      out.push_back(part);
    }
    if (comma == std::string::npos) {
      break;
    }
    start = comma + 1;
  }
  return out;
}

// --fix NAME or NAME=VALUE (comma lists allowed); --free NAME.
void ApplyFixFree(const FitCliOptions& o, dc::ModelParameters& params) {
  for (const auto& entry : o.fix) {
    for (const auto& item : SplitList(entry)) {
      const auto eq = item.find('=');
      const std::string name = item.substr(0, eq);
      if (params.Index(name) < 0) {
        FailOption("--fix", "no parameter named '" + name + "'");
      }
      dc::Parameter& p = params.at(name);
      if (eq != std::string::npos) {
        p.value = ParseNumber(std::string_view(item).substr(eq + 1), "--fix " + name);
      }
      p.fixed = true;
    }
  }
  for (const auto& entry : o.free) {
    for (const auto& name : SplitList(entry)) {
      if (params.Index(name) < 0) {
        FailOption("--free", "no parameter named '" + name + "'");
      }
      params.at(name).fixed = false;
    }
  }
}

dcal::CalibrationOptions BuildOptions(const FitCliOptions& o) {
  dcal::CalibrationOptions c;
  auto& s = c.selection;
  s.modes = SplitList(o.modes);
  s.anisotropy_modes = SplitList(o.anisotropy_modes);
  s.branch = o.branch;
  s.nu_margin = o.nu_margin;
  if (o.nu_c_guess > 0.0) {
    s.nu_c_guess = o.nu_c_guess;
  }
  s.jammed_p_star = o.jammed_p_star;
  s.max_inertial_number = o.max_inertial_number;
  s.max_kinetic_ratio = o.max_kinetic_ratio;
  s.relaxed_only = o.relaxed_only;
  s.nan_policy = o.nan_policy;
  s.stress_column = o.stress_column;
  s.fabric_column = o.fabric_column;

  const auto w = dcal::ParseWeighting(o.weighting);
  if (!w) {
    FailOption("--weighting", "expected relative or absolute, got \"" + o.weighting + "\"");
  }
  const auto aw = dcal::ParseWeighting(o.anisotropy_weighting);
  if (!aw) {
    FailOption("--anisotropy-weighting",
               "expected relative or absolute, got \"" + o.anisotropy_weighting + "\"");
  }
  const auto loss = dcal::ParseLoss(o.loss);
  if (!loss) {
    FailOption("--loss", "expected none, huber or cauchy, got \"" + o.loss + "\"");
  }
  const auto crit = dcal::ParseCriterion(o.criterion);
  if (!crit) {
    FailOption("--criterion", "expected aic or bic, got \"" + o.criterion + "\"");
  }
  const auto alg = dcal::ParseGlobalAlgorithm(o.global_algorithm);
  if (!alg) {
    FailOption("--global-algorithm", "expected crs2 or mlsl, got \"" + o.global_algorithm + "\"");
  }
  if (o.global != "on" && o.global != "off") {
    FailOption("--global", "expected on or off, got \"" + o.global + "\"");
  }
  c.isotropic.weighting = *w;
  c.anisotropy.weighting = *aw;
  c.anisotropy.criterion = *crit;
  c.anisotropy.enabled = !o.no_anisotropy;
  for (auto* solver : {&c.isotropic.solver, &c.anisotropy.solver}) {
    solver->loss = *loss;
    solver->loss_scale = o.loss_scale;
    solver->global.enabled = o.global == "on";
    solver->global.algorithm = *alg;
    solver->global.seed = o.seed;
    if (o.global_evaluations > 0) {
      solver->global.max_evaluations = o.global_evaluations;
    }
  }
  const auto q = SplitList(o.quantities);
  for (const auto& name : q) {
    if (name != "C_star" && name != "phi_r" && name != "p_star") {
      FailOption("--quantities",
                 "unknown quantity \"" + name + "\" (expected C_star, phi_r, p_star)");
    }
  }
  auto has = [&q](const char* n) { return std::find(q.begin(), q.end(), n) != q.end(); };
  c.isotropic.fit_C_star = has("C_star");
  c.isotropic.fit_phi_r = has("phi_r");
  c.isotropic.fit_p_star = has("p_star");
  std::string error;
  if (!c.IsValid(&error)) {
    throw ConfigError(error);
  }
  return c;
}

void RunFit(const FitCliOptions& o) {
  const std::filesystem::path out(o.output);
  if (std::filesystem::exists(out) && !o.overwrite) {
    FailOption("-o", out.string() + " exists (use --overwrite)");
  }
  const OutputLock lock(out.string());
  const dcal::CalibrationOptions options = BuildOptions(o);
  dc::ModelParameters initial;
  if (!o.initial.empty()) {
    initial = dc::ReadParameterFile(o.initial);
  }
  ApplyFixFree(o, initial);
  const dcal::CalibrationResult result =
      dcal::CalibrateFile(o.records, options, initial, RecordReadOptions(o.max_memory));
  dcal::WriteParameterFile(result, options, out);
  if (!o.quiet) {
    std::cout << dcal::SummaryText(result);
  }
  std::cout << "wrote " << out.string() << std::endl;
  print_fit_warnings(result, out.string());
}

}  // namespace

void print_fit_warnings(const calibration::CalibrationResult& result,
                        const std::string& params_path) {
  const auto& warnings = result.report.warnings;
  if (warnings.empty()) {
    return;
  }
  for (const auto& w : warnings) {
    std::cerr << "demcal: warning: fit: " << w << "\n";
  }
  std::cerr << "demcal: the fit has " << warnings.size() << " warning(s); they are in "
            << params_path << " (calibration.status = \"warnings\", calibration.warnings)"
            << std::endl;
}

void add_fit_command(CLI::App& app) {
  auto opts = std::make_shared<FitCliOptions>();
  CLI::App* cmd = app.add_subcommand(
      "fit", "Calibrate the constitutive model on DEM records (docs/calibration.md)");
  cmd->add_option("records", opts->records, "records file of `demcal simulate` (HDF5)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("-o,--output", opts->output, "parameter file to write (TOML)")->required();
  cmd->add_option("--initial", opts->initial,
                  "starting values, fixed flags and bounds (a parameter file)");
  cmd->add_option("--modes", opts->modes, "modes of the isotropic fit, e.g. iso,uni")
      ->capture_default_str();
  cmd->add_option("--anisotropy-modes", opts->anisotropy_modes,
                  "modes whose shear curves are fitted")
      ->capture_default_str();
  cmd->add_option("--fix", opts->fix, "hold NAME (or NAME=VALUE) fixed, e.g. C0=6");
  cmd->add_option("--free", opts->free, "let NAME vary, e.g. C0");
  cmd->add_option("--global", opts->global, "NLopt global start: on or off")->capture_default_str();
  cmd->add_option("--global-algorithm", opts->global_algorithm, "crs2 or mlsl")
      ->capture_default_str();
  cmd->add_option("--global-evaluations", opts->global_evaluations,
                  "objective evaluations of the global stage (0: the default)");
  cmd->add_option("--seed", opts->seed, "random seed of the global stage")->capture_default_str();
  cmd->add_option("--branch", opts->branch, "both, compression or decompression")
      ->capture_default_str();
  cmd->add_option("--nu-margin", opts->nu_margin, "states need nu > nu_c_guess + margin")
      ->capture_default_str();
  cmd->add_option("--nu-c-guess", opts->nu_c_guess, "jamming estimate (0: from the data)");
  cmd->add_option("--jammed-p-star", opts->jammed_p_star,
                  "p* above which a state counts as jammed (for the estimate)")
      ->capture_default_str();
  cmd->add_option("--max-inertial-number", opts->max_inertial_number,
                  "quasi-static filter (<= 0: off)")
      ->capture_default_str();
  cmd->add_option("--max-kinetic-ratio", opts->max_kinetic_ratio,
                  "quasi-static filter on E_kin / E_el (<= 0: off)")
      ->capture_default_str();
  cmd->add_flag("--relaxed-only", opts->relaxed_only, "only relaxed states (end of relaxations)");
  cmd->add_option("--nan-policy", opts->nan_policy, "error or skip")->capture_default_str();
  cmd->add_option("--stress-column", opts->stress_column, "stress ratio column")
      ->capture_default_str();
  cmd->add_option("--fabric-column", opts->fabric_column, "fabric anisotropy column")
      ->capture_default_str();
  cmd->add_option("--quantities", opts->quantities, "isotropic quantities fitted")
      ->capture_default_str();
  cmd->add_option("--weighting", opts->weighting, "isotropic residuals: relative or absolute")
      ->capture_default_str();
  cmd->add_option("--anisotropy-weighting", opts->anisotropy_weighting,
                  "shear-curve residuals: relative or absolute")
      ->capture_default_str();
  cmd->add_option("--loss", opts->loss, "robust loss: none, huber or cauchy")
      ->capture_default_str();
  cmd->add_option("--loss-scale", opts->loss_scale, "scale of the robust loss")
      ->capture_default_str();
  cmd->add_option("--criterion", opts->criterion, "form selection: aic or bic")
      ->capture_default_str();
  cmd->add_flag("--no-anisotropy", opts->no_anisotropy, "skip the anisotropy block");
  cmd->add_flag("--overwrite", opts->overwrite, "replace an existing output file");
  cmd->add_option("--max-memory", opts->max_memory, kMaxMemoryHelp);
  cmd->add_flag("-q,--quiet", opts->quiet, "print only the output path");
  cmd->callback([opts]() { RunFit(*opts); });
}

}  // namespace demcal::cli
