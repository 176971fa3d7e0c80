// `demcal run [CONFIG] -o OUTDIR/`: simulate, fit and report in one go.
//
//   OUTDIR/records.h5       the DEM records (resumable: --resume continues an interrupted run)
//   OUTDIR/parameters.toml  the calibrated parameters with uncertainties and provenance
//   OUTDIR/report/          the figures, their data and scripts, and index.html
//
// Without CONFIG the embedded examples/quick.toml is used. The config's [fit] takes the options of
// `demcal fit` (docs/config.md, "[fit]").
#include <filesystem>
#include <iostream>
#include <optional>

#include "commands.hpp"
#include "demcal/calibration/calibrate.hpp"
#include "demcal/records/hdf5_io.hpp"
#include "demcal/report/report.hpp"
#include "demcal/run/config_error.hpp"
#include "demcal/run/config_reader.hpp"
#include "demcal/run/mpi_world.hpp"
#include "demcal/run/sim_config.hpp"
#include "embedded_configs.hpp"
#include "fit_options.hpp"
#include "option_parsing.hpp"
#include "output_lock.hpp"
#include "simulate.hpp"

namespace demcal::cli {

namespace {

namespace mpi = run::mpi;

struct RunOptions {
  std::string config;
  std::string output_dir;
  int threads = 0;
  bool resume = false;
  bool overwrite = false;
  bool quiet = false;
  bool force = false;      // run even when the memory estimate exceeds the available memory
  std::string max_memory;  // --max-memory, "" for the default budget
  std::string gnuplot = "gnuplot";
  int stop_after_checkpoints = 0;  // testing aid, as for simulate
  double progress_seconds = 5.0;
};

int run_all(const RunOptions& o) {
  namespace fs = std::filesystem;
  const run::SimulationConfig config = load_config_or_quick(o.config);
  // The fit of the config's [fit], checked before anything is simulated.
  const ConfigFit fit = config_fit(config);
  // Under MPI the other ranks only run tests (simulate.hpp): rank 0 writes every output.
  const bool root = mpi::rank() == 0;
  std::optional<OutputLock> lock;
  if (root) {
    lock.emplace(o.output_dir);
  }
  std::error_code ec;
  if (root) {
    fs::create_directories(o.output_dir, ec);
  }
  if (ec) {
    throw run::ConfigError("cannot create output folder '" + o.output_dir + "': " + ec.message());
  }
  const fs::path dir(o.output_dir);
  const std::string records = (dir / "records.h5").string();
  const std::string params = (dir / "parameters.toml").string();

  // 1. Simulate (the records keep every finished test; --resume continues).
  SimulateOptions so;
  so.output = records;
  so.threads = o.threads;
  so.resume = o.resume;
  so.overwrite = o.overwrite;
  so.quiet = o.quiet;
  so.force = o.force;
  so.max_memory = o.max_memory;
  so.stop_after_checkpoints = o.stop_after_checkpoints;
  so.progress_seconds = o.progress_seconds;
  so.resume_hint = mpi::launch_prefix() + "demcal run " + (o.config.empty() ? "" : o.config + " ") +
                   "-o " + o.output_dir + " --resume";
  if (root) {
    std::cout << "== 1/3 simulate -> " << records << std::endl;
  }
  const int code = run_simulation(config, so);
  if (code != 0 || !root) {
    return code;
  }

  // 2. Fit with the options of the config's [fit] (those of `demcal fit` where absent).
  std::cout << "\n== 2/3 fit -> " << params << std::endl;
  const calibration::CalibrationResult result = calibration::calibrate_file(
      records, fit.options, fit.initial, record_read_options(o.max_memory));
  calibration::write_parameter_file(result, fit.options, params);
  if (!o.quiet) {
    std::cout << calibration::summary_text(result);
  }
  print_fit_warnings(result, params);

  // 3. Report.
  const std::string report_dir = (dir / "report").string();
  std::cout << "\n== 3/3 report -> " << report_dir << std::endl;
  report::ReportOptions ro;
  ro.output_dir = report_dir;
  ro.gnuplot = o.gnuplot;
  ro.records_sha256 = result.report.provenance.records_sha256;
  const std::string text = run::read_text_file(params, "parameter file");
  const report::ReportSummary summary =
      report::write_report(records::read_run(records, record_read_options(o.max_memory)), records,
                           report::parse_parameter_text(text, params), text, ro, params);
  std::cout << summary.full_report() << "\ndone: open " << summary.index_html << std::endl;
  return 0;
}

}  // namespace

void add_run_command(CLI::App& app) {
  auto opts = std::make_shared<RunOptions>();
  CLI::App* cmd = app.add_subcommand(
      "run",
      "Simulate, fit and report: CONFIG (default: the embedded examples/quick.toml) into "
      "OUTDIR/records.h5, OUTDIR/parameters.toml and OUTDIR/report/index.html");
  cmd->add_option("config", opts->config, "simulation config (TOML); see docs/config.md");
  cmd->add_option("-o,--output", opts->output_dir, "output folder")->required();
  cmd->add_option("--threads", opts->threads, "tests run at once (0: all hardware threads)")
      ->check(CLI::Range(0, 1024));
  cmd->add_flag("--resume", opts->resume, "continue the run in OUTDIR/records.h5");
  cmd->add_flag("--overwrite", opts->overwrite, "replace an existing OUTDIR/records.h5");
  cmd->add_flag("-q,--quiet", opts->quiet, "no progress lines");
  cmd->add_flag("--force", opts->force,
                "run even when the memory estimate exceeds the free memory");
  cmd->add_option("--max-memory", opts->max_memory, kMaxMemoryHelp);
  cmd->add_option("--gnuplot", opts->gnuplot, "gnuplot executable");
  cmd->add_option("--progress-seconds", opts->progress_seconds, "seconds between progress lines")
      ->check(CLI::Range(0.0, 86400.0));
  cmd->add_option("--stop-after-checkpoints", opts->stop_after_checkpoints,
                  "testing aid: act as if interrupted after N checkpoints")
      ->group("Testing");
  cmd->callback([opts] {
    const int code = run_all(*opts);
    if (code != 0) {
      throw CLI::RuntimeError(code);
    }
  });
}

}  // namespace demcal::cli
