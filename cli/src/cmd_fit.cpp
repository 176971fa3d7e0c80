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
#include "fit_options.hpp"
#include "option_parsing.hpp"
#include "output_lock.hpp"

namespace demcal::cli {

namespace {

namespace dcal = demcal::calibration;
namespace dc = demcal::constitutive;

struct FitCommandOptions {
  std::string records;
  std::string output;
  FitCliOptions fit;  // the options of fit_options.hpp, shared with the config's [fit]
  bool overwrite = false;
  std::string max_memory;  // --max-memory, "" for the default budget
  bool quiet = false;
};

void run_fit(const FitCommandOptions& o) {
  const std::filesystem::path out(o.output);
  if (std::filesystem::exists(out) && !o.overwrite) {
    fail_option("-o", out.string() + " exists (use --overwrite)");
  }
  const OutputLock lock(out.string());
  const dcal::CalibrationOptions options = build_fit_options(o.fit);
  const dc::ModelParameters initial = initial_parameters(o.fit);
  const dcal::CalibrationResult result =
      dcal::calibrate_file(o.records, options, initial, record_read_options(o.max_memory));
  dcal::write_parameter_file(result, options, out);
  if (!o.quiet) {
    std::cout << dcal::summary_text(result);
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
  auto opts = std::make_shared<FitCommandOptions>();
  CLI::App* cmd = app.add_subcommand(
      "fit", "Calibrate the constitutive model on DEM records (docs/calibration.md)");
  cmd->add_option("records", opts->records, "records file of `demcal simulate` (HDF5)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("-o,--output", opts->output, "parameter file to write (TOML)")->required();
  add_fit_options(*cmd, opts->fit);
  cmd->add_flag("--overwrite", opts->overwrite, "replace an existing output file");
  cmd->add_option("--max-memory", opts->max_memory, kMaxMemoryHelp);
  cmd->add_flag("-q,--quiet", opts->quiet, "print only the output path");
  cmd->callback([opts, cmd]() {
    mark_command_line_sources(*cmd, opts->fit);
    run_fit(*opts);
  });
}

}  // namespace demcal::cli
