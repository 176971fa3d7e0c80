#pragma once
// Data selection: which samples of a run record enter the isotropic block (states (nu, C*, phi_r,
// p*)) and which shear curves enter the anisotropy block (s and F_d against the deviatoric strain
// of the shear stage). Every rule is a named option with a default; the options are written into
// the parameter file. Rules and defaults: docs/calibration.md, "Data selection".
#include <limits>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "demcal/constitutive/laws.hpp"
#include "demcal/records/record.hpp"

namespace demcal::calibration {

// Data that cannot be calibrated on (no samples left, a NaN where a value is needed, a missing
// column): the message names the test, the column, the row and the rule.
class DataError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct SelectionOptions {
  // Test modes whose states enter the isotropic block (names of records::Mode: "iso", "uni",
  // "d2", "d3", "custom").
  std::vector<std::string> modes{std::string(records::to_string(records::Mode::kIso))};
  // "both", "compression" or "decompression". Applies to samples whose volume changes (the
  // stage index for iso and uni tests: 0 compresses, 1 decompresses; the sign of d nu between
  // neighbouring rows otherwise); constant-volume samples (relaxation, D2/D3 shear) always pass.
  std::string branch = "both";
  // States enter the isotropic block only when nu > nu_c_guess + nu_margin.
  double nu_margin = 0.002;
  // Estimate of the jamming volume fraction for that rule; unset: the smallest nu of any row of
  // the selected modes with p* > jammed_p_star (a jammed state, so an upper estimate of nu_c).
  std::optional<double> nu_c_guess;
  double jammed_p_star = 1e-4;
  // Quasi-static filter: samples with inertial_number > max_inertial_number or
  // kinetic_ratio (E_kin / E_el) > max_kinetic_ratio are dropped (each rule off when <= 0).
  double max_inertial_number = 1e-2;
  double max_kinetic_ratio = 1e-2;
  // Where each threshold comes from, written beside it in the parameter file ("command line",
  // "CONFIG [fit]", ...). kFromRecords: the run's [quasi_static] thresholds
  // (RunHeader::quasi_static) replace the value when the records carry them; records without
  // them keep the value, which then reads "default (the records carry no thresholds)".
  static constexpr const char* kFromRecords = "records";
  std::string max_inertial_number_source = "given";
  std::string max_kinetic_ratio_source = "given";
  // Keep only relaxed states (the last row of every run of rows with strain_rate == 0).
  bool relaxed_only = false;
  // A NaN in a column that a sample needs: "error" (default) or "skip" (drop the sample).
  std::string nan_policy = "error";

  // Anisotropy block: test modes whose shear stage is fitted, the stress and fabric columns.
  std::vector<std::string> anisotropy_modes{std::string(records::to_string(records::Mode::kD2)),
                                            std::string(records::to_string(records::Mode::kD3))};
  std::string stress_column{records::column_name(records::Column::kSSigned)};
  std::string fabric_column{records::column_name(records::Column::kFSigned)};
  int min_shear_points = 4;  // shear curves with fewer rows (after filtering) are skipped

  // The error names the option ("selection.branch", ...).
  bool is_valid(std::string* error) const;
};

// One state of the isotropic block.
struct StateSample {
  std::string test;
  std::string mode;
  int row = 0;
  int stage = 0;
  std::string branch;  // "compression", "decompression" or "constant_volume"
  // The jamming branch of the state: the state's nu_c in the isotropic fit is the parameter
  // "nu_c.<jamming_branch>" (docs/theory.md, "Jamming branches"). Tests of mode iso:
  // "compression" or "decompression"; other tests: "<test>.compression", "<test>.decompression"
  // or, for constant-volume rows before any volume change, "<test>" (the test's start state).
  // Constant-volume rows belong to the branch of the last volume-changing row before them.
  std::string jamming_branch;
  bool end_state = false;  // last row of its test
  double nu = 0.0;
  double C_star = 0.0;
  double phi_r = 0.0;
  double p_star = 0.0;
  // eps_dev of the records (paper eq. 7 of the strain from the test's start); NaN when the
  // records have no such column or the row holds no finite value.
  double eps_dev = std::numeric_limits<double>::quiet_NaN();
};

// The shear stage of one deviatoric test: e = eps_dev - eps_dev at the stage start.
struct ShearCurve {
  std::string test;
  std::string mode;
  double nu = 0.0;  // mean volume fraction over the stage
  std::vector<double> e;
  std::vector<double> s;  // stress ratio (stress_column)
  std::vector<double> F;  // fabric anisotropy (fabric_column)
};

// What the selection did, for the report.
struct SelectionSummary {
  double nu_c_guess = 0.0;  // the value used by the nu rule
  bool nu_c_guess_estimated = false;
  int rows_seen = 0;  // rows of complete tests of every mode
  int dropped_incomplete_tests = 0;
  int dropped_mode = 0;
  int dropped_branch = 0;
  int dropped_jamming = 0;
  int dropped_quasi_static = 0;
  int dropped_not_relaxed = 0;
  int dropped_nan = 0;
  std::vector<std::string> skipped_tests;  // with the reason, "name: reason"
  // The quasi-static thresholds used and where each came from (SelectionOptions, "records").
  double max_inertial_number = 0.0;
  double max_kinetic_ratio = 0.0;
  std::string max_inertial_number_source;
  std::string max_kinetic_ratio_source;
};

// States of every complete test (every mode), filtered by every rule except the mode, so that
// the same states serve the fit (modes) and the cross-validation (the other modes). Each returned
// sample passes the branch, jamming, quasi-static, relaxed and NaN rules.
struct SelectedData {
  std::vector<StateSample> states;  // all modes
  std::vector<ShearCurve> curves;   // anisotropy_modes only
  SelectionSummary summary;
};

// Throws DataError (a column missing, NaN with nan_policy "error") and std::invalid_argument
// (invalid options).
SelectedData select_data(const records::RunRecord& run, const SelectionOptions& options);

// The jamming density of one selected state (docs/theory.md, "The jamming density of each
// state"), with the strain history of its test up to it.
struct JammingDensitySample {
  const StateSample* state = nullptr;  // into the SelectedData given
  // Strain history from the test's first selected state, along its selected states:
  double eps_v = 0.0;            // ln(nu_first / nu): volumetric strain, negative in compression
  double path_volumetric = 0.0;  // sum of |d eps_v|
  double path_deviatoric = 0.0;  // sum of |d eps_dev| (0 where eps_dev is not finite)
  // nu_c at which the law through the state's nu gives its p* (bisection) and its C* (closed
  // form), the other coefficients held; NaN where not defined (p* <= 0, C* <= C0, beyond the
  // bracket of jamming_density_from_pressure).
  double nu_c_p = std::numeric_limits<double>::quiet_NaN();
  double nu_c_C = std::numeric_limits<double>::quiet_NaN();
};

struct JammingDensitySeries {
  std::vector<JammingDensitySample> samples;  // every state of `data`, tests in order
  int undefined_p = 0;                        // states whose nu_c_p is NaN
  int undefined_C = 0;                        // states whose nu_c_C is NaN
};

// nu_c of every state of `data` from the shared coefficients `shared` (its nu_c is not used):
// the series to draw against the strain history of each test, and to fit the evolution law of
// nu_c on. States are grouped by test in the order of data.states.
JammingDensitySeries measure_jamming_density(
    const SelectedData& data, const constitutive::IsotropicCoefficients<double>& shared);

}  // namespace demcal::calibration
