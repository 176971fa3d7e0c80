// The anisotropy block of the calibration (docs/calibration.md, "Anisotropy block").
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <optional>
#include <tuple>

#include <ceres/autodiff_cost_function.h>
#include <ceres/dynamic_autodiff_cost_function.h>

#include "demcal/constitutive/laws.hpp"
#include "fit_blocks.hpp"

namespace demcal::calibration::detail {

namespace dc = demcal::constitutive;

namespace {

// One residual of a shear curve: the closed-form saturation law of laws.hpp.
struct SaturationResidual {
  double e;
  double y;
  double inv_scale;
  template <typename T>
  bool operator()(const T* y_max, const T* y0, const T* beta, T* r) const {
    r[0] = (dc::saturation_closed_form(T(e), y0[0], beta[0], y_max[0]) - T(y)) * T(inv_scale);
    return true;
  }
};

// One residual of a shear curve under the overshoot law of laws.hpp.
struct OvershootResidual {
  double e;
  double y;
  double inv_scale;
  template <typename T>
  bool operator()(const T* y_max, const T* y0, const T* beta, const T* dy, const T* k, T* r) const {
    r[0] = (dc::overshoot_closed_form(T(e), y0[0], beta[0], y_max[0], dy[0], k[0]) - T(y)) *
           T(inv_scale);
    return true;
  }
};

// The overshoot law with the softening rate tied to the rise rate, k = beta.
struct TiedOvershootResidual {
  double e;
  double y;
  double inv_scale;
  template <typename T>
  bool operator()(const T* y_max, const T* y0, const T* beta, const T* dy, T* r) const {
    r[0] = (dc::overshoot_closed_form(T(e), y0[0], beta[0], y_max[0], dy[0], beta[0]) - T(y)) *
           T(inv_scale);
    return true;
  }
};

// One residual of a form fit: f(x) - y with f from forms.hpp.
// (form(x) - y) / sigma: one test's value of a coefficient, weighted by its standard error.
struct FormResidual {
  dc::FormKind kind;
  int count;
  double x;
  double y;
  double inv_sigma;
  template <typename T>
  bool operator()(T const* const* p, T* r) const {
    std::array<T, dc::kMaxFormCoefficients> c{};
    for (int k = 0; k < dc::kMaxFormCoefficients; ++k) {
      c[k] = k < count ? p[k][0] : T(0.0);
    }
    r[0] = (dc::evaluate_form(kind, c, T(x)) - T(y)) * T(inv_sigma);
    return true;
  }
};

// One point of one curve in the joint fit of the overshoot law's forms: the forms of beta, y_max,
// dy, k (coefficients first, in that order), then every curve's y0, of which this curve's.
struct JointOvershootResidual {
  std::array<dc::FormKind, 4> kinds;
  std::array<int, 4> counts;
  int y0_index;
  double x;
  double e;
  double y;
  double inv_scale;
  template <typename T>
  bool operator()(T const* const* p, T* r) const {
    std::array<T, 4> v;
    int i = 0;
    for (int q = 0; q < 4; ++q) {
      std::array<T, dc::kMaxFormCoefficients> c{};
      for (int k = 0; k < counts[q]; ++k) {
        c[k] = p[i++][0];
      }
      v[q] = dc::evaluate_form(kinds[q], c, T(x));
    }
    r[0] = (dc::overshoot_closed_form(T(e), p[y0_index][0], v[0], v[1], v[2], v[3]) - T(y)) *
           T(inv_scale);
    return true;
  }
};

// The smallest offset x0 of a power form fitted with its offset (FormKind::kPower).
constexpr double kMinPowerX0 = 1e-6;

// The form `kind` with coefficients `specs` fitted to the values y +- sigma at x.
FitResult solve_form(dc::FormKind kind, const std::vector<ParameterSpec>& specs,
                     const std::vector<double>& x, const std::vector<double>& y,
                     const std::vector<double>& sigma, const SolverOptions& so) {
  LeastSquaresProblem problem(specs);
  const int count = static_cast<int>(specs.size());
  for (std::size_t i = 0; i < y.size(); ++i) {
    auto* cost = new ceres::DynamicAutoDiffCostFunction<FormResidual, 4>(
        new FormResidual{kind, count, x[i], y[i], 1.0 / sigma[i]});
    for (int k = 0; k < count; ++k) {
      cost->AddParameterBlock(1);
    }
    cost->SetNumResiduals(1);
    problem.add_residual_block(cost);
  }
  return problem.solve(so);
}

// Start of the fitted offset of a power form a (x + x0)^b: the x0 of a log-spaced grid from 1e-3
// to 10 whose fit of a and b (x0 held) has the lowest cost. With x0 free from the start, the
// polish drifts along the valley where a, b and x0 trade off (b -> -infinity, x0 -> infinity is
// the exponential) and stops far from the minimum; the grid puts it in the right basin.
double best_power_offset(std::vector<ParameterSpec> specs, const std::vector<double>& x,
                         const std::vector<double>& y, const std::vector<double>& sigma,
                         const SolverOptions& so) {
  specs[2].fixed = true;
  double best = 0.1;
  double best_cost = std::numeric_limits<double>::infinity();
  for (int i = 0; i <= 16; ++i) {
    specs[2].value = 1e-3 * std::pow(10.0, i / 4.0);
    try {
      const FitResult f = solve_form(dc::FormKind::kPower, specs, x, y, sigma, so);
      if (f.final_cost < best_cost) {
        best_cost = f.final_cost;
        best = specs[2].value;
      }
    } catch (const std::exception&) {
      continue;  // an offset the solver cannot start from; the others decide
    }
  }
  return best;
}

FitResult fit_saturation(const ShearCurve& c, const std::vector<double>& y,
                         const AnisotropyOptions& ao) {
  std::vector<ParameterSpec> specs = {{"y_max", std::clamp(y.back(), -2.0, 2.0), false, -2.0, 2.0},
                                      {"y0", std::clamp(y.front(), -2.0, 2.0), false, -2.0, 2.0},
                                      {"beta", 10.0, false, 0.1, 1000.0}};
  LeastSquaresProblem problem(specs);
  const std::vector<double> inv = inverse_scales(y, ao.weighting, ao.relative_floor);
  for (std::size_t i = 0; i < y.size(); ++i) {
    problem.add_residual_block(new ceres::AutoDiffCostFunction<SaturationResidual, 1, 1, 1, 1>(
        new SaturationResidual{c.e[i], y[i], inv[i]}));
  }
  return problem.solve(ao.solver);
}

// The overshoot law fitted to one curve, as the better by BIC of two variants: k free, and k
// tied to beta. The curve is y_max + A exp(-beta e) + B exp(-k e): swapping the two rates (with
// A, B) gives the same curve, so a free fit is taken with beta >= k (refitted from the swapped
// point when it lands on k > beta); at beta = k the Jacobian of the free variant loses a rank,
// and the tied variant (4 coefficients, k = beta, reported with beta's standard error) is the
// one that determines it. k >= 1 / e_max: a slower softening is a drift the curve cannot tell
// from the plateau. Start: the mean of the last third as y_max, the excess of the largest value
// over it as dy, rates from the strain e_p of that value (beta = 3 / e_p, k = 1 / e_p).
FitResult fit_overshoot_variant(const ShearCurve& c, const std::vector<double>& y,
                                const AnisotropyOptions& ao, bool tied,
                                const std::vector<double>* start, bool global) {
  const std::size_t n = y.size();
  const std::size_t last_third = 2 * n / 3;  // index where the last third begins
  double plateau = 0.0;
  for (std::size_t i = last_third; i < n; ++i) {
    plateau += y[i];
  }
  plateau /= static_cast<double>(n - last_third);
  const auto peak = std::max_element(y.begin(), y.end());
  const double e_p = std::max(c.e[static_cast<std::size_t>(peak - y.begin())], 1e-3);
  const double e_max = std::max(*std::max_element(c.e.begin(), c.e.end()), 1e-3);
  const double k_min = std::min(1.0 / e_max, 100.0);
  std::vector<ParameterSpec> specs = {
      {"y_max", std::clamp(plateau, -2.0, 2.0), false, -2.0, 2.0},
      {"y0", std::clamp(y.front(), -2.0, 2.0), false, -2.0, 2.0},
      {"beta", std::clamp(3.0 / e_p, 2.0 * k_min, 900.0), false, 0.1, 1000.0},
      {"dy", std::clamp(*peak - plateau, 0.0, 1.0), false, 0.0, 2.0}};
  if (!tied) {
    specs.push_back({"k", std::clamp(1.0 / e_p, 1.5 * k_min, 900.0), false, k_min, 1000.0});
  }
  if (start != nullptr) {
    for (std::size_t i = 0; i < specs.size(); ++i) {
      specs[i].value = std::clamp((*start)[i], *specs[i].lower, *specs[i].upper);
    }
  }
  LeastSquaresProblem problem(specs);
  const std::vector<double> inv = inverse_scales(y, ao.weighting, ao.relative_floor);
  for (std::size_t i = 0; i < n; ++i) {
    if (tied) {
      problem.add_residual_block(
          new ceres::AutoDiffCostFunction<TiedOvershootResidual, 1, 1, 1, 1, 1>(
              new TiedOvershootResidual{c.e[i], y[i], inv[i]}));
    } else {
      problem.add_residual_block(
          new ceres::AutoDiffCostFunction<OvershootResidual, 1, 1, 1, 1, 1, 1>(
              new OvershootResidual{c.e[i], y[i], inv[i]}));
    }
  }
  SolverOptions so = ao.solver;
  so.global.enabled = so.global.enabled && global;
  FitResult f = problem.solve(so);
  if (tied) {
    // k = beta, with beta's standard error.
    const std::size_t b = static_cast<std::size_t>(f.index("beta"));
    f.names.push_back("k");
    f.values.push_back(f.values[b]);
    f.fixed.push_back(false);
    f.std_errors.push_back(f.std_errors[b]);
    if (std::find(f.at_bounds.begin(), f.at_bounds.end(), "beta") != f.at_bounds.end()) {
      f.at_bounds.push_back("k");
    }
    if (std::find(f.unidentifiable.begin(), f.unidentifiable.end(), "beta") !=
        f.unidentifiable.end()) {
      f.unidentifiable.push_back("k");
    }
  }
  return f;
}

double curve_bic(const std::vector<double>& y, const FitResult& f);

// Both variants of the overshoot law on one curve: the tied one, and the free one where it
// converges with beta >= k (nullopt otherwise).
std::pair<FitResult, std::optional<FitResult>> fit_overshoot(const ShearCurve& c,
                                                             const std::vector<double>& y,
                                                             const AnisotropyOptions& ao) {
  FitResult tied = fit_overshoot_variant(c, y, ao, true, nullptr, true);
  std::optional<FitResult> free;
  try {
    free = fit_overshoot_variant(c, y, ao, false, nullptr, true);
    const double b = free->value("beta");
    const double k = free->value("k");
    if (k > b) {
      // The same curve with the rates swapped: A = y0 - y_max - B, B = beta dy / (beta - k);
      // as the rise, k takes the part A: dy' = A (k - beta) / k.
      const double y_max = free->value("y_max");
      const double y0 = free->value("y0");
      const double B = b * free->value("dy") / (b - k);
      const double A = y0 - y_max - B;
      const std::vector<double> swapped = {y_max, y0, k, A * (k - b) / k, b};
      free = fit_overshoot_variant(c, y, ao, false, &swapped, false);
    }
  } catch (const std::exception&) {
    free.reset();
  }
  if (free && !(free->converged && free->value("k") <= free->value("beta"))) {
    free.reset();
  }
  return {std::move(tied), std::move(free)};
}

bool is_overshoot_fit(const FitResult& f) {
  return f.index("dy") >= 0;
}

// The curve of a fit of either law at the strains e.
std::vector<double> curve_model(const std::vector<double>& e, const FitResult& f) {
  std::vector<double> m;
  for (const double ei : e) {
    m.push_back(
        is_overshoot_fit(f)
            ? dc::overshoot_closed_form(ei, f.value("y0"), f.value("beta"), f.value("y_max"),
                                        f.value("dy"), f.value("k"))
            : dc::saturation_closed_form(ei, f.value("y0"), f.value("beta"), f.value("y_max")));
  }
  return m;
}

// BIC of a curve fit, n ln(RSS / n) + p ln n, with the RSS of the weighted residuals floored at
// residuals of 1e-9 of the data's scale: on exact data both laws fit to rounding, and rounding
// must not choose the larger law.
double curve_bic(const std::vector<double>& y, const FitResult& f) {
  const double n = static_cast<double>(y.size());
  double scale = 0.0;
  for (const double v : y) {
    scale = std::max(scale, std::abs(v));
  }
  const double floor = n * std::pow(1e-9 * std::max(scale, 1e-300), 2);
  const double rss = std::max(2.0 * f.final_cost, floor);
  return n * std::log(rss / n) + static_cast<double>(f.num_free) * std::log(n);
}

std::pair<double, double> curve_quality(const ShearCurve& c, const std::vector<double>& y,
                                        const FitResult& f) {
  const std::vector<double> m = curve_model(c.e, f);
  const QualityFigures q = quality(m, y, 0.05);
  return {q.rms, q.r_squared};
}

// Each curve under both laws.
struct CurveFits {
  const ShearCurve* curve;
  std::array<FitResult, 2> saturation;
  std::array<std::optional<FitResult>, 2> overshoot;   // the variant chosen for the variable
  std::array<std::optional<FitResult>, 2> tied, free;  // the two variants
};

struct QuantitySource {
  dc::AnisotropyQuantity q;
  bool stress;
  const char* coefficient;
};

// The inverse scales of curve t's points in the joint fit: inverse_scales over all curves of the
// variable pooled, so that each point counts as in the pooled quality figures (with per-curve
// scales, the small anisotropies far from jamming would weigh as much as the large ones).
std::vector<double> pooled_inverse_scales(const std::vector<CurveFits>& curve_fits, bool stress,
                                          std::size_t t, const AnisotropyOptions& ao) {
  std::vector<double> pooled;
  std::size_t first = 0;
  for (std::size_t i = 0; i < curve_fits.size(); ++i) {
    const std::vector<double>& y = stress ? curve_fits[i].curve->s : curve_fits[i].curve->F;
    if (i == t) {
      first = pooled.size();
    }
    pooled.insert(pooled.end(), y.begin(), y.end());
  }
  const std::vector<double> inv = inverse_scales(pooled, ao.weighting, ao.relative_floor);
  const std::size_t n = (stress ? curve_fits[t].curve->s : curve_fits[t].curve->F).size();
  return std::vector<double>(inv.begin() + static_cast<std::ptrdiff_t>(first),
                             inv.begin() + static_cast<std::ptrdiff_t>(first + n));
}

// Why the fit f of one test does not count toward `coefficient` (empty: it counts). A saturation
// fit counts only with every coefficient determined; an overshoot fit for each coefficient alone
// (a curve without overshoot leaves dy near 0 and k undetermined, and its rate and plateau still
// count). A counted value needs a finite, positive standard error.
std::string why_left_out(const FitResult& f, const char* coefficient) {
  const bool alone = is_overshoot_fit(f);
  auto named = [&](const std::vector<std::string>& names) {
    return alone ? std::find(names.begin(), names.end(), coefficient) != names.end()
                 : !names.empty();
  };
  std::string why;
  if (f.index(coefficient) < 0) {
    why = "fitted by the saturation law";
  } else if (!f.converged) {
    why = alone ? "overshoot fit not converged" : "saturation fit not converged";
  } else if (named(f.at_bounds)) {
    why = "'" + (alone ? std::string(coefficient) : f.at_bounds.front()) + "' on a bound";
  } else if (named(f.unidentifiable)) {
    why =
        "'" + (alone ? std::string(coefficient) : f.unidentifiable.front()) + "' not identifiable";
  }
  if (why.empty()) {
    const std::optional<double> se = f.std_errors[static_cast<std::size_t>(f.index(coefficient))];
    if (!(se && std::isfinite(*se) && *se > 0.0)) {
      why = "no standard error";
    }
  }
  return why;
}

// One coefficient's per-test values: x = nu / nu_c - 1, the value y and its standard error sigma
// of each shear fit that counts (why_left_out), and "test: why" of each that does not.
struct CoefficientData {
  std::vector<double> x, y, sigma;
  std::vector<std::string> left_out;
};

CoefficientData collect_coefficient(const QuantitySource& src,
                                    const std::vector<ShearFit>& shear_fits, double nu_c) {
  CoefficientData d;
  for (const auto& sf : shear_fits) {
    const FitResult& f = src.stress ? sf.stress : sf.fabric;
    const std::string why = why_left_out(f, src.coefficient);
    if (!why.empty()) {
      d.left_out.push_back(sf.test + ": " + why);
      continue;
    }
    d.x.push_back(sf.nu / nu_c - 1.0);
    d.y.push_back(f.value(src.coefficient));
    d.sigma.push_back(*f.std_errors[static_cast<std::size_t>(f.index(src.coefficient))]);
  }
  return d;
}

// The coefficients of form `kind` for quantity q, started from the mean of its values: a rate's
// factor a > 0, the power form's offset x0 as the options give it.
std::vector<ParameterSpec> form_start(dc::FormKind kind, dc::AnisotropyQuantity q, double mean,
                                      const AnisotropyOptions& ao) {
  const bool rate = q == dc::AnisotropyQuantity::kBetaS || q == dc::AnisotropyQuantity::kBetaF ||
                    q == dc::AnisotropyQuantity::kSSoftening ||
                    q == dc::AnisotropyQuantity::kFSoftening;
  switch (kind) {
    case dc::FormKind::kConstant:
      return {{"a", mean, false, std::nullopt, std::nullopt}};
    case dc::FormKind::kLinear:
      return {{"a", mean, false, std::nullopt, std::nullopt},
              {"b", 0.0, false, std::nullopt, std::nullopt}};
    case dc::FormKind::kPower: {
      // x0 = 0: the plain power law, b >= 0 (a falling one is infinite at jamming). x0 > 0,
      // given or fitted: b of either sign, finite on the whole jammed domain.
      const double a0 = std::max(std::abs(mean), 1e-6);
      const bool rising_only = ao.power_x0 == 0.0 && !ao.fit_power_x0;
      return {
          {"a", a0, false, rate ? 1e-12 : 0.0, std::nullopt},
          {"b", 0.0, false, rising_only ? std::optional<double>(0.0) : std::nullopt, std::nullopt},
          {"x0", ao.power_x0, !ao.fit_power_x0,
           ao.fit_power_x0 ? std::optional<double>(kMinPowerX0) : std::nullopt, std::nullopt}};
    }
    case dc::FormKind::kExponential:
      return {{"a", std::max(std::abs(mean), 1e-6), false, rate ? 1e-12 : 0.0, std::nullopt},
              {"b", 0.0, false, std::nullopt, std::nullopt}};
  }
  return {};
}

// Form `kind` of quantity qn fitted to the coefficient's values (weighted by their standard
// errors, from the mean): fitted with its RSS, AIC and BIC, or a note saying why not (too few
// tests, a failed or rank-deficient fit).
FormFit fit_form(dc::FormKind kind, const std::string& qn, dc::AnisotropyQuantity q,
                 const CoefficientData& d, double mean, const AnisotropyOptions& ao) {
  FormFit ff;
  ff.quantity = qn;
  ff.kind = kind;
  ff.n = static_cast<int>(d.y.size());
  ff.left_out = d.left_out;
  std::vector<ParameterSpec> specs = form_start(kind, q, mean, ao);
  ff.k = static_cast<int>(
      std::count_if(specs.begin(), specs.end(), [](const ParameterSpec& s) { return !s.fixed; }));
  if (ff.n <= ff.k) {
    ff.note = "needs more than " + std::to_string(ff.k) + " tests, has " + std::to_string(ff.n);
    return ff;
  }
  SolverOptions so = ao.solver;
  so.global.enabled = false;      // forms are smooth in their coefficients; start from the mean
  so.min_covariance_scale = 1.0;  // residuals in units of the tests' standard errors
  try {
    if (kind == dc::FormKind::kPower && ao.fit_power_x0) {
      specs[2].value = best_power_offset(specs, d.x, d.y, d.sigma, so);
    }
    ff.fit = solve_form(kind, specs, d.x, d.y, d.sigma, so);
  } catch (const std::exception& e) {
    ff.note = e.what();
    return ff;
  }
  if (!ff.fit.unidentifiable.empty()) {
    ff.note = ff.fit.rank_message;
    return ff;
  }
  ff.fitted = true;
  ff.rss = 2.0 * ff.fit.final_cost;
  const double n = ff.n;
  const double l = n * std::log(std::max(ff.rss, 1e-300) / n);
  ff.aic = l + 2.0 * ff.k;
  ff.bic = l + ff.k * std::log(n);
  return ff;
}

// The form chosen for quantity q: of the fitted ones, ordered by the criterion, the first that
// leaves params admissible (ModelParameters::is_valid); nullptr when none. Marks each fitted
// form's admissibility, with the reason in its note where it is not.
FormFit* choose_form(std::vector<FormFit>& fits, dc::AnisotropyQuantity q,
                     const dc::ModelParameters& params, Criterion criterion) {
  std::vector<FormFit*> order;
  for (auto& ff : fits) {
    if (ff.fitted) {
      dc::ModelParameters trial = params;
      std::vector<double> coeffs;
      for (std::size_t k = 0; k < ff.fit.values.size(); ++k) {
        coeffs.push_back(ff.fit.values[k]);
      }
      trial.set_form(q, ff.kind, coeffs);
      std::string why;
      ff.admissible = trial.is_valid(&why);
      if (!ff.admissible) {
        ff.note = "not admissible: " + why;
      }
      order.push_back(&ff);
    }
  }
  std::stable_sort(order.begin(), order.end(), [&](const FormFit* a, const FormFit* b) {
    return criterion == Criterion::kAic ? a->aic < b->aic : a->bic < b->bic;
  });
  for (FormFit* ff : order) {
    if (ff->admissible) {
      return ff;
    }
  }
  return nullptr;
}

// One quantity's forms fitted to its per-test values, the chosen one set in params with its
// standard errors and warnings; every form tried appended to forms_out. Without values, or
// without an admissible form, the quantity keeps its form and values (a warning says so).
void fit_quantity_forms(const QuantitySource& src, const std::vector<ShearFit>& shear_fits,
                        double nu_c, const AnisotropyOptions& ao, dc::ModelParameters& params,
                        std::vector<FormFit>& forms_out, std::vector<std::string>& warnings) {
  const std::string qn(dc::quantity_name(src.q));
  const CoefficientData d = collect_coefficient(src, shear_fits, nu_c);
  if (d.y.empty()) {
    warnings.push_back("anisotropy: no shear fit determines " + qn +
                       "; it keeps its starting form and values");
    return;
  }
  double mean = 0.0;
  for (const double value : d.y) {
    mean += value;
  }
  mean /= static_cast<double>(d.y.size());
  std::vector<FormFit> fits;
  for (const dc::FormKind kind : ao.forms) {
    fits.push_back(fit_form(kind, qn, src.q, d, mean, ao));
  }
  FormFit* chosen = choose_form(fits, src.q, params, ao.criterion);
  if (chosen == nullptr) {
    warnings.push_back("anisotropy: no admissible form for " + qn +
                       "; it keeps its starting form and values");
  } else {
    chosen->chosen = true;
    add_fit_warnings("anisotropy: " + std::string(dc::form_name(chosen->kind)) + " form of " + qn,
                     chosen->fit, warnings);
    params.set_form(src.q, chosen->kind, chosen->fit.values);
    const auto names = dc::form_coefficient_names(chosen->kind);
    for (std::size_t k = 0; k < names.size(); ++k) {
      dc::Parameter& p = params.at(qn + "." + std::string(names[k]));
      p.std_error = chosen->fit.std_errors[k];
      p.fixed = chosen->fit.fixed[k];
    }
  }
  for (auto& ff : fits) {
    forms_out.push_back(std::move(ff));
  }
}

// The parameters of the joint fit of one variable's overshoot law: the coefficients of its four
// forms (beta, y_max, dy, k; present values and flags, no bounds), then each curve's y0 (from its
// own fit in shear_fits[first_fit + t]).
struct JointLayout {
  std::array<dc::FormKind, 4> kinds{};
  std::array<int, 4> counts{};
  int form_count = 0;  // specs[0, form_count): the forms' coefficients
  std::vector<ParameterSpec> specs;
};

JointLayout make_joint_layout(bool stress, const dc::ModelParameters& params,
                              const std::vector<ShearFit>& shear_fits, std::size_t first_fit,
                              std::size_t curves) {
  const std::array<dc::AnisotropyQuantity, 4> qs =
      stress ? std::array{dc::AnisotropyQuantity::kBetaS, dc::AnisotropyQuantity::kSMax,
                          dc::AnisotropyQuantity::kSOvershoot, dc::AnisotropyQuantity::kSSoftening}
             : std::array{dc::AnisotropyQuantity::kBetaF, dc::AnisotropyQuantity::kFMax,
                          dc::AnisotropyQuantity::kFOvershoot, dc::AnisotropyQuantity::kFSoftening};
  JointLayout l;
  for (int q = 0; q < 4; ++q) {
    l.kinds[q] = params.form(qs[q]);
    const auto names = dc::form_coefficient_names(l.kinds[q]);
    l.counts[q] = static_cast<int>(names.size());
    for (const auto n : names) {
      const dc::Parameter& p =
          params.at(std::string(dc::quantity_name(qs[q])) + "." + std::string(n));
      l.specs.push_back({p.name, p.value, p.fixed, std::nullopt, std::nullopt});
    }
  }
  l.form_count = static_cast<int>(l.specs.size());
  for (std::size_t t = 0; t < curves; ++t) {
    const ShearFit& sf = shear_fits[first_fit + t];
    const FitResult& f = stress ? sf.stress : sf.fabric;
    l.specs.push_back({"y0 " + sf.test, f.value("y0"), false, std::nullopt, std::nullopt});
  }
  return l;
}

// One curve of the joint fit: its strains and values of the variable, the pooled inverse scales
// of its points (pooled_inverse_scales) and x = nu / nu_c - 1 of its test.
struct JointCurve {
  const std::vector<double>* e;
  const std::vector<double>* y;
  std::vector<double> inv;
  double x;
};

std::vector<JointCurve> make_joint_curves(bool stress, const std::vector<ShearFit>& shear_fits,
                                          std::size_t first_fit,
                                          const std::vector<CurveFits>& curve_fits, double nu_c,
                                          const AnisotropyOptions& ao) {
  std::vector<JointCurve> curves;
  for (std::size_t t = 0; t < curve_fits.size(); ++t) {
    const ShearCurve& c = *curve_fits[t].curve;
    curves.push_back({&c.e, stress ? &c.s : &c.F, pooled_inverse_scales(curve_fits, stress, t, ao),
                      shear_fits[first_fit + t].nu / nu_c - 1.0});
  }
  return curves;
}

// The joint fit's residuals, one per point of every curve, into problem.
void add_joint_residuals(const JointLayout& l, const std::vector<JointCurve>& curves,
                         LeastSquaresProblem& problem) {
  for (std::size_t t = 0; t < curves.size(); ++t) {
    const JointCurve& c = curves[t];
    for (std::size_t i = 0; i < c.y->size(); ++i) {
      auto* cost = new ceres::DynamicAutoDiffCostFunction<JointOvershootResidual, 8>(
          new JointOvershootResidual{l.kinds, l.counts, l.form_count + static_cast<int>(t), c.x,
                                     (*c.e)[i], (*c.y)[i], c.inv[i]});
      for (std::size_t k = 0; k < l.specs.size(); ++k) {
        cost->AddParameterBlock(1);
      }
      cost->SetNumResiduals(1);
      problem.add_residual_block(cost);
    }
  }
}

// The joint fit's cost 1/2 sum r^2 at the parameter values `values` (in the order of l.specs).
double evaluate_joint_cost(const std::vector<double>& values, const JointLayout& l,
                           const std::vector<JointCurve>& curves) {
  double cost = 0.0;
  for (std::size_t t = 0; t < curves.size(); ++t) {
    const JointCurve& c = curves[t];
    const JointOvershootResidual res{
        l.kinds, l.counts, l.form_count + static_cast<int>(t), c.x, 0.0, 0.0, 1.0};
    std::vector<const double*> blocks;
    for (const double& value : values) {
      blocks.push_back(&value);
    }
    for (std::size_t i = 0; i < c.y->size(); ++i) {
      JointOvershootResidual r = res;
      r.e = (*c.e)[i];
      r.y = (*c.y)[i];
      r.inv_scale = c.inv[i];
      double ri = 0.0;
      r(blocks.data(), &ri);
      cost += 0.5 * ri * ri;
    }
  }
  return cost;
}

// The step kept from the start (l.specs' values) toward the joint minimum: the full step, or
// where the forms leave the admissible domain there (a rate falling below zero beyond the data),
// the longest of up to 12 halvings whose forms are admissible and whose cost is below
// start_cost. Returns whether one is kept (never when the joint fit did not converge), with its
// values and length; `why` holds the last step's inadmissibility.
bool choose_joint_step(const FitResult& joint, const JointLayout& l,
                       const std::vector<JointCurve>& curves, const dc::ModelParameters& params,
                       double start_cost, std::vector<double>& values, double& kept_step,
                       std::string& why) {
  std::vector<double> start;
  for (const auto& s : l.specs) {
    start.push_back(s.value);
  }
  double step = 1.0;
  bool kept = false;
  dc::ModelParameters trial = params;
  values.assign(start.size(), 0.0);
  // (The loop's increment halves `step` once more after the step that is kept.)
  kept_step = 0.0;
  for (int tries = 0; tries < 12 && joint.converged && !kept; ++tries, step *= 0.5) {
    kept_step = step;
    for (std::size_t k = 0; k < start.size(); ++k) {
      values[k] = start[k] + step * (joint.values[k] - start[k]);
    }
    for (int k = 0; k < l.form_count; ++k) {
      trial.at(l.specs[k].name).value = values[k];
    }
    why.clear();
    kept = trial.is_valid(&why) && evaluate_joint_cost(values, l, curves) < start_cost;
  }
  return kept;
}

// The joint fit from the per-coefficient forms (a polish), and its step kept into params (with
// the standard errors of the joint minimum when the full step is kept, else none) and joint_y0;
// or a warning that it is not kept. Returns the cost at the kept step, else at the start.
double joint_fit(bool stress, const JointLayout& l, const std::vector<JointCurve>& curves,
                 const AnisotropyOptions& ao, dc::ModelParameters& params,
                 std::vector<std::string>& warnings, std::vector<double>& joint_y0) {
  LeastSquaresProblem problem(l.specs);
  add_joint_residuals(l, curves, problem);
  SolverOptions so = ao.solver;
  so.global.enabled = false;  // a polish from the per-coefficient forms
  const FitResult joint = problem.solve(so);
  const double start_cost = joint.initial_cost;
  std::vector<double> values;
  double kept_step = 0.0;
  std::string why;
  const bool kept = choose_joint_step(joint, l, curves, params, start_cost, values, kept_step, why);
  joint_y0.clear();
  const std::string what =
      std::string("anisotropy: joint fit of the overshoot law of ") + (stress ? "s" : "F_d");
  if (!kept) {
    warnings.push_back(what + " not kept (not converged, no lower cost or not admissible" +
                       (why.empty() ? std::string() : ": " + why) +
                       "); the forms keep their per-coefficient fits");
    return start_cost;
  }
  const double joint_cost = evaluate_joint_cost(values, l, curves);
  joint_y0.assign(values.begin() + l.form_count, values.end());
  for (int k = 0; k < l.form_count; ++k) {
    dc::Parameter& p = params.at(l.specs[k].name);
    p.value = values[k];
    // Standard errors of the joint minimum; of a shortened step, none.
    p.std_error = kept_step == 1.0 ? joint.std_errors[k] : std::nullopt;
  }
  add_fit_warnings(what, joint, warnings);
  return joint_cost;
}

// The overshoot law's forms, chosen one coefficient at a time, refitted jointly to the curves
// (docs/calibration.md, "Overshoot law"): per curve, beta trades off against k and dy, so forms
// fitted to the per-curve values alone need not reproduce the curves. Kept when the joint fit
// converges to a lower cost with admissible forms (joint_fit). Returns the cost joint_fit returns,
// infinity when the fit fails (with a warning).
double fit_joint_overshoot(bool stress, const std::vector<ShearFit>& shear_fits,
                           std::size_t first_fit, const std::vector<CurveFits>& curve_fits,
                           double nu_c, const AnisotropyOptions& ao, dc::ModelParameters& params,
                           std::vector<std::string>& warnings, std::vector<double>& joint_y0) {
  const JointLayout l = make_joint_layout(stress, params, shear_fits, first_fit, curve_fits.size());
  try {
    const std::vector<JointCurve> curves =
        make_joint_curves(stress, shear_fits, first_fit, curve_fits, nu_c, ao);
    return joint_fit(stress, l, curves, ao, params, warnings, joint_y0);
  } catch (const std::exception& e) {
    warnings.push_back(std::string("anisotropy: joint fit of the overshoot law of ") +
                       (stress ? "s" : "F_d") + " failed: " + e.what());
  }
  return std::numeric_limits<double>::infinity();
}

// The forms of variable v (0: s, 1: F_d) from the per-curve fits in shear_fits, chosen by the
// criterion one coefficient at a time into params; with the overshoot law, then their joint fit
// to the curves. Returns the joint fit's cost (infinity with the saturation law); joint_y0 gets
// the start value of each curve fitted with the forms (empty when no joint fit is kept).
double fit_variable_forms(int v, bool overshoot, const std::vector<QuantitySource>& sources,
                          const std::vector<ShearFit>& shear_fits, std::size_t first_fit,
                          const std::vector<CurveFits>& curve_fits, double nu_c,
                          const AnisotropyOptions& ao, dc::ModelParameters& params,
                          std::vector<FormFit>& forms_out, std::vector<std::string>& warnings,
                          std::vector<double>& joint_y0) {
  for (const auto& src : sources) {
    if (src.stress == (v == 0)) {
      fit_quantity_forms(src, shear_fits, nu_c, ao, params, forms_out, warnings);
    }
  }
  if (!overshoot) {
    return std::numeric_limits<double>::infinity();
  }
  return fit_joint_overshoot(v == 0, shear_fits, first_fit, curve_fits, nu_c, ao, params, warnings,
                             joint_y0);
}

// Each curve fitted under the saturation law and both variants of the overshoot law. A curve
// whose saturation fit fails is left out (a warning says so); one whose overshoot fit fails has
// no overshoot fit of that variable, and the saturation law serves it.
std::vector<CurveFits> fit_curves(const SelectedData& data, const AnisotropyOptions& ao,
                                  std::vector<std::string>& warnings) {
  std::vector<CurveFits> curve_fits;
  for (const auto& c : data.curves) {
    CurveFits cf{&c, {}, {}, {}, {}};
    try {
      cf.saturation = {fit_saturation(c, c.s, ao), fit_saturation(c, c.F, ao)};
    } catch (const std::exception& e) {
      warnings.push_back("anisotropy: test '" + c.test + "' not fitted: " + e.what());
      continue;
    }
    for (int v = 0; v < 2; ++v) {
      try {
        std::tie(cf.tied[v], cf.free[v]) = fit_overshoot(c, v == 0 ? c.s : c.F, ao);
      } catch (const std::exception&) {
        cf.tied[v].reset();  // the saturation law then serves this curve
      }
    }
    curve_fits.push_back(std::move(cf));
  }
  return curve_fits;
}

// The law of each variable (docs/calibration.md, "Overshoot law"): the overshoot law when the
// sum over the curves of BIC(overshoot) - BIC(saturation) is negative, counting the curves whose
// overshoot fit converged (the others add nothing); otherwise the saturation law. Sets each
// curve's overshoot variant by the criterion: k free where BIC(free) < BIC(tied).
std::array<bool, 2> choose_laws(std::vector<CurveFits>& curve_fits) {
  std::array<bool, 2> overshoot{false, false};
  for (int v = 0; v < 2; ++v) {
    for (CurveFits& cf : curve_fits) {
      const std::vector<double>& y = v == 0 ? cf.curve->s : cf.curve->F;
      cf.overshoot[v] =
          cf.tied[v] && cf.free[v] && curve_bic(y, *cf.free[v]) < curve_bic(y, *cf.tied[v])
              ? cf.free[v]
              : cf.tied[v];
    }
    double delta = 0.0;
    for (const CurveFits& cf : curve_fits) {
      if (cf.overshoot[v] && cf.overshoot[v]->converged) {
        const std::vector<double>& y = v == 0 ? cf.curve->s : cf.curve->F;
        delta += curve_bic(y, *cf.overshoot[v]) - curve_bic(y, cf.saturation[v]);
      }
    }
    overshoot[v] = delta < 0.0;
  }
  return overshoot;
}

// Each curve's shear fit appended to rep.shear_fits: the fits of the variable's law, their
// quality and warnings, and the law the curve alone prefers.
void report_shear_fits(const std::vector<CurveFits>& curve_fits,
                       const std::array<bool, 2>& overshoot, CalibrationReport& rep) {
  for (const CurveFits& cf : curve_fits) {
    const ShearCurve& c = *cf.curve;
    ShearFit sf;
    sf.test = c.test;
    sf.mode = c.mode;
    sf.nu = c.nu;
    sf.points = static_cast<int>(c.e.size());
    for (int v = 0; v < 2; ++v) {
      const std::vector<double>& y = v == 0 ? c.s : c.F;
      const bool over = overshoot[v] && cf.overshoot[v].has_value();
      // The curve's own choice by the criterion, reported whatever the variable's law.
      const bool own = cf.overshoot[v] && cf.overshoot[v]->converged &&
                       curve_bic(y, *cf.overshoot[v]) < curve_bic(y, cf.saturation[v]);
      FitResult& f = v == 0 ? sf.stress : sf.fabric;
      f = over ? *cf.overshoot[v] : cf.saturation[v];
      (v == 0 ? sf.stress_law : sf.fabric_law) = own ? "overshoot" : "saturation";
      double& rms = v == 0 ? sf.stress_rms : sf.fabric_rms;
      double& r2 = v == 0 ? sf.stress_r_squared : sf.fabric_r_squared;
      std::tie(rms, r2) = curve_quality(c, y, f);
      const char* what = v == 0 ? "s" : "F_d";
      add_fit_warnings("anisotropy: test '" + c.test + "', " +
                           (over ? "overshoot law of " : "saturation of ") + what,
                       f, rep.warnings);
    }
    rep.shear_fits.push_back(std::move(sf));
  }
}

// The quantities of params' anisotropy laws, each with the coefficient of the curve fits that
// gives its per-test values.
std::vector<QuantitySource> quantity_sources(const dc::ModelParameters& params) {
  const std::array<QuantitySource, 8> all_sources = {
      {{dc::AnisotropyQuantity::kBetaS, true, "beta"},
       {dc::AnisotropyQuantity::kSMax, true, "y_max"},
       {dc::AnisotropyQuantity::kBetaF, false, "beta"},
       {dc::AnisotropyQuantity::kFMax, false, "y_max"},
       {dc::AnisotropyQuantity::kSOvershoot, true, "dy"},
       {dc::AnisotropyQuantity::kSSoftening, true, "k"},
       {dc::AnisotropyQuantity::kFOvershoot, false, "dy"},
       {dc::AnisotropyQuantity::kFSoftening, false, "k"}}};
  std::vector<QuantitySource> sources;
  for (const auto& src : all_sources) {
    if (params.has_quantity(src.q)) {
      sources.push_back(src);
    }
  }
  return sources;
}

// The shear fits with variable v of each curve replaced by its tied overshoot variant where the
// reported fit is the free one; false when no curve differs.
bool tied_shear_fits(int v, const std::vector<CurveFits>& curve_fits, std::size_t first_fit,
                     std::vector<ShearFit>& tied_fits) {
  bool differs = false;
  for (std::size_t t = 0; t < curve_fits.size(); ++t) {
    const CurveFits& cf = curve_fits[t];
    FitResult& f = v == 0 ? tied_fits[first_fit + t].stress : tied_fits[first_fit + t].fabric;
    if (cf.tied[v] && is_overshoot_fit(f) && f.num_free != cf.tied[v]->num_free) {
      f = *cf.tied[v];
      differs = true;
    }
  }
  return differs;
}

// Variable v's forms into params, with rep's forms, warnings and the curves' model y0. With the
// overshoot law from two sets of per-curve fits, each curve's variant chosen by the criterion
// and the tied variant on every curve, keeping the forms whose joint fit reaches the lower cost.
// The shear fits reported stay each curve's own choice.
void fit_forms(int v, bool overshoot, const std::vector<QuantitySource>& sources,
               std::size_t first_fit, const std::vector<CurveFits>& curve_fits, double nu_c,
               const AnisotropyOptions& ao, dc::ModelParameters& params, CalibrationReport& rep) {
  std::vector<FormFit> forms;
  std::vector<std::string> warnings;
  std::vector<double> joint_y0;
  const double cost = fit_variable_forms(v, overshoot, sources, rep.shear_fits, first_fit,
                                         curve_fits, nu_c, ao, params, forms, warnings, joint_y0);
  if (overshoot) {
    std::vector<ShearFit> tied_fits = rep.shear_fits;
    dc::ModelParameters p2 = params;
    std::vector<FormFit> forms2;
    std::vector<std::string> warnings2;
    std::vector<double> joint_y0_2;
    if (tied_shear_fits(v, curve_fits, first_fit, tied_fits) &&
        fit_variable_forms(v, true, sources, tied_fits, first_fit, curve_fits, nu_c, ao, p2, forms2,
                           warnings2, joint_y0_2) < cost) {
      params = std::move(p2);
      forms = std::move(forms2);
      warnings = std::move(warnings2);
      joint_y0 = std::move(joint_y0_2);
    }
  }
  for (std::size_t t = 0; t < joint_y0.size() && first_fit + t < rep.shear_fits.size(); ++t) {
    ShearFit& sf = rep.shear_fits[first_fit + t];
    (v == 0 ? sf.stress_model_y0 : sf.fabric_model_y0) = joint_y0[t];
  }
  for (auto& ff : forms) {
    rep.forms.push_back(std::move(ff));
  }
  rep.warnings.insert(rep.warnings.end(), warnings.begin(), warnings.end());
}

// One variable of the calibrated model at strain e from start y0, by its law, with the forms
// evaluated at x = nu / nu_c - 1.
double model_curve(double e, double y0, double x, bool with_overshoot, const dc::Form<double>& beta,
                   const dc::Form<double>& y_max, const dc::Form<double>& dy,
                   const dc::Form<double>& k) {
  return with_overshoot ? dc::overshoot_closed_form(
                              e, y0, dc::evaluate_form(beta, x), dc::evaluate_form(y_max, x),
                              dc::evaluate_form(dy, x), dc::evaluate_form(k, x))
                        : dc::saturation_closed_form(e, y0, dc::evaluate_form(beta, x),
                                                     dc::evaluate_form(y_max, x));
}

// Quality of the calibrated model per mode: the forms at each test's nu from the test's start
// value y0, the one fitted with the forms where the joint overshoot fit is kept, else the
// curve's own.
void model_quality(const SelectedData& data, const dc::ModelParameters& params,
                   const AnisotropyOptions& ao, CalibrationReport& rep) {
  const dc::ModelCoefficients<double> m = params.coefficients();
  const dc::AnisotropyCoefficients<double>& a = m.aniso;
  std::map<std::string, std::array<std::pair<std::vector<double>, std::vector<double>>, 2>> sets;
  for (const ShearFit& sf : rep.shear_fits) {
    const ShearCurve* c = nullptr;
    for (const auto& cc : data.curves) {
      if (cc.test == sf.test) {
        c = &cc;
      }
    }
    const double xr = sf.nu / m.iso.nu_c - 1.0;
    auto& set = sets[sf.mode];
    const double y0_s = sf.stress_model_y0.value_or(sf.stress.value("y0"));
    const double y0_f = sf.fabric_model_y0.value_or(sf.fabric.value("y0"));
    for (std::size_t i = 0; i < c->e.size(); ++i) {
      set[0].first.push_back(model_curve(c->e[i], y0_s, xr, a.stress_overshoot, a.beta_s, a.s_max,
                                         a.s_overshoot, a.s_softening));
      set[0].second.push_back(c->s[i]);
      set[1].first.push_back(model_curve(c->e[i], y0_f, xr, a.fabric_overshoot, a.beta_F, a.F_max,
                                         a.F_overshoot, a.F_softening));
      set[1].second.push_back(c->F[i]);
    }
  }
  for (const auto& [mode, set] : sets) {
    for (int k = 0; k < 2; ++k) {
      QualityFigures qf = quality(set[k].first, set[k].second, ao.relative_floor);
      qf.block = "anisotropy";
      qf.mode = mode;
      qf.quantity = k == 0 ? "s" : "F";
      qf.role = "fit";
      rep.quality.push_back(qf);
    }
  }
}

}  // namespace

// Anisotropy block: the curve fits, each variable's law, the shear fits reported, the forms of
// each variable and the quality of the calibrated model.
void fit_anisotropy(const SelectedData& data, const CalibrationOptions& o,
                    dc::ModelParameters& params, CalibrationReport& rep) {
  const AnisotropyOptions& ao = o.anisotropy;
  std::vector<CurveFits> curve_fits = fit_curves(data, ao, rep.warnings);
  const std::array<bool, 2> overshoot = choose_laws(curve_fits);
  const std::size_t first_fit = rep.shear_fits.size();  // rep.shear_fits[first_fit + i]: curve i
  report_shear_fits(curve_fits, overshoot, rep);
  if (rep.shear_fits.empty()) {
    rep.warnings.push_back(
        "anisotropy: no deviatoric test to fit; the anisotropy coefficients keep their starting "
        "values");
    return;
  }
  const double nu_c = params.value("nu_c");
  for (int v = 0; v < 2; ++v) {
    params.set_overshoot(static_cast<dc::AnisotropyVariable>(v), overshoot[v]);
  }
  const std::vector<QuantitySource> sources = quantity_sources(params);
  for (int v = 0; v < 2; ++v) {
    fit_forms(v, overshoot[v], sources, first_fit, curve_fits, nu_c, ao, params, rep);
  }
  model_quality(data, params, ao, rep);
}

}  // namespace demcal::calibration::detail
