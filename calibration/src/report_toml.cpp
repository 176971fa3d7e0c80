// The [calibration] tables of the parameter file (docs/parameter-file.md), written with toml++.
#include <cmath>
#include <cstdint>
#include <limits>
#include <sstream>

#include <toml++/toml.h>

#include "demcal/calibration/calibrate.hpp"

namespace demcal::calibration {

namespace dc = demcal::constitutive;

namespace {

constexpr std::int64_t kReportSchemaVersion = 1;

// Basic strings with escapes only. toml++'s default flags allow literal ('...') and multi-line
// ('''...''') strings, which it writes raw: a test name holding ''' and a line break ended its
// string and wrote keys and tables of its own. Without allow_unicode_strings every non-ASCII
// character is escaped too, so that the report, like the model part (common::toml_basic_string),
// is printable ASCII; invalid UTF-8 is escaped byte by byte (U+0080..U+00FF).
constexpr toml::format_flags kFormatFlags = toml::format_flags::indentation;

toml::array strings(const std::vector<std::string>& v) {
  toml::array a;
  for (const auto& s : v) {
    a.push_back(s);
  }
  return a;
}

void put_solver(toml::table& t, const SolverOptions& s) {
  t.insert_or_assign("loss", std::string(loss_name(s.loss)));
  t.insert_or_assign("loss_scale", s.loss_scale);
  t.insert_or_assign("global", s.global.enabled);
  t.insert_or_assign("global_algorithm", std::string(global_algorithm_name(s.global.algorithm)));
  t.insert_or_assign("global_max_evaluations", static_cast<std::int64_t>(s.global.max_evaluations));
  t.insert_or_assign("global_seed", static_cast<std::int64_t>(s.global.seed));
  t.insert_or_assign("max_iterations", static_cast<std::int64_t>(s.max_iterations));
  t.insert_or_assign("function_tolerance", s.function_tolerance);
  t.insert_or_assign("gradient_tolerance", s.gradient_tolerance);
  t.insert_or_assign("parameter_tolerance", s.parameter_tolerance);
  t.insert_or_assign("rank_tolerance", s.rank_tolerance);
}

// Objective values, convergence, rank check and correlation of one fit.
void put_fit(toml::table& t, const FitResult& f) {
  t.insert_or_assign("initial_cost", f.initial_cost);
  if (f.global_used) {
    t.insert_or_assign("global_cost", f.global_cost);
    t.insert_or_assign("global_evaluations", static_cast<std::int64_t>(f.global_evaluations));
    t.insert_or_assign("global_status", f.global_status);
  }
  t.insert_or_assign("final_cost", f.final_cost);
  t.insert_or_assign("polished_from", f.polished_from);
  t.insert_or_assign("covariance_method", f.covariance_method);
  t.insert_or_assign("residuals", static_cast<std::int64_t>(f.num_residuals));
  t.insert_or_assign("free_parameters", static_cast<std::int64_t>(f.num_free));
  t.insert_or_assign("residual_variance", f.residual_variance);
  t.insert_or_assign("converged", f.converged);
  t.insert_or_assign("termination", f.termination);
  t.insert_or_assign("unidentifiable", strings(f.unidentifiable));
  t.insert_or_assign("rank_message", f.rank_message);
  t.insert_or_assign("at_bounds", strings(f.at_bounds));
}

toml::table correlation(const FitResult& f) {
  toml::table c;
  c.insert_or_assign("names", strings(f.free_names));
  toml::array rows;
  for (int i = 0; i < f.correlation.rows(); ++i) {
    toml::array row;
    for (int j = 0; j < f.correlation.cols(); ++j) {
      row.push_back(f.correlation(i, j));
    }
    rows.push_back(std::move(row));
  }
  c.insert_or_assign("matrix", std::move(rows));
  return c;
}

// name = value and name_std_error = s for each parameter of a fit, with a prefix.
void put_values(toml::table& t, const FitResult& f, const std::string& prefix,
                const std::vector<std::string>& labels) {
  for (std::size_t i = 0; i < f.values.size(); ++i) {
    const std::string key = prefix + labels[i];
    t.insert_or_assign(key, f.values[i]);
    if (f.std_errors[i]) {
      t.insert_or_assign(key + "_std_error", *f.std_errors[i]);
    }
  }
}

// A seed as a TOML integer, or as a decimal string above the largest TOML integer (2^63 - 1).
void push_seed(toml::array& a, std::uint64_t seed) {
  if (seed <= static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max())) {
    a.push_back(static_cast<std::int64_t>(seed));
  } else {
    a.push_back(std::to_string(seed));
  }
}

// [calibration.provenance]: the records, their seed and versions, and the time of the fit.
toml::table provenance_table(const Provenance& p) {
  toml::table prov;
  prov.insert_or_assign("records_path", p.records_path);
  prov.insert_or_assign("records_sha256", p.records_sha256);
  if (p.seed <= static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max())) {
    prov.insert_or_assign("seed", static_cast<std::int64_t>(p.seed));
  } else {
    prov.insert_or_assign("seed", std::to_string(p.seed));
  }
  prov.insert_or_assign("records_demcal_version", p.records_demcal_version);
  prov.insert_or_assign("demcal_version", p.demcal_version);
  prov.insert_or_assign("date", p.date);
  return prov;
}

// [calibration.selection.counts]: the rows seen, the states fitted and the rows dropped, by
// reason.
toml::table selection_counts(const SelectionSummary& ss, int isotropic_states) {
  toml::table counts;
  counts.insert_or_assign("rows_seen", static_cast<std::int64_t>(ss.rows_seen));
  counts.insert_or_assign("states_fitted", static_cast<std::int64_t>(isotropic_states));
  counts.insert_or_assign("dropped_incomplete_tests",
                          static_cast<std::int64_t>(ss.dropped_incomplete_tests));
  counts.insert_or_assign("dropped_other_modes", static_cast<std::int64_t>(ss.dropped_mode));
  counts.insert_or_assign("dropped_branch", static_cast<std::int64_t>(ss.dropped_branch));
  counts.insert_or_assign("dropped_jamming", static_cast<std::int64_t>(ss.dropped_jamming));
  counts.insert_or_assign("dropped_quasi_static",
                          static_cast<std::int64_t>(ss.dropped_quasi_static));
  counts.insert_or_assign("dropped_not_relaxed", static_cast<std::int64_t>(ss.dropped_not_relaxed));
  counts.insert_or_assign("dropped_nan", static_cast<std::int64_t>(ss.dropped_nan));
  counts.insert_or_assign("skipped_tests", strings(ss.skipped_tests));
  return counts;
}

// [calibration.selection]: the selection options, the thresholds used and the counts.
toml::table selection_table(const SelectionOptions& so, const SelectionSummary& ss,
                            int isotropic_states) {
  toml::table sel;
  sel.insert_or_assign("modes", strings(so.modes));
  sel.insert_or_assign("branch", so.branch);
  sel.insert_or_assign("nu_margin", so.nu_margin);
  sel.insert_or_assign("nu_c_guess", ss.nu_c_guess);
  sel.insert_or_assign("nu_c_guess_estimated", ss.nu_c_guess_estimated);
  sel.insert_or_assign("jammed_p_star", so.jammed_p_star);
  // The thresholds used (the records' where so asked) and where each came from; a summary not
  // made by select_data has no source and shows the options.
  const bool resolved = !ss.max_inertial_number_source.empty();
  sel.insert_or_assign("max_inertial_number",
                       resolved ? ss.max_inertial_number : so.max_inertial_number);
  sel.insert_or_assign("max_inertial_number_source",
                       resolved ? ss.max_inertial_number_source : so.max_inertial_number_source);
  sel.insert_or_assign("max_kinetic_ratio", resolved ? ss.max_kinetic_ratio : so.max_kinetic_ratio);
  sel.insert_or_assign("max_kinetic_ratio_source",
                       resolved ? ss.max_kinetic_ratio_source : so.max_kinetic_ratio_source);
  sel.insert_or_assign("relaxed_only", so.relaxed_only);
  sel.insert_or_assign("nan_policy", so.nan_policy);
  sel.insert_or_assign("anisotropy_modes", strings(so.anisotropy_modes));
  sel.insert_or_assign("stress_column", so.stress_column);
  sel.insert_or_assign("fabric_column", so.fabric_column);
  sel.insert_or_assign("min_shear_points", static_cast<std::int64_t>(so.min_shear_points));
  sel.insert_or_assign("counts", selection_counts(ss, isotropic_states));
  return sel;
}

// One table per element of v, table(element) each, in order.
template <typename T, typename Table>
toml::array table_array(const std::vector<T>& v, Table table) {
  toml::array a;
  for (const T& e : v) {
    a.push_back(table(e));
  }
  return a;
}

// One residual group of a fit, with its own variance (docs/calibration.md, "Uncertainties").
toml::table group_table(const ResidualGroup& g) {
  toml::table t;
  t.insert_or_assign("name", g.name);
  t.insert_or_assign("residuals", static_cast<std::int64_t>(g.residuals));
  t.insert_or_assign("sigma", g.sigma);
  t.insert_or_assign("degrees_of_freedom", g.degrees_of_freedom);
  t.insert_or_assign("rss", g.rss);
  t.insert_or_assign("weight", g.weight);
  t.insert_or_assign("estimated", g.estimated);
  return t;
}

// [calibration.isotropic]: the options of the isotropic block and its fit.
toml::table isotropic_table(const IsotropicOptions& io, const FitResult& f) {
  toml::table iso;
  std::vector<std::string> quantities;
  if (io.fit_C_star) {
    quantities.emplace_back("C_star");
  }
  if (io.fit_phi_r) {
    quantities.emplace_back("phi_r");
  }
  if (io.fit_p_star) {
    quantities.emplace_back("p_star");
  }
  iso.insert_or_assign("quantities", strings(quantities));
  iso.insert_or_assign("weighting", std::string(weighting_name(io.weighting)));
  iso.insert_or_assign("relative_floor", io.relative_floor);
  put_solver(iso, io.solver);
  put_fit(iso, f);
  iso.insert_or_assign("weighted_cost", f.weighted_cost);
  iso.insert_or_assign("reweighting_iterations",
                       static_cast<std::int64_t>(f.reweighting_iterations));
  iso.insert_or_assign("reweighting_converged", f.reweighting_converged);
  iso.insert_or_assign("groups", table_array(f.groups, group_table));
  iso.insert_or_assign("correlation", correlation(f));
  return iso;
}

// One entry of [[calibration.anisotropy.tests]]: a curve's fits of s and F_d, their laws,
// quality, costs, convergence and rank check.
toml::table shear_fit_table(const ShearFit& sf) {
  toml::table t;
  t.insert_or_assign("test", sf.test);
  t.insert_or_assign("mode", sf.mode);
  t.insert_or_assign("nu", sf.nu);
  t.insert_or_assign("points", static_cast<std::int64_t>(sf.points));
  put_values(t, sf.stress, "", {"s_max", "s0", "beta_s", "s_overshoot", "s_softening"});
  put_values(t, sf.fabric, "", {"F_max", "F0", "beta_F", "F_overshoot", "F_softening"});
  t.insert_or_assign("stress_law", sf.stress_law);
  t.insert_or_assign("fabric_law", sf.fabric_law);
  if (sf.stress_model_y0) {
    t.insert_or_assign("s0_model", *sf.stress_model_y0);
  }
  if (sf.fabric_model_y0) {
    t.insert_or_assign("F0_model", *sf.fabric_model_y0);
  }
  t.insert_or_assign("stress_rms", sf.stress_rms);
  t.insert_or_assign("stress_r_squared", sf.stress_r_squared);
  t.insert_or_assign("fabric_rms", sf.fabric_rms);
  t.insert_or_assign("fabric_r_squared", sf.fabric_r_squared);
  t.insert_or_assign("stress_initial_cost", sf.stress.initial_cost);
  t.insert_or_assign("stress_global_cost", sf.stress.global_used ? sf.stress.global_cost : 0.0);
  t.insert_or_assign("stress_final_cost", sf.stress.final_cost);
  t.insert_or_assign("fabric_initial_cost", sf.fabric.initial_cost);
  t.insert_or_assign("fabric_global_cost", sf.fabric.global_used ? sf.fabric.global_cost : 0.0);
  t.insert_or_assign("fabric_final_cost", sf.fabric.final_cost);
  t.insert_or_assign("stress_converged", sf.stress.converged);
  t.insert_or_assign("fabric_converged", sf.fabric.converged);
  t.insert_or_assign("stress_at_bounds", strings(sf.stress.at_bounds));
  t.insert_or_assign("fabric_at_bounds", strings(sf.fabric.at_bounds));
  std::vector<std::string> und = sf.stress.unidentifiable;
  for (const auto& n : sf.fabric.unidentifiable) {
    und.push_back("F:" + n);
  }
  t.insert_or_assign("unidentifiable", strings(und));
  return t;
}

// One entry of [[calibration.anisotropy.forms_tried]]: a form of one quantity, whether it was
// fitted, chosen and admissible, and (fitted) its criteria, coefficients and correlation.
toml::table form_fit_table(const FormFit& f) {
  toml::table t;
  t.insert_or_assign("quantity", f.quantity);
  t.insert_or_assign("form", std::string(dc::form_name(f.kind)));
  t.insert_or_assign("fitted", f.fitted);
  t.insert_or_assign("chosen", f.chosen);
  t.insert_or_assign("admissible", f.admissible);
  t.insert_or_assign("note", f.note);
  t.insert_or_assign("tests", static_cast<std::int64_t>(f.n));
  t.insert_or_assign("left_out", strings(f.left_out));
  t.insert_or_assign("free_coefficients", static_cast<std::int64_t>(f.k));
  if (!f.fitted) {
    return t;
  }
  t.insert_or_assign("converged", f.fit.converged);
  t.insert_or_assign("rss", f.rss);
  t.insert_or_assign("aic", f.aic);
  t.insert_or_assign("bic", f.bic);
  toml::table coeffs;
  toml::table errors;
  for (std::size_t i = 0; i < f.fit.values.size(); ++i) {
    coeffs.insert_or_assign(f.fit.names[i], f.fit.values[i]);
    if (f.fit.std_errors[i]) {
      errors.insert_or_assign(f.fit.names[i], *f.fit.std_errors[i]);
    }
  }
  t.insert_or_assign("coefficients", std::move(coeffs));
  t.insert_or_assign("std_errors", std::move(errors));
  t.insert_or_assign("correlation", correlation(f.fit));
  return t;
}

// [calibration.anisotropy]: the options of the anisotropy block, the shear fits and the forms.
toml::table anisotropy_table(const AnisotropyOptions& ao, const CalibrationReport& r) {
  toml::table an;
  an.insert_or_assign("enabled", ao.enabled);
  an.insert_or_assign("weighting", std::string(weighting_name(ao.weighting)));
  an.insert_or_assign("relative_floor", ao.relative_floor);
  an.insert_or_assign("criterion", std::string(criterion_name(ao.criterion)));
  toml::array forms;
  for (const auto k : ao.forms) {
    forms.push_back(std::string(dc::form_name(k)));
  }
  an.insert_or_assign("forms", std::move(forms));
  an.insert_or_assign("power_x0", ao.power_x0);
  an.insert_or_assign("power_x0_fitted", ao.fit_power_x0);
  put_solver(an, ao.solver);
  an.insert_or_assign("tests", table_array(r.shear_fits, shear_fit_table));
  an.insert_or_assign("forms_tried", table_array(r.forms, form_fit_table));
  return an;
}

// One entry of [[calibration.quality]]: the fit quality of one block, mode, quantity and role.
toml::table quality_table(const QualityFigures& q) {
  toml::table t;
  t.insert_or_assign("block", q.block);
  t.insert_or_assign("mode", q.mode);
  t.insert_or_assign("quantity", q.quantity);
  t.insert_or_assign("role", q.role);
  t.insert_or_assign("points", static_cast<std::int64_t>(q.points));
  t.insert_or_assign("rms", q.rms);
  t.insert_or_assign("max_relative_error", q.max_relative_error);
  t.insert_or_assign("r_squared", q.r_squared);
  return t;
}

// [calibration.replicas]: the seeds, failed fits and warnings of the replicas, and per parameter
// only the replicas counted (ReplicaSpread): their seeds and values, n, mean, std_dev (nan when
// n < 2) and the replicas left out with the reason.
toml::table replicas_table(const ReplicaSpread& rs) {
  toml::table rep;
  toml::array seeds;
  for (const auto seed : rs.seeds) {
    push_seed(seeds, seed);
  }
  rep.insert_or_assign("seeds", std::move(seeds));
  rep.insert_or_assign("failed", strings(rs.failed));
  rep.insert_or_assign("warnings", strings(rs.warnings));
  toml::table params;
  for (std::size_t j = 0; j < rs.parameters.size(); ++j) {
    toml::table t;
    toml::array counted;
    toml::array values;
    for (std::size_t k = 0; k < rs.values.size(); ++k) {
      if (!std::isnan(rs.values[k][j])) {
        push_seed(counted, rs.seeds[k]);
        values.push_back(rs.values[k][j]);
      }
    }
    t.insert_or_assign("n", static_cast<std::int64_t>(rs.n[j]));
    t.insert_or_assign("seeds", std::move(counted));
    t.insert_or_assign("values", std::move(values));
    t.insert_or_assign("mean", rs.mean[j]);
    t.insert_or_assign("std_dev", rs.std_dev[j]);
    t.insert_or_assign("left_out", strings(rs.left_out[j]));
    params.insert_or_assign(rs.parameters[j], std::move(t));
  }
  rep.insert_or_assign("parameters", std::move(params));
  return rep;
}

}  // namespace

// The [calibration] table, one sub-table per part of the report (each above), and the status.
std::string report_to_toml(const CalibrationReport& r, const CalibrationOptions& o) {
  toml::table cal;
  cal.insert_or_assign("schema_version", kReportSchemaVersion);
  cal.insert_or_assign("provenance", provenance_table(r.provenance));
  cal.insert_or_assign("selection", selection_table(o.selection, r.selection, r.isotropic_states));
  cal.insert_or_assign("isotropic", isotropic_table(o.isotropic, r.isotropic));
  cal.insert_or_assign("anisotropy", anisotropy_table(o.anisotropy, r));
  cal.insert_or_assign("quality", table_array(r.quality, quality_table));
  if (r.replicas) {
    cal.insert_or_assign("replicas", replicas_table(*r.replicas));
  }
  cal.insert_or_assign("status", std::string(r.warnings.empty() ? "ok" : "warnings"));
  cal.insert_or_assign("warnings", strings(r.warnings));

  toml::table root;
  root.insert_or_assign("calibration", std::move(cal));
  std::ostringstream os;
  os << "# Calibration report (docs/parameter-file.md, \"[calibration]\"); not read by the "
        "model.\n";
  os << toml::toml_formatter(root, kFormatFlags) << "\n";
  return os.str();
}

}  // namespace demcal::calibration
