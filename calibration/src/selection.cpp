#include "demcal/calibration/selection.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string_view>
#include <utility>

#include "demcal/common/toml_reader.hpp"

namespace demcal::calibration {

namespace {

// Whether the option list v names mode m.
bool contains(const std::vector<std::string>& v, records::Mode m) {
  return std::find(v.begin(), v.end(), records::to_string(m)) != v.end();
}

std::string num(double v) {
  return common::format_number(v);
}

// The column `name` of the test, or a DataError naming it.
const std::vector<double>& column_values(const records::TestRecord& t, const std::string& name) {
  if (!t.series.has(name)) {
    throw DataError("test '" + t.name + "': the records have no column '" + name +
                    "' (needed by calibration; see docs/calibration.md)");
  }
  return t.series.at(name).values;
}
const std::vector<double>& column_values(const records::TestRecord& t, records::Column column) {
  return column_values(t, std::string(records::column_name(column)));
}

// A NaN or an infinity where the fit needs a number.
[[noreturn]] void nan_error(const records::TestRecord& t, std::string_view column, std::size_t row,
                            double value) {
  const std::string what = std::isnan(value) ? "NaN" : value > 0 ? "Inf" : "-Inf";
  throw DataError("test '" + t.name + "', column '" + std::string(column) + "', row " +
                  std::to_string(row) + ": value is " + what +
                  " (set selection.nan_policy = \"skip\" to drop such rows)");
}

}  // namespace

bool SelectionOptions::is_valid(std::string* error) const {
  auto fail = [error](const std::string& m) {
    if (error != nullptr) {
      *error = m;
    }
    return false;
  };
  if (modes.empty()) {
    return fail("selection.modes: give at least one mode");
  }
  for (const auto& m : modes) {
    if (!records::is_mode(m)) {
      return fail("selection.modes: unknown mode \"" + m + "\" (expected " + records::mode_list() +
                  ")");
    }
  }
  for (const auto& m : anisotropy_modes) {
    if (!records::is_mode(m)) {
      return fail("selection.anisotropy_modes: unknown mode \"" + m + "\" (expected " +
                  records::mode_list() + ")");
    }
  }
  if (branch != "both" && branch != "compression" && branch != "decompression") {
    return fail(
        "selection.branch: expected \"both\", \"compression\" or \"decompression\", got \"" +
        branch + "\"");
  }
  if (!(nu_margin >= 0.0 && nu_margin < 0.5)) {
    return fail("selection.nu_margin must lie in [0, 0.5), is " + num(nu_margin));
  }
  if (nu_c_guess && !(*nu_c_guess > 0.0 && *nu_c_guess < 1.0)) {
    return fail("selection.nu_c_guess must lie in (0, 1), is " + num(*nu_c_guess));
  }
  if (!(jammed_p_star >= 0.0 && std::isfinite(jammed_p_star))) {
    return fail("selection.jammed_p_star must be finite and >= 0, is " + num(jammed_p_star));
  }
  if (std::isnan(max_inertial_number) || std::isnan(max_kinetic_ratio)) {
    return fail("selection.max_inertial_number and max_kinetic_ratio must not be NaN");
  }
  if (nan_policy != "error" && nan_policy != "skip") {
    return fail("selection.nan_policy: expected \"error\" or \"skip\", got \"" + nan_policy + "\"");
  }
  if (stress_column.empty() || fabric_column.empty()) {
    return fail("selection.stress_column and fabric_column must not be empty");
  }
  if (min_shear_points < 3) {
    return fail("selection.min_shear_points must be >= 3 (three coefficients per curve), is " +
                std::to_string(min_shear_points));
  }
  return true;
}

namespace {

// The selection's options with the quasi-static thresholds resolved: the records' where the
// options ask for them and the records carry them. The summary records the values and sources.
SelectionOptions resolve_thresholds(const records::RunRecord& run, const SelectionOptions& given,
                                    SelectionSummary& sum) {
  SelectionOptions o = given;
  auto resolve = [&run](double& value, std::string& source, double recorded) {
    if (source != SelectionOptions::kFromRecords) {
      return;
    }
    if (run.quasi_static) {
      value = recorded;
    } else {
      source = "default (the records carry no thresholds)";
    }
  };
  const records::QuasiStaticThresholds recorded =
      run.quasi_static.value_or(records::QuasiStaticThresholds{});
  resolve(o.max_inertial_number, o.max_inertial_number_source, recorded.max_inertial_number);
  resolve(o.max_kinetic_ratio, o.max_kinetic_ratio_source, recorded.max_kinetic_ratio);
  sum.max_inertial_number = o.max_inertial_number;
  sum.max_kinetic_ratio = o.max_kinetic_ratio;
  sum.max_inertial_number_source = o.max_inertial_number_source;
  sum.max_kinetic_ratio_source = o.max_kinetic_ratio_source;
  return o;
}

// The nu rule's threshold into the summary: the given guess, or the lowest nu of a jammed state
// (p* > jammed_p_star) in the complete tests of the selected modes (a DataError when none is).
void resolve_nu_c_guess(const records::RunRecord& run, const SelectionOptions& o,
                        SelectionSummary& sum) {
  if (o.nu_c_guess) {
    sum.nu_c_guess = *o.nu_c_guess;
    return;
  }
  double lowest = std::numeric_limits<double>::infinity();
  for (const auto& t : run.tests) {
    if (!t.complete || !contains(o.modes, t.mode) || t.series.rows() == 0) {
      continue;
    }
    const auto& nu = column_values(t, records::Column::kNu);
    const auto& p = column_values(t, records::Column::kPStar);
    for (std::size_t i = 0; i < nu.size(); ++i) {
      if (std::isfinite(nu[i]) && std::isfinite(p[i]) && p[i] > o.jammed_p_star) {
        lowest = std::min(lowest, nu[i]);
      }
    }
  }
  if (!std::isfinite(lowest)) {
    throw DataError("no jammed state (p* > selection.jammed_p_star = " + num(o.jammed_p_star) +
                    ") in the complete tests of the selected modes; cannot estimate nu_c "
                    "(all points below jamming?)");
  }
  sum.nu_c_guess = lowest;
  sum.nu_c_guess_estimated = true;
}

// The per-row quasi-static rules of one test, shared by its states and its shear curve: the
// inertial number and the kinetic ratio against their thresholds (a rule is off at <= 0).
struct QuasiStaticRule {
  const records::TestRecord& t;
  const SelectionOptions& o;
  SelectionSummary& sum;
  const std::vector<double>* inertial;
  const std::vector<double>* kinetic;

  QuasiStaticRule(const records::TestRecord& test, const SelectionOptions& options,
                  SelectionSummary& summary)
      : t(test),
        o(options),
        sum(summary),
        inertial(o.max_inertial_number > 0.0 ? &column_values(t, records::Column::kInertialNumber)
                                             : nullptr),
        kinetic(o.max_kinetic_ratio > 0.0 ? &column_values(t, records::Column::kKineticRatio)
                                          : nullptr) {}

  // False for a row the rules drop, counted in the summary by reason when `count`; a NaN
  // value is a DataError unless nan_policy is "skip".
  bool passes(std::size_t i, bool count) const {
    return passes(inertial, records::Column::kInertialNumber, o.max_inertial_number, i, count) &&
           passes(kinetic, records::Column::kKineticRatio, o.max_kinetic_ratio, i, count);
  }

 private:
  bool passes(const std::vector<double>* c, records::Column column, double max, std::size_t i,
              bool count) const {
    if (c == nullptr) {
      return true;
    }
    const double v = (*c)[i];
    if (std::isnan(v)) {
      if (o.nan_policy != "skip") {
        nan_error(t, records::column_name(column), i, v);
      }
      sum.dropped_nan += count ? 1 : 0;
      return false;
    }
    if (v > max) {
      sum.dropped_quasi_static += count ? 1 : 0;
      return false;
    }
    return true;
  }
};

// The volume branch of row i: by stage in iso and uni tests (0 compression, 1 decompression),
// else by the sign of the change of nu across the row's neighbours.
std::string volume_branch(bool iso_like, int stage, const std::vector<double>& nu, std::size_t i) {
  if (iso_like) {
    return stage == 0 ? "compression" : stage == 1 ? "decompression" : "constant_volume";
  }
  const double a = i > 0 ? nu[i - 1] : nu[i];
  const double b = i + 1 < nu.size() ? nu[i + 1] : nu[i];
  const double d = b - a;
  return std::abs(d) <= 1e-9 * nu[i] || !std::isfinite(d)
             ? "constant_volume"
             : (d > 0.0 ? "compression" : "decompression");
}

// The C*, phi_r and p* columns of a test, in that order.
using StateColumns = std::array<std::pair<records::Column, const std::vector<double>*>, 3>;

// Whether row i holds a finite value in each of `values`; each non-finite one, in order, is a
// DataError unless nan_policy is "skip".
bool finite_state_values(const records::TestRecord& t, const StateColumns& values, std::size_t i,
                         bool skip_nan) {
  bool finite = true;
  for (const auto& [column, col] : values) {
    if (!std::isfinite((*col)[i])) {
      if (!skip_nan) {
        nan_error(t, records::column_name(column), i, (*col)[i]);
      }
      finite = false;
    }
  }
  return finite;
}

// Whether row i of `rows` ends a relaxation (strain rate 0 there and not on the next row); true
// when the rule is off (rate null).
bool ends_relaxation(const std::vector<double>* rate, std::size_t i, std::size_t rows) {
  if (rate == nullptr) {
    return true;
  }
  const bool relaxing = (*rate)[i] == 0.0;
  const bool last_of_run = i + 1 == rows || (*rate)[i + 1] != 0.0;
  return relaxing && last_of_run;
}

// The states of one test that pass the rules (branch, nu > nu_min, quasi-static, relaxed,
// finite values), appended to `states`; every row is counted in the summary.
void select_states(const records::TestRecord& t, const SelectionOptions& o, double nu_min,
                   SelectionSummary& sum, std::vector<StateSample>& states) {
  const bool skip_nan = o.nan_policy == "skip";
  const std::size_t rows = t.series.rows();
  const bool iso_like = t.has_mode(records::Mode::kIso) || t.has_mode(records::Mode::kUni);
  const auto& nu = column_values(t, records::Column::kNu);
  const auto& stage = column_values(t, records::Column::kStage);
  const StateColumns values = {
      std::pair{records::Column::kCStar, &column_values(t, records::Column::kCStar)},
      std::pair{records::Column::kPhiR, &column_values(t, records::Column::kPhiR)},
      std::pair{records::Column::kPStar, &column_values(t, records::Column::kPStar)}};
  const QuasiStaticRule quasi_static(t, o, sum);
  const std::vector<double>* rate =
      o.relaxed_only ? &column_values(t, records::Column::kStrainRate) : nullptr;
  const std::vector<double>* eps_dev = t.series.has(records::Column::kEpsDev)
                                           ? &t.series.at(records::Column::kEpsDev).values
                                           : nullptr;
  // The jamming branch of each row (StateSample::jamming_branch): the last volume-changing
  // branch of the test, counted on every row (also the rows the rules drop).
  std::string last_branch;
  for (std::size_t i = 0; i < rows; ++i) {
    ++sum.rows_seen;
    if (!std::isfinite(nu[i])) {
      if (!skip_nan) {
        nan_error(t, records::column_name(records::Column::kNu), i, nu[i]);
      }
      ++sum.dropped_nan;
      continue;
    }
    StateSample s;
    s.test = t.name;
    s.mode = records::to_string(t.mode);
    s.row = static_cast<int>(i);
    // A stage is a small integer; anything else (NaN, 1e300) is no stage (the cast of a double
    // outside the range of int is undefined).
    s.stage = std::abs(stage[i]) < 1e6 ? static_cast<int>(stage[i]) : -1;
    s.end_state = i + 1 == rows;
    s.nu = nu[i];
    s.branch = volume_branch(iso_like, s.stage, nu, i);
    if (s.branch != "constant_volume") {
      last_branch = s.branch;
    }
    if (t.has_mode(records::Mode::kIso)) {
      s.jamming_branch = last_branch.empty() ? "compression" : last_branch;
    } else {
      s.jamming_branch = last_branch.empty() ? t.name : t.name + "." + last_branch;
    }
    if (s.branch != "constant_volume" && o.branch != "both" && s.branch != o.branch) {
      ++sum.dropped_branch;
      continue;
    }
    if (!(s.nu > nu_min)) {
      ++sum.dropped_jamming;
      continue;
    }
    if (!quasi_static.passes(i, true)) {
      continue;
    }
    if (!ends_relaxation(rate, i, rows)) {
      ++sum.dropped_not_relaxed;
      continue;
    }
    if (!finite_state_values(t, values, i, skip_nan)) {
      ++sum.dropped_nan;
      continue;
    }
    s.C_star = (*values[0].second)[i];
    s.phi_r = (*values[1].second)[i];
    s.p_star = (*values[2].second)[i];
    if (eps_dev != nullptr && std::isfinite((*eps_dev)[i])) {
      s.eps_dev = (*eps_dev)[i];
    }
    states.push_back(std::move(s));
  }
}

// The rows of the shear stage of a deviatoric test: the stage with strain_rate > 0 after the
// relaxation (stage 1), or stage 0 when the test has a single stage. Returns the stage and its
// first row (rows when there is none).
std::pair<double, std::size_t> shear_stage(const std::vector<double>& stage) {
  double max_stage = 0.0;
  for (const double v : stage) {
    max_stage = std::max(max_stage, std::isfinite(v) ? v : 0.0);
  }
  const double shear = max_stage >= 1.0 ? 1.0 : 0.0;
  for (std::size_t i = 0; i < stage.size(); ++i) {
    if (stage[i] == shear) {
      return {shear, i};
    }
  }
  return {shear, stage.size()};
}

// The shear curve of one test, or nothing (the reason in sum.skipped_tests) when it has no
// shear stage or fewer than min_shear_points rows of it pass the filters.
std::optional<ShearCurve> select_shear_curve(const records::TestRecord& t,
                                             const SelectionOptions& o, SelectionSummary& sum) {
  const bool skip_nan = o.nan_policy == "skip";
  const std::size_t rows = t.series.rows();
  const auto& nu = column_values(t, records::Column::kNu);
  const auto& stage = column_values(t, records::Column::kStage);
  const auto& eps_dev = column_values(t, records::Column::kEpsDev);
  const auto& sc = column_values(t, o.stress_column);
  const auto& fc = column_values(t, o.fabric_column);
  const QuasiStaticRule quasi_static(t, o, sum);
  const auto [shear, first] = shear_stage(stage);
  if (first == rows) {
    sum.skipped_tests.push_back(t.name + ": no shear stage");
    return std::nullopt;
  }
  // The stage starts where the previous stage ended (its last row), else at its first row.
  const std::size_t start = first > 0 ? first - 1 : first;
  ShearCurve c;
  c.test = t.name;
  c.mode = records::to_string(t.mode);
  double nu_sum = 0.0;
  int nu_n = 0;
  for (std::size_t i = start; i < rows; ++i) {
    if (i >= first && stage[i] != shear) {
      break;
    }
    for (const auto& [name, col] : {std::pair<std::string_view, const std::vector<double>*>{
                                        records::column_name(records::Column::kEpsDev), &eps_dev},
                                    {o.stress_column, &sc},
                                    {o.fabric_column, &fc}}) {
      if (!std::isfinite((*col)[i]) && !skip_nan) {
        nan_error(t, name, i, (*col)[i]);
      }
    }
    if (!std::isfinite(eps_dev[i]) || !std::isfinite(sc[i]) || !std::isfinite(fc[i]) ||
        !std::isfinite(eps_dev[start])) {
      continue;
    }
    if (i >= first && !quasi_static.passes(i, false)) {
      continue;
    }
    c.e.push_back(eps_dev[i] - eps_dev[start]);
    c.s.push_back(sc[i]);
    c.F.push_back(fc[i]);
    nu_sum += nu[i];
    ++nu_n;
  }
  if (static_cast<int>(c.e.size()) < o.min_shear_points) {
    sum.skipped_tests.push_back(t.name + ": " + std::to_string(c.e.size()) +
                                " shear rows pass the filters (selection.min_shear_points = " +
                                std::to_string(o.min_shear_points) + ")");
    return std::nullopt;
  }
  c.nu = nu_sum / nu_n;
  return c;
}

}  // namespace

SelectedData select_data(const records::RunRecord& run, const SelectionOptions& given) {
  std::string error;
  if (!given.is_valid(&error)) {
    throw std::invalid_argument(error);
  }
  SelectedData out;
  SelectionSummary& sum = out.summary;
  const SelectionOptions o = resolve_thresholds(run, given, sum);
  resolve_nu_c_guess(run, o, sum);
  const double nu_min = sum.nu_c_guess + o.nu_margin;
  for (const auto& t : run.tests) {
    if (!t.complete) {
      ++sum.dropped_incomplete_tests;
      sum.skipped_tests.push_back(t.name + ": incomplete");
      continue;
    }
    if (t.series.rows() == 0 || t.has_mode(records::Mode::kPrepare)) {
      continue;
    }
    select_states(t, o, nu_min, sum, out.states);
    if (!contains(o.anisotropy_modes, t.mode)) {
      continue;
    }
    if (auto c = select_shear_curve(t, o, sum)) {
      out.curves.push_back(std::move(*c));
    }
  }
  return out;
}

JammingDensitySeries measure_jamming_density(
    const SelectedData& data, const constitutive::IsotropicCoefficients<double>& shared) {
  JammingDensitySeries out;
  const StateSample* previous = nullptr;
  JammingDensitySample last;
  double nu_first = 0.0;
  for (const StateSample& s : data.states) {
    JammingDensitySample j;
    j.state = &s;
    if (previous == nullptr || previous->test != s.test) {
      nu_first = s.nu;
    } else {
      j.path_volumetric = last.path_volumetric + std::abs(std::log(previous->nu / s.nu));
      const double d = s.eps_dev - previous->eps_dev;
      j.path_deviatoric = last.path_deviatoric + (std::isfinite(d) ? std::abs(d) : 0.0);
    }
    j.eps_v = std::log(nu_first / s.nu);
    if (const auto n = constitutive::jamming_density_from_pressure(s.nu, s.p_star, shared)) {
      j.nu_c_p = *n;
    } else {
      ++out.undefined_p;
    }
    if (const auto n = constitutive::jamming_density_from_coordination(s.nu, s.C_star, shared)) {
      j.nu_c_C = *n;
    } else {
      ++out.undefined_C;
    }
    out.samples.push_back(j);
    last = j;
    previous = &s;
  }
  return out;
}

}  // namespace demcal::calibration
