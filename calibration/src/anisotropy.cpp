// The anisotropy block of the calibration (docs/calibration.md, "Anisotropy block").
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>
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
    r[0] = (dc::SaturationClosedForm(T(e), y0[0], beta[0], y_max[0]) - T(y)) * T(inv_scale);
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
    r[0] = (dc::EvaluateForm(kind, c, T(x)) - T(y)) * T(inv_sigma);
    return true;
  }
};

// The smallest offset x0 of a power form fitted with its offset (FormKind::kPower).
constexpr double kMinPowerX0 = 1e-6;

// The form `kind` with coefficients `specs` fitted to the values y +- sigma at x.
FitResult SolveForm(dc::FormKind kind, const std::vector<ParameterSpec>& specs,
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
    problem.AddResidualBlock(cost);
  }
  return problem.Solve(so);
}

// Start of the fitted offset of a power form a (x + x0)^b: the x0 of a log-spaced grid from 1e-3
// to 10 whose fit of a and b (x0 held) has the lowest cost. With x0 free from the start, the
// polish drifts along the valley where a, b and x0 trade off (b -> -infinity, x0 -> infinity is
// the exponential) and stops far from the minimum; the grid puts it in the right basin.
double BestPowerOffset(std::vector<ParameterSpec> specs, const std::vector<double>& x,
                       const std::vector<double>& y, const std::vector<double>& sigma,
                       const SolverOptions& so) {
  specs[2].fixed = true;
  double best = 0.1;
  double best_cost = std::numeric_limits<double>::infinity();
  for (int i = 0; i <= 16; ++i) {
    specs[2].value = 1e-3 * std::pow(10.0, i / 4.0);
    try {
      const FitResult f = SolveForm(dc::FormKind::kPower, specs, x, y, sigma, so);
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

FitResult FitSaturation(const ShearCurve& c, const std::vector<double>& y,
                        const AnisotropyOptions& ao) {
  std::vector<ParameterSpec> specs = {{"y_max", std::clamp(y.back(), -2.0, 2.0), false, -2.0, 2.0},
                                      {"y0", std::clamp(y.front(), -2.0, 2.0), false, -2.0, 2.0},
                                      {"beta", 10.0, false, 0.1, 1000.0}};
  LeastSquaresProblem problem(specs);
  const std::vector<double> inv = InverseScales(y, ao.weighting, ao.relative_floor);
  for (std::size_t i = 0; i < y.size(); ++i) {
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<SaturationResidual, 1, 1, 1, 1>(
        new SaturationResidual{c.e[i], y[i], inv[i]}));
  }
  return problem.Solve(ao.solver);
}

std::pair<double, double> CurveQuality(const ShearCurve& c, const std::vector<double>& y,
                                       const FitResult& f) {
  std::vector<double> m;
  for (const double e : c.e) {
    m.push_back(dc::SaturationClosedForm(e, f.value("y0"), f.value("beta"), f.value("y_max")));
  }
  const QualityFigures q = Quality(m, y, 0.05);
  return {q.rms, q.r_squared};
}

}  // namespace

// Anisotropy block.
void FitAnisotropy(const SelectedData& data, const CalibrationOptions& o,
                   dc::ModelParameters& params, CalibrationReport& rep) {
  const AnisotropyOptions& ao = o.anisotropy;
  for (const auto& c : data.curves) {
    ShearFit sf;
    sf.test = c.test;
    sf.mode = c.mode;
    sf.nu = c.nu;
    sf.points = static_cast<int>(c.e.size());
    try {
      sf.stress = FitSaturation(c, c.s, ao);
      sf.fabric = FitSaturation(c, c.F, ao);
    } catch (const std::exception& e) {
      rep.warnings.push_back("anisotropy: test '" + c.test + "' not fitted: " + e.what());
      continue;
    }
    std::tie(sf.stress_rms, sf.stress_r_squared) = CurveQuality(c, c.s, sf.stress);
    std::tie(sf.fabric_rms, sf.fabric_r_squared) = CurveQuality(c, c.F, sf.fabric);
    AddFitWarnings("anisotropy: test '" + c.test + "', saturation of s", sf.stress, rep.warnings);
    AddFitWarnings("anisotropy: test '" + c.test + "', saturation of F_d", sf.fabric, rep.warnings);
    rep.shear_fits.push_back(std::move(sf));
  }
  if (rep.shear_fits.empty()) {
    rep.warnings.push_back(
        "anisotropy: no deviatoric test to fit; the anisotropy coefficients keep their starting "
        "values");
    return;
  }

  const double nu_c = params.value("nu_c");
  struct QuantitySource {
    dc::AnisotropyQuantity q;
    bool stress;
    const char* coefficient;
  };
  const std::array<QuantitySource, 4> sources = {{{dc::AnisotropyQuantity::kBetaS, true, "beta"},
                                                  {dc::AnisotropyQuantity::kSMax, true, "y_max"},
                                                  {dc::AnisotropyQuantity::kBetaF, false, "beta"},
                                                  {dc::AnisotropyQuantity::kFMax, false, "y_max"}}};
  for (const auto& src : sources) {
    const std::string qn(dc::QuantityName(src.q));
    std::vector<double> x, y, sigma;
    std::vector<std::string> left_out;
    for (const auto& sf : rep.shear_fits) {
      const FitResult& f = src.stress ? sf.stress : sf.fabric;
      std::string why;
      if (!f.converged) {
        why = "saturation fit not converged";
      } else if (!f.at_bounds.empty()) {
        why = "'" + f.at_bounds.front() + "' on a bound";
      } else if (!f.unidentifiable.empty()) {
        why = "'" + f.unidentifiable.front() + "' not identifiable";
      }
      const auto& se = f.std_errors[static_cast<std::size_t>(f.Index(src.coefficient))];
      if (why.empty() && !(se && std::isfinite(*se) && *se > 0.0)) {
        why = "no standard error";
      }
      if (!why.empty()) {
        left_out.push_back(sf.test + ": " + why);
        continue;
      }
      x.push_back(sf.nu / nu_c - 1.0);
      y.push_back(f.value(src.coefficient));
      sigma.push_back(*se);
    }
    if (y.empty()) {
      rep.warnings.push_back("anisotropy: no shear fit determines " + qn +
                             "; it keeps its starting form and values");
      continue;
    }
    double mean = 0.0;
    for (const double v : y) {
      mean += v;
    }
    mean /= static_cast<double>(y.size());
    std::vector<FormFit> fits;
    for (const dc::FormKind kind : ao.forms) {
      FormFit ff;
      ff.quantity = qn;
      ff.kind = kind;
      ff.n = static_cast<int>(y.size());
      ff.left_out = left_out;
      std::vector<ParameterSpec> specs;
      const bool rate =
          src.q == dc::AnisotropyQuantity::kBetaS || src.q == dc::AnisotropyQuantity::kBetaF;
      switch (kind) {
        case dc::FormKind::kConstant:
          specs = {{"a", mean, false, std::nullopt, std::nullopt}};
          break;
        case dc::FormKind::kLinear:
          specs = {{"a", mean, false, std::nullopt, std::nullopt},
                   {"b", 0.0, false, std::nullopt, std::nullopt}};
          break;
        case dc::FormKind::kPower: {
          // x0 = 0: the plain power law, b >= 0 (a falling one is infinite at jamming). x0 > 0,
          // given or fitted: b of either sign, finite on the whole jammed domain.
          const double a0 = std::max(std::abs(mean), 1e-6);
          const bool rising_only = ao.power_x0 == 0.0 && !ao.fit_power_x0;
          specs = {
              {"a", a0, false, rate ? 1e-12 : 0.0, std::nullopt},
              {"b", 0.0, false, rising_only ? std::optional<double>(0.0) : std::nullopt,
               std::nullopt},
              {"x0", ao.power_x0, !ao.fit_power_x0,
               ao.fit_power_x0 ? std::optional<double>(kMinPowerX0) : std::nullopt, std::nullopt}};
          break;
        }
        case dc::FormKind::kExponential:
          specs = {{"a", std::max(std::abs(mean), 1e-6), false, rate ? 1e-12 : 0.0, std::nullopt},
                   {"b", 0.0, false, std::nullopt, std::nullopt}};
          break;
      }
      ff.k = static_cast<int>(std::count_if(specs.begin(), specs.end(),
                                            [](const ParameterSpec& s) { return !s.fixed; }));
      if (ff.n <= ff.k) {
        ff.note = "needs more than " + std::to_string(ff.k) + " tests, has " + std::to_string(ff.n);
        fits.push_back(std::move(ff));
        continue;
      }
      SolverOptions so = ao.solver;
      so.global.enabled = false;  // forms are smooth in their coefficients; start from the mean
      so.min_covariance_scale = 1.0;  // residuals in units of the tests' standard errors
      try {
        if (kind == dc::FormKind::kPower && ao.fit_power_x0) {
          specs[2].value = BestPowerOffset(specs, x, y, sigma, so);
        }
        ff.fit = SolveForm(kind, specs, x, y, sigma, so);
      } catch (const std::exception& e) {
        ff.note = e.what();
        fits.push_back(std::move(ff));
        continue;
      }
      if (!ff.fit.unidentifiable.empty()) {
        ff.note = ff.fit.rank_message;
        fits.push_back(std::move(ff));
        continue;
      }
      ff.fitted = true;
      ff.rss = 2.0 * ff.fit.final_cost;
      const double n = ff.n;
      const double l = n * std::log(std::max(ff.rss, 1e-300) / n);
      ff.aic = l + 2.0 * ff.k;
      ff.bic = l + ff.k * std::log(n);
      fits.push_back(std::move(ff));
    }
    // Choose by the criterion, the first admissible form.
    std::vector<FormFit*> order;
    for (auto& ff : fits) {
      if (ff.fitted) {
        dc::ModelParameters trial = params;
        std::vector<double> coeffs;
        for (std::size_t k = 0; k < ff.fit.values.size(); ++k) {
          coeffs.push_back(ff.fit.values[k]);
        }
        trial.SetForm(src.q, ff.kind, coeffs);
        std::string why;
        ff.admissible = trial.IsValid(&why);
        if (!ff.admissible) {
          ff.note = "not admissible: " + why;
        }
        order.push_back(&ff);
      }
    }
    std::stable_sort(order.begin(), order.end(), [&](const FormFit* a, const FormFit* b) {
      return ao.criterion == Criterion::kAic ? a->aic < b->aic : a->bic < b->bic;
    });
    FormFit* chosen = nullptr;
    for (FormFit* ff : order) {
      if (ff->admissible) {
        chosen = ff;
        break;
      }
    }
    if (chosen == nullptr) {
      rep.warnings.push_back("anisotropy: no admissible form for " + qn +
                             "; it keeps its starting form and values");
    } else {
      chosen->chosen = true;
      AddFitWarnings("anisotropy: " + std::string(dc::FormName(chosen->kind)) + " form of " + qn,
                     chosen->fit, rep.warnings);
      params.SetForm(src.q, chosen->kind, chosen->fit.values);
      const auto names = dc::FormCoefficientNames(chosen->kind);
      for (std::size_t k = 0; k < names.size(); ++k) {
        dc::Parameter& p = params.at(qn + "." + std::string(names[k]));
        p.std_error = chosen->fit.std_errors[k];
        p.fixed = chosen->fit.fixed[k];
      }
    }
    for (auto& ff : fits) {
      rep.forms.push_back(std::move(ff));
    }
  }

  // Quality of the calibrated model (forms at each test's nu, the test's own y0) per mode.
  const dc::ModelCoefficients<double> m = params.Coefficients();
  std::map<std::string, std::array<std::pair<std::vector<double>, std::vector<double>>, 2>> sets;
  for (std::size_t t = 0; t < rep.shear_fits.size(); ++t) {
    const ShearFit& sf = rep.shear_fits[t];
    const ShearCurve* c = nullptr;
    for (const auto& cc : data.curves) {
      if (cc.test == sf.test) {
        c = &cc;
      }
    }
    const double xr = sf.nu / m.iso.nu_c - 1.0;
    auto& set = sets[sf.mode];
    for (std::size_t i = 0; i < c->e.size(); ++i) {
      set[0].first.push_back(dc::SaturationClosedForm(c->e[i], sf.stress.value("y0"),
                                                      dc::EvaluateForm(m.aniso.beta_s, xr),
                                                      dc::EvaluateForm(m.aniso.s_max, xr)));
      set[0].second.push_back(c->s[i]);
      set[1].first.push_back(dc::SaturationClosedForm(c->e[i], sf.fabric.value("y0"),
                                                      dc::EvaluateForm(m.aniso.beta_F, xr),
                                                      dc::EvaluateForm(m.aniso.F_max, xr)));
      set[1].second.push_back(c->F[i]);
    }
  }
  for (const auto& [mode, set] : sets) {
    for (int k = 0; k < 2; ++k) {
      QualityFigures qf = Quality(set[k].first, set[k].second, ao.relative_floor);
      qf.block = "anisotropy";
      qf.mode = mode;
      qf.quantity = k == 0 ? "s" : "F";
      qf.role = "fit";
      rep.quality.push_back(qf);
    }
  }
}

}  // namespace demcal::calibration::detail
