#pragma once
// The report of a run: the model-against-DEM figures (rendered by gnuplot to PNG and SVG, each
// with its data as CSV and its gnuplot script beside it) and one self-contained HTML page
// (docs/report.md). Inputs are the run's records, the calibrated parameters and, optionally, the
// text of the parameter file, whose extra tables (quality, cross-validation, provenance, ...) are
// shown as they are.
//
// All or nothing: the report is built in a staging folder beside the output folder (same parent,
// ".NAME.tmp-PID") and swapped in whole when every file is written, so a failure (gnuplot
// missing or failing, a full disk, a kill) leaves the output folder as it was: absent, or with
// the previous report.
//
// Records are untrusted input: invalid test, snapshot or mode names are refused, and no text of
// the records is written into a gnuplot script (they reach gnuplot only as data).
#include <limits>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "demcal/constitutive/parameters.hpp"
#include "demcal/records/record.hpp"

namespace demcal::report {

// A report that cannot be written: records with invalid names (the message names the test),
// gnuplot missing or failing (the message names the script and quotes gnuplot's output), an
// output folder that cannot be created, written or replaced (with the system's reason).
class ReportError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct ReportOptions {
  std::string output_dir;           // created if missing, replaced whole if present
  std::string gnuplot = "gnuplot";  // a name looked up on PATH, or a path to the executable
  bool png = true;                  // render PNG (pngcairo, or gnuplot's libgd "png" terminal)
  bool svg = true;                  // render SVG
  int width = 1000;                 // size of every figure, pixels (PNG) and SVG user units
  int height = 700;
  int font_size = 0;  // points; 0: 13 at 1000 x 700, scaled with the size
  // States with p* at or below this count as unjammed: left out of the C* figure and of the
  // model-against-data error figures of the page (they stay in the p* figure's CSV).
  double min_p_star = 1e-4;
  int jobs = 0;  // gnuplot processes at once; 0: one per hardware thread
  // Quasi-static thresholds of the diagnostics table (cells above them in red); NaN: the records'
  // ([quasi_static] of their config, RunHeader::quasi_static), or for records without them
  // records::kMaxInertialNumberWithoutThresholds and kMaxKineticRatioWithoutThresholds, as
  // `demcal fit` filters by default.
  double max_inertial_number = std::numeric_limits<double>::quiet_NaN();
  double max_kinetic_ratio = std::numeric_limits<double>::quiet_NaN();
  // SHA-256 of the records file, when known (demcal report computes it): a parameter file whose
  // provenance names other records gets a warning, its quality figures being of those records.
  std::string records_sha256;

  bool is_valid(std::string* error) const;
  // font_size, or the automatic size when it is 0.
  int effective_font_size() const;
};

// One figure: its number, what it shows, and the files written for it (names relative to the
// output folder).
struct FigureInfo {
  std::string id;     // "fig3_pstar_nu"
  std::string title;  // "Figure 3: ..."
  std::string caption;
  std::string script;            // fig3_pstar_nu.gp
  std::vector<std::string> csv;  // its data
  std::string png, svg;          // empty when that format is off
  int width = 0, height = 0;     // as requested
};

// The error of the model on the states of the fit: one row of the parameter file's quality table
// ([[calibration.quality]], calibration::QualityFigures, docs/parameter-file.md), as `demcal fit`
// computed and printed it. The report shows these figures and computes no other error measure
// of C*, phi_r or p*, so that fit, parameter file and report give one figure for one state set.
struct QualityRow {
  std::string block;     // "isotropic" or "anisotropy"
  std::string mode;      // "iso", "uni", "d2", "d2_end", ...
  std::string quantity;  // "C_star", "phi_r", "p_star", "s", "F"
  std::string role;      // "fit" or "prediction"
  int points = 0;
  double rms = 0.0;
  double max_relative_error = 0.0;  // max |model - y| / max(|y|, relative_floor * max|y|)
  double r_squared = 0.0;
};

// The calibrated law followed along a path by the material-point driver, against the DEM data
// (computed by the report): along every shear curve from its first sheared state, and along UNI.
struct AgreementFigures {
  std::string set;       // a test name, or "uni (prediction)"
  std::string quantity;  // "s", "F"
  int points = 0;
  double rms_absolute = 0.0;  // sqrt(mean (model - data)^2)
};

// The quasi-static thresholds of the diagnostics table and where each came from: "records",
// "command line" or "default (the records carry no thresholds)".
struct ThresholdsUsed {
  double max_inertial_number = 0.0;
  double max_kinetic_ratio = 0.0;
  double min_p_star = 0.0;  // states at or below are not checked
  std::string max_inertial_number_source;
  std::string max_kinetic_ratio_source;
};

struct ReportSummary {
  std::string output_dir;
  std::string index_html;  // path of the page
  std::vector<FigureInfo> figures;
  std::vector<std::string> skipped_figures;  // "figure 4a (D2): no complete d2 test", ...
  std::vector<std::string> skipped_tests;    // incomplete tests, left out
  // Data left out and other things the reader should know: "test 'iso': time is NaN at row 17
  // and 2 more rows; those rows are left out of the figures". Also shown on the page.
  std::vector<std::string> warnings;
  std::vector<AgreementFigures> agreement;
  std::vector<QualityRow> quality;  // of the parameter file; empty when it has no quality table
  ThresholdsUsed thresholds;
  std::string gnuplot_version;
  std::string png_terminal;  // "pngcairo" or "png"

  // A few lines: the page, the figures, what was skipped and why, the warnings, and the fit's
  // quality figures of p* (the lines `demcal fit` prints for them).
  std::string full_report() const;
};

// Writes the figures, their CSV data and scripts, and index.html into options.output_dir (which
// must have a name of its own: not ".", "..", "/"; a symbolic link is followed).
// `run_path` and `params_path` only label the page. `params_toml_text` is the parameter file's
// text ("" for none): its tables other than the model's own ([isotropic], [anisotropy]) are shown
// on the page as key/value tables. Throws ReportError (or std::invalid_argument for invalid
// options); see the header comment for what is left behind on failure.
ReportSummary write_report(const records::RunRecord& run, const std::string& run_path,
                           const constitutive::ModelParameters& params,
                           const std::string& params_toml_text, const ReportOptions& options,
                           const std::string& params_path = {});

// Reads a parameter file's text that may carry tables the constitutive module does not know
// (calibration's [calibration], [quality], ...): those are set aside and the model's own tables
// are read by ModelParameters::from_toml. Throws constitutive::ParameterError.
constitutive::ModelParameters parse_parameter_text(std::string_view text,
                                                   std::string_view source = "<string>");

// The paper's value of a model parameter (docs/theory.md, "Default parameters"), or NaN where the
// paper gives none (phi_c, phi_v, the anisotropy coefficients).
double paper_value(std::string_view name);

}  // namespace demcal::report
