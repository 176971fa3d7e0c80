// The isotropic block of the calibration (docs/calibration.md, "Isotropic block").
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <span>
#include <stdexcept>

#include <ceres/dynamic_autodiff_cost_function.h>

#include "demcal/constitutive/laws.hpp"
#include "fit_blocks.hpp"

namespace demcal::calibration::detail {

namespace dc = demcal::constitutive;

namespace {

// Isotropic quantities: 0 = C*, 1 = phi_r, 2 = p*.
constexpr std::array<const char*, 3> kIsoQuantities = {"C_star", "phi_r", "p_star"};

double state_value(const StateSample& s, int q) {
  return q == 0 ? s.C_star : q == 1 ? s.phi_r : s.p_star;
}

template <typename T>
T iso_model(const T& nu, const dc::IsotropicCoefficients<T>& c, int q) {
  if (q == 0) {
    return dc::corrected_coordination(nu, c);
  }
  if (q == 1) {
    return dc::rattler_fraction(nu, c);
  }
  return dc::pressure(nu, c);
}

// One residual of the isotropic block: (law(nu) - y) / scale, the law from laws.hpp. The cost
// function takes every parameter of the problem (LeastSquaresProblem); the state's jamming
// density is the parameter at nu_c_index (its branch), the shared coefficients sit at the indices
// of kIsoBounds.
struct IsoResidual {
  double nu;
  double y;
  double inv_scale;
  int q;
  int nu_c_index;
  template <typename T>
  bool operator()(T const* const* p, T* r) const {
    const dc::IsotropicCoefficients<T> c{p[0][0], p[1][0], p[2][0], p[nu_c_index][0],
                                         p[4][0], p[5][0], p[6][0], p[7][0]};
    r[0] = (iso_model(T(nu), c, q) - T(y)) * T(inv_scale);
    return true;
  }
};

struct DefaultBounds {
  const char* name;
  double lower;
  double upper;
};
// The shared coefficients and the nu_c of the first jamming branch, in parameter order.
constexpr int kNuCIndex = 3;
constexpr std::array<DefaultBounds, 8> kIsoBounds = {{{"C0", 4.0, 8.0},
                                                      {"C1", 0.0, 100.0},
                                                      {"alpha", 0.05, 3.0},
                                                      {"nu_c", 0.5, 0.9},
                                                      {"phi_c", 0.0, 1.0},
                                                      {"phi_v", 0.0, 500.0},
                                                      {"p0", 1e-6, 10.0},
                                                      {"gamma_p", -5.0, 1.0}}};

// The evolution law of nu_c along one test (docs/theory.md, "Evolution of the jamming density"):
// integrated from `start` over the test's selected states in order, one residual
// (nu_c(law) - nu_c(measured)) / kJammingScale per state with a measured value. Parameters: nu_c
// (the start of a path, nu_c0 of the law), then the seven of dc::jamming_parameter_names().
constexpr double kJammingScale = 1e-3;
struct JammingResidual {
  std::vector<double> nu, eps_dev, measured;  // measured NaN: no residual
  double start;                               // the test's own start; NaN: nu_c (p[0])
  template <typename T>
  bool operator()(T const* const* p, T* r) const {
    const dc::JammingCoefficients<T> c{p[0][0], p[1][0], p[2][0], p[3][0],
                                       p[4][0], p[5][0], p[6][0], p[7][0]};
    T n = std::isfinite(start) ? T(start) : p[0][0];
    int k = 0;
    for (std::size_t i = 0; i < nu.size(); ++i) {
      if (i > 0) {
        const double dd = eps_dev[i] - eps_dev[i - 1];
        n = dc::jamming_step(n, T(std::log(nu[i - 1] / nu[i])), T(std::isfinite(dd) ? dd : 0.0),
                             T(std::sqrt(nu[i] * nu[i - 1])), c);
      }
      if (std::isfinite(measured[i])) {
        r[k++] = (n - T(measured[i])) / T(kJammingScale);
      }
    }
    return true;
  }
};

constexpr std::array<DefaultBounds, 8> kJammingBounds = {{{"nu_c", 0.5, 0.9},
                                                          {"nu_c_compression", 0.5, 0.9},
                                                          {"nu_c_decompression", 0.5, 0.9},
                                                          {"beta_v", 0.0, 1000.0},
                                                          {"beta_d", 0.0, 1000.0},
                                                          {"nu_c_shear", 0.5, 0.9},
                                                          {"delta_shear", -0.2, 0.2},
                                                          {"k_shear", 0.0, 1000.0}}};

// The states of one test, series.samples[first, end), as the evolution law's residual: their
// nu, eps_dev and measured nu_c (from p*); `defined` counts the finite ones, and the start is the
// mean of those before any strain (NaN: set by the caller).
JammingResidual jamming_test(const JammingDensitySeries& series, std::size_t first, std::size_t end,
                             int& defined, int& n_start, double& sum) {
  JammingResidual t;
  sum = 0.0;
  n_start = 0;
  defined = 0;
  for (std::size_t k = first; k < end; ++k) {
    const JammingDensitySample& j = series.samples[k];
    t.nu.push_back(j.state->nu);
    t.eps_dev.push_back(j.state->eps_dev);
    t.measured.push_back(j.nu_c_p);
    if (std::isfinite(j.nu_c_p)) {
      ++defined;
      if (j.path_volumetric == 0.0 && j.path_deviatoric == 0.0) {
        sum += j.nu_c_p;
        ++n_start;
      }
    }
  }
  return t;
}

// The tests whose states the evolution law is fitted to: those of the fitted and the anisotropy
// modes with at least two measured values. A test of mode iso starts at nu_c (NaN), any other at
// the mean of its values before any strain, else at its first value. `residuals`: the measured
// values of the tests kept.
std::vector<JammingResidual> jamming_tests(const JammingDensitySeries& series,
                                           const CalibrationOptions& o, int& residuals) {
  std::vector<JammingResidual> tests;
  residuals = 0;
  for (std::size_t i = 0; i < series.samples.size();) {
    const StateSample& first = *series.samples[i].state;
    std::size_t end = i;
    while (end < series.samples.size() && series.samples[end].state->test == first.test) {
      ++end;
    }
    const bool fitted = contains(o.selection.modes, first.mode) ||
                        contains(o.selection.anisotropy_modes, first.mode);
    int defined = 0, n_start = 0;
    double sum = 0.0;
    JammingResidual t = jamming_test(series, i, end, defined, n_start, sum);
    i = end;
    if (!fitted || defined < 2) {
      continue;
    }
    if (first.mode == records::to_string(records::Mode::kIso)) {
      t.start = std::numeric_limits<double>::quiet_NaN();
    } else if (n_start > 0) {
      t.start = sum / n_start;
    } else {
      t.start = *std::find_if(t.measured.begin(), t.measured.end(),
                              [](double v) { return std::isfinite(v); });
    }
    residuals += defined;
    tests.push_back(std::move(t));
  }
  return tests;
}

// The parameters of the evolution law (kJammingBounds), started from the law of `params` when it
// has one, else at targets of the branch values or nu_c; nu_c keeps the flag and the bounds of
// the joint fit (capped below the lowest state).
std::vector<ParameterSpec> jamming_specs(const dc::ModelParameters& params,
                                         const dc::IsotropicCoefficients<double>& shared) {
  auto value_or = [&params](const std::string& name, double fallback) {
    return params.index(name) >= 0 ? params.value(name) : fallback;
  };
  const bool evolving = params.jamming_law() == dc::JammingLaw::kEvolving;
  const std::array<double, 8> guess = {shared.nu_c,
                                       value_or("nu_c.compression", shared.nu_c),
                                       value_or("nu_c.decompression", shared.nu_c),
                                       10.0,
                                       10.0,
                                       shared.nu_c,
                                       0.0,
                                       10.0};
  std::vector<ParameterSpec> specs;
  for (std::size_t k = 0; k < kJammingBounds.size(); ++k) {
    const std::string name =
        k == 0 ? std::string("nu_c")
               : std::string(dc::ModelParameters::kJammingPrefix) + kJammingBounds[k].name;
    dc::Parameter start;
    start.name = name;
    start.value = guess[k];
    const bool given = k == 0 || evolving;
    specs.push_back(spec_from(given ? params.at(name) : start, kJammingBounds[k].lower,
                              kJammingBounds[k].upper));
  }
  return specs;
}

// The fitted law into params: the evolving law with its coefficients, each parameter with its
// value, flag, bounds and standard error; and the fit's warnings.
void adopt_jamming_law(const FitResult& f, const std::vector<ParameterSpec>& specs,
                       dc::ModelParameters& params, CalibrationReport& rep) {
  params.set_jamming_law(dc::JammingLaw::kEvolving,
                         std::span<const double>(f.values).subspan(1, specs.size() - 1));
  for (std::size_t k = 0; k < specs.size(); ++k) {
    dc::Parameter& p = params.at(specs[k].name);
    p.value = f.values[k];
    p.fixed = specs[k].fixed;
    p.lower = specs[k].lower;
    p.upper = specs[k].upper;
    p.std_error = f.std_errors[k];
  }
  add_fit_warnings("jamming law", f, rep.warnings);
}

// Fits the evolution law of nu_c to the jamming density of every state (measure_jamming_density)
// of the tests of the fitted and the anisotropy modes; tests of other modes (UNI by default) stay
// out, as its cross-validation. A test of mode iso starts at nu_c, fitted with the law (the start
// of a path, from the packing compressed out of the gas), any other at the mean of its values
// before any strain. The law is adopted when the fit converges and the data determine every
// parameter; otherwise nu_c stays constant (the file has no [jamming] law, which says so: records
// whose nu_c does not move, or too few states, are no fault of the fit).
void fit_jamming_law(const SelectedData& data, const CalibrationOptions& o,
                     dc::ModelParameters& params, CalibrationReport& rep) {
  const dc::IsotropicCoefficients<double> shared = params.coefficients().iso;
  const JammingDensitySeries series = measure_jamming_density(data, shared);
  int residuals = 0;
  std::vector<JammingResidual> tests = jamming_tests(series, o, residuals);
  if (tests.empty() || residuals <= static_cast<int>(kJammingBounds.size())) {
    return;
  }
  const std::vector<ParameterSpec> specs = jamming_specs(params, shared);
  LeastSquaresProblem problem(specs);
  for (auto& t : tests) {
    const int n = static_cast<int>(std::count_if(t.measured.begin(), t.measured.end(),
                                                 [](double v) { return std::isfinite(v); }));
    auto* cost = new ceres::DynamicAutoDiffCostFunction<JammingResidual, 8>(
        new JammingResidual(std::move(t)));
    for (std::size_t k = 0; k < specs.size(); ++k) {
      cost->AddParameterBlock(1);
    }
    cost->SetNumResiduals(n);
    problem.add_residual_block(cost, "nu_c");
  }
  FitResult f;
  try {
    f = problem.solve(o.isotropic.solver);
  } catch (const std::runtime_error&) {
    return;
  }
  if (!f.converged || !f.unidentifiable.empty()) {
    return;
  }
  adopt_jamming_law(f, specs, params, rep);
}

// The states of the fitted modes (rep.isotropic_states, and rep.selection.dropped_mode the
// others); DataError when there are none.
std::vector<const StateSample*> select_fit_states(const SelectedData& data,
                                                  const CalibrationOptions& o,
                                                  CalibrationReport& rep) {
  std::vector<const StateSample*> fit_states;
  for (const auto& s : data.states) {
    if (contains(o.selection.modes, s.mode)) {
      fit_states.push_back(&s);
    }
  }
  rep.isotropic_states = static_cast<int>(fit_states.size());
  rep.selection.dropped_mode = static_cast<int>(data.states.size() - fit_states.size());
  if (fit_states.empty()) {
    std::string modes;
    for (const auto& m : o.selection.modes) {
      modes += (modes.empty() ? "" : ",") + m;
    }
    throw DataError("no state of the modes " + modes +
                    " passes the selection (nu > nu_c_guess + nu_margin = " +
                    num(rep.selection.nu_c_guess + o.selection.nu_margin) +
                    ", quasi-static, branch and relaxed rules); all points below jamming, or the "
                    "filters too strict?");
  }
  return fit_states;
}

// The jamming branches of the fitted states (StateSample::jamming_branch): "compression" first
// when present (its nu_c is the model's "nu_c", where a path starts), then in order of first
// appearance; the parameter index of each branch's nu_c (kIsoBounds with the first branch's
// nu_c in the place of nu_c, then the nu_c of the other branches); the lowest nu of each.
struct Branches {
  std::vector<std::string> names;
  std::map<std::string, int> index;
  std::map<std::string, double> lowest;
};

Branches jamming_branches(const std::vector<const StateSample*>& fit_states) {
  Branches b;
  for (const auto* s : fit_states) {
    if (b.index.emplace(s->jamming_branch, 0).second) {
      b.names.push_back(s->jamming_branch);
      b.lowest[s->jamming_branch] = s->nu;
    }
    b.lowest[s->jamming_branch] = std::min(b.lowest[s->jamming_branch], s->nu);
  }
  const auto comp = std::find(b.names.begin(), b.names.end(), "compression");
  if (comp != b.names.end()) {
    std::rotate(b.names.begin(), comp, comp + 1);
  }
  for (std::size_t k = 0; k < b.names.size(); ++k) {
    b.index[b.names[k]] = k == 0 ? kNuCIndex : static_cast<int>(kIsoBounds.size() + k - 1);
  }
  return b;
}

// The nu_c of one branch. The first branch is nu_c itself (where a path starts); the others are
// "nu_c.<branch>". A held nu_c holds every branch; otherwise another branch's own entry of
// `params` (an earlier fit's) gives start, bounds and flag, else nu_c does. Every fitted state
// stays above jamming for every admissible nu_c of its branch: the objective is smooth (no state
// crosses the branch of the laws at x = 0). DataError for a fixed nu_c at or above that state.
ParameterSpec branch_nu_c_spec(const std::string& branch, const Branches& branches,
                               const dc::ModelParameters& params) {
  const dc::Parameter& plain = params.at("nu_c");
  const bool first = branch == branches.names.front();
  const std::string name =
      first ? std::string("nu_c") : std::string(dc::ModelParameters::kBranchPrefix) + branch;
  const bool own = !first && !plain.fixed && params.index(name) >= 0;
  ParameterSpec s = spec_from(own ? params.at(name) : plain, kIsoBounds[kNuCIndex].lower,
                              kIsoBounds[kNuCIndex].upper);
  s.name = name;
  const double lowest = branches.lowest.at(branch);
  const double cap = lowest * (1.0 - 1e-9);
  s.upper = std::min(*s.upper, cap);
  if (*s.lower > *s.upper) {
    s.lower = std::min(*s.lower, 0.9 * cap);
  }
  if (!s.fixed) {
    s.value = std::clamp(s.value, *s.lower, *s.upper);
  } else if (s.value >= lowest) {
    throw DataError(name + " is fixed at " + num(s.value) +
                    ", at or above the lowest selected volume fraction " + num(lowest) +
                    " of that branch");
  }
  return s;
}

// The residuals of the isotropic block: one per fitted state and quantity in use, grouped by
// quantity, scaled as io.weighting says.
void add_iso_residuals(const std::vector<const StateSample*>& fit_states, const Branches& branches,
                       const IsotropicOptions& io, const std::array<bool, 3>& use,
                       std::size_t num_params, LeastSquaresProblem& problem) {
  for (int q = 0; q < 3; ++q) {
    if (!use[q]) {
      continue;
    }
    std::vector<double> y;
    for (const auto* s : fit_states) {
      y.push_back(state_value(*s, q));
    }
    const std::vector<double> inv = inverse_scales(y, io.weighting, io.relative_floor);
    for (std::size_t i = 0; i < y.size(); ++i) {
      auto* cost = new ceres::DynamicAutoDiffCostFunction<IsoResidual, 4>(new IsoResidual{
          fit_states[i]->nu, y[i], inv[i], q, branches.index.at(fit_states[i]->jamming_branch)});
      for (std::size_t k = 0; k < num_params; ++k) {
        cost->AddParameterBlock(1);
      }
      cost->SetNumResiduals(1);
      problem.add_residual_block(cost, kIsoQuantities[q]);
    }
  }
}

// The isotropic fit into params: the shared coefficients with their values, bounds and standard
// errors, and every branch's nu_c (the first also as nu_c).
void store_iso_fit(const FitResult& f, const std::vector<ParameterSpec>& specs,
                   const Branches& branches, dc::ModelParameters& params) {
  params.clear_branch_nu_c();
  for (std::size_t i = 0; i < specs.size(); ++i) {
    dc::Parameter fitted;
    fitted.value = f.values[i];
    fitted.fixed = specs[i].fixed;
    fitted.lower = specs[i].lower;
    fitted.upper = specs[i].upper;
    fitted.std_error = f.std_errors[i];
    const bool branch = specs[i].name.starts_with(dc::ModelParameters::kBranchPrefix);
    if (branch || static_cast<int>(i) == kNuCIndex) {
      params.set_branch_nu_c(branch
                                 ? specs[i].name.substr(dc::ModelParameters::kBranchPrefix.size())
                                 : branches.names.front(),
                             fitted);
    }
    if (!branch) {
      dc::Parameter& p = params.at(specs[i].name);
      p.value = fitted.value;
      p.lower = fitted.lower;
      p.upper = fitted.upper;
      p.std_error = fitted.std_error;
    }
  }
}

// Quality per mode (fit or prediction), and of the end states of the deviatoric tests: a state
// of a fitted branch with its branch's nu_c, any other with nu_c.
void iso_quality(const SelectedData& data, const CalibrationOptions& o, const Branches& branches,
                 const std::array<bool, 3>& use, const dc::ModelParameters& params,
                 CalibrationReport& rep) {
  const FitResult& f = rep.isotropic;
  const dc::IsotropicCoefficients<double> c0 = params.coefficients().iso;
  auto coefficients = [&](const StateSample& s) {
    dc::IsotropicCoefficients<double> c = c0;
    const auto it = branches.index.find(s.jamming_branch);
    if (it != branches.index.end() && contains(o.selection.modes, s.mode)) {
      c.nu_c = f.values[static_cast<std::size_t>(it->second)];
    }
    return c;
  };
  std::map<std::string, std::vector<const StateSample*>> sets;
  for (const auto& s : data.states) {
    sets[s.mode].push_back(&s);
    if (s.end_state && (s.mode == records::to_string(records::Mode::kD2) ||
                        s.mode == records::to_string(records::Mode::kD3))) {
      sets[s.mode + "_end"].push_back(&s);
    }
  }
  for (const auto& [mode, states] : sets) {
    const std::string base = mode.substr(0, mode.find('_'));
    for (int q = 0; q < 3; ++q) {
      std::vector<double> y, m;
      for (const auto* s : states) {
        y.push_back(state_value(*s, q));
        m.push_back(iso_model(s->nu, coefficients(*s), q));
      }
      QualityFigures qf = quality(m, y, o.isotropic.relative_floor);
      qf.block = "isotropic";
      qf.mode = mode;
      qf.quantity = kIsoQuantities[q];
      qf.role = contains(o.selection.modes, base) && use[q] ? "fit" : "prediction";
      rep.quality.push_back(qf);
    }
  }
}

}  // namespace

// Isotropic block: the fitted states and their jamming branches, the joint fit of C*, phi_r and
// p* over the shared coefficients and each branch's nu_c, its quality, then the evolution law of
// nu_c (fit_jamming_law).
void fit_isotropic(const SelectedData& data, const CalibrationOptions& o,
                   dc::ModelParameters& params, CalibrationReport& rep) {
  const IsotropicOptions& io = o.isotropic;
  const std::vector<const StateSample*> fit_states = select_fit_states(data, o, rep);
  const Branches branches = jamming_branches(fit_states);
  std::vector<ParameterSpec> specs;
  for (const auto& b : kIsoBounds) {
    specs.push_back(std::string(b.name) == "nu_c"
                        ? branch_nu_c_spec(branches.names.front(), branches, params)
                        : spec_from(params.at(b.name), b.lower, b.upper));
  }
  for (std::size_t k = 1; k < branches.names.size(); ++k) {
    specs.push_back(branch_nu_c_spec(branches.names[k], branches, params));
  }
  LeastSquaresProblem problem(specs);
  const std::array<bool, 3> use = {io.fit_C_star, io.fit_phi_r, io.fit_p_star};
  add_iso_residuals(fit_states, branches, io, use, specs.size(), problem);
  try {
    rep.isotropic = problem.solve(io.solver);
  } catch (const std::runtime_error& e) {
    throw DataError(std::string("isotropic block: ") + e.what() + " (" +
                    std::to_string(fit_states.size()) + " selected state(s))");
  }
  store_iso_fit(rep.isotropic, specs, branches, params);
  add_fit_warnings("isotropic block", rep.isotropic, rep.warnings);
  iso_quality(data, o, branches, use, params, rep);
  fit_jamming_law(data, o, params, rep);
}

}  // namespace demcal::calibration::detail
