#pragma once
// Calibration of the constitutive model of constitutive/ on DEM records:
//   1. select_data (selection.hpp) picks the states and the shear curves.
//   2. Isotropic block: one least-squares problem for C*(nu), phi_r(nu) and p*(nu), one nu_c per
//      jamming branch and C0 (fixed by default), C1, alpha, phi_c, phi_v, p0, gamma_p shared,
//      each quantity a residual group with its own variance; then the evolution law of nu_c
//      fitted to the jamming density of every state.
//   3. Anisotropy block: per deviatoric test the saturation laws of s and F_d (y_max, y0, beta),
//      then the nu-dependence of beta_s, s_max, beta_F, F_max with every form of forms.hpp,
//      chosen by AIC or BIC.
//   4. Quality per block and per mode, with the modes not fitted as cross-validation.
// Every fit goes through LeastSquaresProblem (NLopt global start, Ceres polish, covariance).
// Method and options: docs/calibration.md; the file written: docs/parameter-file.md.
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "demcal/calibration/least_squares.hpp"
#include "demcal/calibration/selection.hpp"
#include "demcal/constitutive/forms.hpp"
#include "demcal/constitutive/parameters.hpp"
#include "demcal/records/hdf5_io.hpp"
#include "demcal/records/record.hpp"

namespace demcal::calibration {

// How a residual is made dimensionless (docs/calibration.md, "Weighting"):
//   relative: r = (model - y) / max(|y|, relative_floor * max_j |y_j|)
//   absolute: r = (model - y) / scale, scale = RMS of the selected y of that quantity
enum class Weighting { kRelative, kAbsolute };
std::string_view weighting_name(Weighting w);
std::optional<Weighting> parse_weighting(std::string_view name);

enum class Criterion { kAic, kBic };
std::string_view criterion_name(Criterion c);
std::optional<Criterion> parse_criterion(std::string_view name);

struct IsotropicOptions {
  bool fit_C_star = true;  // quantities that contribute residuals
  bool fit_phi_r = true;
  bool fit_p_star = true;
  Weighting weighting = Weighting::kRelative;
  double relative_floor = 0.05;
  SolverOptions solver = default_solver();

  static SolverOptions default_solver();
  bool is_valid(std::string* error) const;
};

struct AnisotropyOptions {
  bool enabled = true;
  Weighting weighting = Weighting::kAbsolute;
  double relative_floor = 0.05;
  Criterion criterion = Criterion::kBic;
  // Forms tried for each coefficient's nu-dependence (at least one).
  std::vector<constitutive::FormKind> forms{
      constitutive::FormKind::kConstant, constitutive::FormKind::kLinear,
      constitutive::FormKind::kPower, constitutive::FormKind::kExponential};
  // Offset x0 of the power form a (x + x0)^b: held at power_x0 (b >= 0 when 0, b of either sign
  // when > 0, so the form can fall), or fitted (x0 > 0, b of either sign) when fit_power_x0.
  double power_x0 = 0.0;
  bool fit_power_x0 = false;
  SolverOptions solver = default_solver();

  static SolverOptions default_solver();
  bool is_valid(std::string* error) const;
};

struct CalibrationOptions {
  SelectionOptions selection;
  IsotropicOptions isotropic;
  AnisotropyOptions anisotropy;

  bool is_valid(std::string* error) const;
};

// Quality of one quantity of one block on one set of states.
struct QualityFigures {
  std::string block;     // "isotropic" or "anisotropy"
  std::string mode;      // "iso", "uni", "d2", "d3", "d2_end", "d3_end", ...
  std::string quantity;  // "C_star", "phi_r", "p_star", "s", "F"
  std::string role;      // "fit" (mode used by the fit) or "prediction" (cross-validation)
  int points = 0;
  double rms = 0.0;                 // sqrt(mean (model - y)^2)
  double max_relative_error = 0.0;  // max |model - y| / max(|y|, relative_floor * max|y|)
  double r_squared = 0.0;           // 1 - SS_res / SS_tot (NaN when SS_tot = 0)
};

// The saturation law fitted to one shear curve.
struct ShearFit {
  std::string test;
  std::string mode;
  double nu = 0.0;
  int points = 0;
  FitResult stress;  // parameters y_max, y0, beta (, dy, k with the overshoot law) of s
  FitResult fabric;  // parameters y_max, y0, beta (, dy, k with the overshoot law) of F_d
  double stress_rms = 0.0, stress_r_squared = 0.0;
  double fabric_rms = 0.0, fabric_r_squared = 0.0;
  // The law this curve alone prefers by BIC ("saturation" or "overshoot"); the fits above are of
  // the law chosen for the variable over all curves (docs/calibration.md, "Overshoot law").
  std::string stress_law = "saturation", fabric_law = "saturation";
  // The start value y0 of this curve fitted jointly with the forms (the overshoot law's joint
  // fit, when kept): the start the quality figures of the calibrated model use; unset, y0 of the
  // fits above.
  std::optional<double> stress_model_y0, fabric_model_y0;
};

// One form fitted to the per-test values of one coefficient.
struct FormFit {
  std::string quantity;  // "beta_s", "s_max", "beta_F", "F_max"
  constitutive::FormKind kind = constitutive::FormKind::kConstant;
  bool fitted = false;  // false: too few tests for its coefficients, or the fit failed
  std::string note;     // why not fitted, or why not admissible
  FitResult fit;        // parameters a, b (, x0)
  int n = 0;            // tests
  // Tests whose saturation fit did not determine the coefficient ("test: why"): not converged, a
  // parameter on a bound, or unidentifiable. Their values are not estimates and stay out.
  std::vector<std::string> left_out;
  int k = 0;  // free coefficients
  double rss = 0.0;
  double aic = 0.0;         // n ln(RSS / n) + 2 k
  double bic = 0.0;         // n ln(RSS / n) + k ln n
  bool admissible = false;  // passes ModelParameters::is_valid when chosen
  bool chosen = false;
};

struct Provenance {
  std::string records_path;
  std::string records_sha256;
  std::uint64_t seed = 0;              // the run's seed
  std::string records_demcal_version;  // version that wrote the records
  std::string demcal_version;          // this build (demcal::kVersion)
  std::string date;                    // ISO 8601 UTC, time of the calibration
};

// Replicas: tests whose records carry different "seed" numbers come from independent packings
// (config `seeds = [..]`). The main fit pools them; each replica is also fitted alone, with the
// same options, and the spread of those values over the replicas is the sample-to-sample
// uncertainty, beside the pooled fit's standard error (docs/calibration.md, "Replicas").
//
// The spread of a parameter counts only the replicas that fitted it: a form coefficient only
// from replicas that chose the pooled fit's form for that quantity (a coefficient of another form
// is another number), and no parameter a replica kept at its starting value (no shear fit
// determined the quantity, or no form was admissible), held fixed, could not identify or ended on
// a bound. So each parameter has its own count n, and the replicas left out of it are named.
struct ReplicaSpread {
  std::vector<std::uint64_t> seeds;  // replicas fitted alone, in increasing seed order
  // Parameters free in the pooled fit: the form coefficients of the quantities it chose a form
  // for, and the other parameters every replica has (not the jamming branch of one replica's own
  // test). The per-parameter vectors below follow this order.
  std::vector<std::string> parameters;
  // values[k][j]: the value of parameters[j] in the fit of replica seeds[k]; NaN where that
  // replica does not count for the parameter (left_out[j] says why).
  std::vector<std::vector<double>> values;
  std::vector<int> n;           // per parameter: replicas counted (the non-NaN values[k][j])
  std::vector<double> mean;     // per parameter, over its n replicas (NaN when n = 0)
  std::vector<double> std_dev;  // sample standard deviation (n - 1); NaN when n < 2
  // Per parameter: "seed S: why" for each replica fitted alone but not counted.
  std::vector<std::vector<std::string>> left_out;
  std::vector<std::string> failed;    // "seed S: why", replicas whose own fit failed
  std::vector<std::string> warnings;  // "seed S: ...", the warnings of each replica's own fit
};

struct CalibrationReport {
  Provenance provenance;
  SelectionSummary selection;
  int isotropic_states = 0;  // states in the fit
  std::vector<std::string> fitted_modes;
  FitResult isotropic;
  std::vector<QualityFigures> quality;  // both blocks, every mode (fit and prediction)
  std::vector<ShearFit> shear_fits;
  std::vector<FormFit> forms;
  std::optional<ReplicaSpread> replicas;  // when the records hold two or more replicas
  std::vector<std::string> warnings;
};

struct CalibrationResult {
  constitutive::ModelParameters parameters;  // values, fixed flags, bounds, standard errors
  CalibrationReport report;
};

// Calibrate on a run record (with the replica spread when it holds replicas). `initial` gives the
// starting values, fixed flags and bounds (parameters without bounds get the defaults of
// docs/calibration.md). Throws DataError for data that cannot be calibrated on,
// std::invalid_argument for invalid options.
CalibrationResult calibrate(const records::RunRecord& run, const CalibrationOptions& options,
                            const constitutive::ModelParameters& initial = {});

// Read the records file (with `read_options`: the memory budget), calibrate, and fill the
// provenance (path, SHA-256, seed, versions, date).
CalibrationResult calibrate_file(const std::filesystem::path& records_path,
                                 const CalibrationOptions& options,
                                 const constitutive::ModelParameters& initial = {},
                                 const records::ReadOptions& read_options = {});

// The [calibration] tables of the parameter file (docs/parameter-file.md).
std::string report_to_toml(const CalibrationReport& report, const CalibrationOptions& options);
// The whole parameter file: ModelParameters::to_toml() followed by report_to_toml(), headed by a
// comment that lists the warnings when there are any.
std::string parameter_file_text(const CalibrationResult& result, const CalibrationOptions& options);
// Written atomically (PATH.tmp renamed over PATH); throws std::runtime_error naming the path.
void write_parameter_file(const CalibrationResult& result, const CalibrationOptions& options,
                          const std::filesystem::path& path);

// A human-readable summary (parameters with standard errors, objective values, quality, the
// number of warnings; the warnings themselves are in report.warnings).
std::string summary_text(const CalibrationResult& result);

}  // namespace demcal::calibration
