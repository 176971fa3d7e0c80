// `demcal report RUN.h5 PARAMS.toml -o OUTDIR/`: the model-against-DEM figures and the HTML
// report page. docs/report.md.
#include <iostream>
#include <memory>
#include <string>

#include <CLI/CLI.hpp>

#include "commands.hpp"
#include "demcal/calibration/sha256.hpp"
#include "demcal/records/hdf5_io.hpp"
#include "demcal/report/report.hpp"
#include "demcal/run/config_error.hpp"
#include "demcal/run/config_reader.hpp"
#include "option_parsing.hpp"
#include "output_lock.hpp"

namespace demcal::cli {

namespace {

struct ReportCommandOptions {
  std::string records;
  std::string params;
  report::ReportOptions report;
  bool no_png = false;
  bool no_svg = false;
  bool quiet = false;
  std::string max_memory;  // --max-memory, "" for the default budget
};

void run_report(const ReportCommandOptions& o) {
  report::ReportOptions ro = o.report;
  ro.png = !o.no_png;
  ro.svg = !o.no_svg;
  std::string error;
  if (!ro.is_valid(&error)) {
    throw run::ConfigError(error);
  }
  const OutputLock lock(ro.output_dir);
  ro.records_sha256 = calibration::sha256_file(o.records);
  const records::RunRecord run = records::read_run(o.records, record_read_options(o.max_memory));
  const std::string text = run::read_text_file(o.params, "parameter file");
  const constitutive::ModelParameters params = report::parse_parameter_text(text, o.params);
  const report::ReportSummary summary =
      report::write_report(run, o.records, params, text, ro, o.params);
  if (!o.quiet) {
    std::cout << summary.full_report();
  } else {
    // The page shows them too; with -q they still reach the terminal.
    for (const std::string& w : summary.warnings) {
      std::cerr << "demcal: warning: report: " << w << "\n";
    }
  }
}

}  // namespace

void add_report_command(CLI::App& app) {
  auto opt = std::make_shared<ReportCommandOptions>();
  CLI::App* cmd = app.add_subcommand(
      "report",
      "Figures (gnuplot, PNG and SVG, with CSV data and scripts) and an HTML page of a "
      "run and its calibrated parameters");
  cmd->add_option("records", opt->records, "records file of the run (RUN.h5)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("params", opt->params, "parameter file (PARAMS.toml, from demcal fit)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("-o,--output", opt->report.output_dir,
                  "output folder (created; index.html and the figures are written there)")
      ->required();
  cmd->add_option("--gnuplot", opt->report.gnuplot,
                  "gnuplot executable: a name looked up on PATH or a path")
      ->capture_default_str();
  cmd->add_option("--width", opt->report.width, "figure width in pixels")->capture_default_str();
  cmd->add_option("--height", opt->report.height, "figure height in pixels")->capture_default_str();
  cmd->add_option("--font-size", opt->report.font_size,
                  "font size of the figures in points (0: 13 at 1000 x 700, scaled with the size)")
      ->capture_default_str();
  cmd->add_option("--min-p-star", opt->report.min_p_star,
                  "states with p* at or below this count as unjammed")
      ->capture_default_str();
  cmd->add_option("--max-inertial-number", opt->report.max_inertial_number,
                  "quasi-static threshold of the diagnostics table (default: the records' "
                  "[quasi_static] threshold, 1e-2 for records without one, as demcal fit)");
  cmd->add_option("--max-kinetic-ratio", opt->report.max_kinetic_ratio,
                  "threshold on E_kin / E_el of the diagnostics table (default: the records', "
                  "1e-2 for records without one)");
  cmd->add_option("-j,--jobs", opt->report.jobs,
                  "gnuplot processes at once (0: one per hardware thread)")
      ->capture_default_str();
  cmd->add_flag("--no-png", opt->no_png, "do not render PNG");
  cmd->add_flag("--no-svg", opt->no_svg, "do not render SVG");
  cmd->add_flag("-q,--quiet", opt->quiet, "print nothing on success");
  cmd->add_option("--max-memory", opt->max_memory, kMaxMemoryHelp);
  cmd->callback([opt] { run_report(*opt); });
}

}  // namespace demcal::cli
