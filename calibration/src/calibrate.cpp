#include "demcal/calibration/calibrate.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <sstream>

#include <ceres/autodiff_cost_function.h>
#include <ceres/dynamic_autodiff_cost_function.h>

#include "demcal/calibration/sha256.hpp"
#include "demcal/common/printable.hpp"
#include "demcal/constitutive/laws.hpp"
#include "demcal/records/hdf5_io.hpp"
#include "demcal/version.hpp"
#include "enum_names.hpp"

namespace demcal::calibration {

namespace dc = demcal::constitutive;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string Num(double v) {
  std::ostringstream os;
  os.precision(6);
  os << v;
  return os.str();
}

bool Contains(const std::vector<std::string>& v, const std::string& s) {
  return std::find(v.begin(), v.end(), s) != v.end();
}

// Isotropic quantities: 0 = C*, 1 = phi_r, 2 = p*.
constexpr std::array<const char*, 3> kIsoQuantities = {"C_star", "phi_r", "p_star"};

double StateValue(const StateSample& s, int q) {
  return q == 0 ? s.C_star : q == 1 ? s.phi_r : s.p_star;
}

template <typename T>
T IsoModel(const T& nu, const dc::IsotropicCoefficients<T>& c, int q) {
  if (q == 0) {
    return dc::CorrectedCoordination(nu, c);
  }
  if (q == 1) {
    return dc::RattlerFraction(nu, c);
  }
  return dc::Pressure(nu, c);
}

// One residual of the isotropic block: (law(nu) - y) / scale, the law from laws.hpp.
struct IsoResidual {
  double nu;
  double y;
  double inv_scale;
  int q;
  template <typename T>
  bool operator()(const T* C0, const T* C1, const T* alpha, const T* nu_c, const T* phi_c,
                  const T* phi_v, const T* p0, const T* gamma_p, T* r) const {
    const dc::IsotropicCoefficients<T> c{C0[0],    C1[0],    alpha[0], nu_c[0],
                                         phi_c[0], phi_v[0], p0[0],    gamma_p[0]};
    r[0] = (IsoModel(T(nu), c, q) - T(y)) * T(inv_scale);
    return true;
  }
};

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

// Inverse scales of the residuals of a set of values under a weighting.
std::vector<double> InverseScales(const std::vector<double>& y, Weighting w, double floor) {
  std::vector<double> inv(y.size(), 1.0);
  if (y.empty()) {
    return inv;
  }
  double max_abs = 0.0, sum2 = 0.0;
  for (const double v : y) {
    max_abs = std::max(max_abs, std::abs(v));
    sum2 += v * v;
  }
  const double rms = std::sqrt(sum2 / static_cast<double>(y.size()));
  for (std::size_t i = 0; i < y.size(); ++i) {
    double scale = 1.0;
    if (w == Weighting::kRelative) {
      scale = std::max(std::abs(y[i]), floor * max_abs);
    } else {
      scale = rms;
    }
    inv[i] = scale > 0.0 ? 1.0 / scale : 1.0;
  }
  return inv;
}

QualityFigures Quality(const std::vector<double>& model, const std::vector<double>& y,
                       double floor) {
  QualityFigures q;
  q.points = static_cast<int>(y.size());
  if (y.empty()) {
    q.rms = q.max_relative_error = q.r_squared = kNaN;
    return q;
  }
  double mean = 0.0, max_abs = 0.0;
  for (const double v : y) {
    mean += v;
    max_abs = std::max(max_abs, std::abs(v));
  }
  mean /= static_cast<double>(y.size());
  double ss_res = 0.0, ss_tot = 0.0, max_rel = 0.0;
  for (std::size_t i = 0; i < y.size(); ++i) {
    const double d = model[i] - y[i];
    ss_res += d * d;
    ss_tot += (y[i] - mean) * (y[i] - mean);
    const double den = std::max(std::abs(y[i]), floor * max_abs);
    if (den > 0.0) {
      max_rel = std::max(max_rel, std::abs(d) / den);
    }
  }
  q.rms = std::sqrt(ss_res / static_cast<double>(y.size()));
  q.max_relative_error = max_rel;
  q.r_squared = ss_tot > 0.0 ? 1.0 - ss_res / ss_tot : kNaN;
  return q;
}

struct DefaultBounds {
  const char* name;
  double lower;
  double upper;
};
constexpr std::array<DefaultBounds, 8> kIsoBounds = {{{"C0", 4.0, 8.0},
                                                      {"C1", 0.0, 100.0},
                                                      {"alpha", 0.05, 3.0},
                                                      {"nu_c", 0.5, 0.9},
                                                      {"phi_c", 0.0, 1.0},
                                                      {"phi_v", 0.0, 500.0},
                                                      {"p0", 1e-6, 10.0},
                                                      {"gamma_p", -5.0, 1.0}}};

ParameterSpec SpecFrom(const dc::Parameter& p, double lower, double upper) {
  ParameterSpec s;
  s.name = p.name;
  s.fixed = p.fixed;
  s.lower = p.lower ? *p.lower : lower;
  s.upper = p.upper ? *p.upper : upper;
  if (*s.lower > *s.upper) {
    throw std::invalid_argument("parameter '" + p.name + "': the bounds [" + Num(*s.lower) + ", " +
                                Num(*s.upper) + "] are empty");
  }
  s.value = p.fixed ? p.value : std::clamp(p.value, *s.lower, *s.upper);
  return s;
}

std::string UtcNow() {
  const std::time_t t = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm tm{};
  gmtime_r(&t, &tm);
  std::array<char, 32> buf{};
  std::strftime(buf.data(), buf.size(), "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf.data();
}

// The warnings a fit earns, each naming where: a rank-deficient or failed covariance (parameters
// the data do not determine), free parameters that ended on a bound, no convergence.
void AddFitWarnings(const std::string& where, const FitResult& f,
                    std::vector<std::string>& warnings) {
  if (!f.rank_message.empty()) {
    warnings.push_back(where + ": " + f.rank_message);
  }
  for (const auto& b : f.at_bounds) {
    warnings.push_back(where + ": '" + b + "' ended on a bound");
  }
  if (!f.converged) {
    warnings.push_back(where + ": Ceres did not converge: " + f.termination);
  }
}

// Isotropic block.
void FitIsotropic(const SelectedData& data, const CalibrationOptions& o,
                  dc::ModelParameters& params, CalibrationReport& rep) {
  const IsotropicOptions& io = o.isotropic;
  std::vector<const StateSample*> fit_states;
  for (const auto& s : data.states) {
    if (Contains(o.selection.modes, s.mode)) {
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
                    Num(rep.selection.nu_c_guess + o.selection.nu_margin) +
                    ", quasi-static, branch and relaxed rules); all points below jamming, or the "
                    "filters too strict?");
  }
  double nu_lowest = 1.0;
  for (const auto* s : fit_states) {
    nu_lowest = std::min(nu_lowest, s->nu);
  }
  std::vector<ParameterSpec> specs;
  for (const auto& b : kIsoBounds) {
    ParameterSpec s = SpecFrom(params.at(b.name), b.lower, b.upper);
    if (std::string(b.name) == "nu_c") {
      // Every fitted state stays above jamming for every admissible nu_c: the objective is
      // smooth (no state crosses the branch of the laws at x = 0).
      const double cap = nu_lowest * (1.0 - 1e-9);
      s.upper = std::min(*s.upper, cap);
      if (*s.lower > *s.upper) {
        s.lower = std::min(*s.lower, 0.9 * cap);
      }
      if (!s.fixed) {
        s.value = std::clamp(s.value, *s.lower, *s.upper);
      } else if (s.value >= nu_lowest) {
        throw DataError("nu_c is fixed at " + Num(s.value) +
                        ", at or above the lowest selected volume fraction " + Num(nu_lowest));
      }
    }
    specs.push_back(s);
  }
  LeastSquaresProblem problem(specs);
  const std::array<bool, 3> use = {io.fit_C_star, io.fit_phi_r, io.fit_p_star};
  for (int q = 0; q < 3; ++q) {
    if (!use[q]) {
      continue;
    }
    std::vector<double> y;
    for (const auto* s : fit_states) {
      y.push_back(StateValue(*s, q));
    }
    const std::vector<double> inv = InverseScales(y, io.weighting, io.relative_floor);
    for (std::size_t i = 0; i < y.size(); ++i) {
      problem.AddResidualBlock(
          new ceres::AutoDiffCostFunction<IsoResidual, 1, 1, 1, 1, 1, 1, 1, 1, 1>(
              new IsoResidual{fit_states[i]->nu, y[i], inv[i], q}));
    }
  }
  try {
    rep.isotropic = problem.Solve(io.solver);
  } catch (const std::runtime_error& e) {
    throw DataError(std::string("isotropic block: ") + e.what() + " (" +
                    std::to_string(fit_states.size()) + " selected state(s))");
  }
  const FitResult& f = rep.isotropic;
  for (std::size_t i = 0; i < specs.size(); ++i) {
    dc::Parameter& p = params.at(specs[i].name);
    p.value = f.values[i];
    p.lower = specs[i].lower;
    p.upper = specs[i].upper;
    p.std_error = f.std_errors[i];
  }
  AddFitWarnings("isotropic block", f, rep.warnings);

  // Quality per mode (fit or prediction), and end states of the deviatoric tests.
  const dc::IsotropicCoefficients<double> c = params.Coefficients().iso;
  std::map<std::string, std::vector<const StateSample*>> sets;
  for (const auto& s : data.states) {
    sets[s.mode].push_back(&s);
    if (s.end_state && (s.mode == "d2" || s.mode == "d3")) {
      sets[s.mode + "_end"].push_back(&s);
    }
  }
  for (const auto& [mode, states] : sets) {
    const std::string base = mode.substr(0, mode.find('_'));
    for (int q = 0; q < 3; ++q) {
      std::vector<double> y, m;
      for (const auto* s : states) {
        y.push_back(StateValue(*s, q));
        m.push_back(IsoModel(s->nu, c, q));
      }
      QualityFigures qf = Quality(m, y, io.relative_floor);
      qf.block = "isotropic";
      qf.mode = mode;
      qf.quantity = kIsoQuantities[q];
      qf.role = Contains(o.selection.modes, base) && use[q] ? "fit" : "prediction";
      rep.quality.push_back(qf);
    }
  }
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
          const double a0 = std::max(std::abs(mean), 1e-6);
          specs = {{"a", a0, false, rate ? 1e-12 : 0.0, std::nullopt},
                   {"b", 0.0, false, ao.power_x0 == 0.0 ? std::optional<double>(0.0) : std::nullopt,
                    std::nullopt},
                   {"x0", ao.power_x0, true, std::nullopt, std::nullopt}};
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
      SolverOptions so = ao.solver;
      so.global.enabled = false;  // forms are smooth in their coefficients; start from the mean
      try {
        ff.fit = problem.Solve(so);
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

}  // namespace

namespace {
constexpr detail::EnumNames<Weighting, 2> kWeightings{
    {{Weighting::kRelative, "relative"}, {Weighting::kAbsolute, "absolute"}}};
constexpr detail::EnumNames<Criterion, 2> kCriteria{
    {{Criterion::kAic, "aic"}, {Criterion::kBic, "bic"}}};
}  // namespace

std::string_view WeightingName(Weighting w) {
  return detail::NameOf(kWeightings, w);
}

std::optional<Weighting> ParseWeighting(std::string_view name) {
  return detail::ValueOf(kWeightings, name);
}

std::string_view CriterionName(Criterion c) {
  return detail::NameOf(kCriteria, c);
}

std::optional<Criterion> ParseCriterion(std::string_view name) {
  return detail::ValueOf(kCriteria, name);
}

SolverOptions IsotropicOptions::DefaultSolver() {
  SolverOptions s;
  s.global.enabled = true;
  s.global.max_evaluations = 6000;
  return s;
}

SolverOptions AnisotropyOptions::DefaultSolver() {
  SolverOptions s;
  s.global.enabled = true;
  s.global.max_evaluations = 1500;
  return s;
}

bool IsotropicOptions::IsValid(std::string* error) const {
  auto fail = [error](const std::string& m) {
    if (error != nullptr) {
      *error = m;
    }
    return false;
  };
  if (!fit_C_star && !fit_phi_r && !fit_p_star) {
    return fail("isotropic: fit at least one of C_star, phi_r, p_star");
  }
  if (!(relative_floor > 0.0 && relative_floor <= 1.0)) {
    return fail("isotropic.relative_floor must lie in (0, 1], is " + Num(relative_floor));
  }
  std::string e;
  if (!solver.IsValid(&e)) {
    return fail("isotropic." + e);
  }
  return true;
}

bool AnisotropyOptions::IsValid(std::string* error) const {
  auto fail = [error](const std::string& m) {
    if (error != nullptr) {
      *error = m;
    }
    return false;
  };
  if (forms.empty()) {
    return fail("anisotropy.forms: give at least one form");
  }
  if (!(relative_floor > 0.0 && relative_floor <= 1.0)) {
    return fail("anisotropy.relative_floor must lie in (0, 1], is " + Num(relative_floor));
  }
  if (!(power_x0 >= 0.0 && std::isfinite(power_x0))) {
    return fail("anisotropy.power_x0 must be finite and >= 0, is " + Num(power_x0));
  }
  std::string e;
  if (!solver.IsValid(&e)) {
    return fail("anisotropy." + e);
  }
  return true;
}

bool CalibrationOptions::IsValid(std::string* error) const {
  return selection.IsValid(error) && isotropic.IsValid(error) && anisotropy.IsValid(error);
}

namespace {

// One calibration on every test of `run`.
CalibrationResult CalibrateOnce(const records::RunRecord& run, const CalibrationOptions& options,
                                const dc::ModelParameters& initial) {
  CalibrationResult result;
  result.parameters = initial;
  CalibrationReport& rep = result.report;
  rep.provenance.seed = run.seed;
  rep.provenance.records_demcal_version = run.demcal_version;
  rep.provenance.demcal_version = kVersion;
  rep.provenance.date = UtcNow();
  rep.fitted_modes = options.selection.modes;

  const SelectedData data = SelectData(run, options.selection);
  rep.selection = data.summary;
  FitIsotropic(data, options, result.parameters, rep);
  if (options.anisotropy.enabled) {
    FitAnisotropy(data, options, result.parameters, rep);
  }
  std::string why;
  if (!result.parameters.IsValid(&why)) {
    rep.warnings.push_back("the calibrated parameters fail validation: " + why);
  }
  return result;
}

// The replica of each test: its "seed" number (tests without one belong to no replica).
std::map<std::uint64_t, std::vector<std::size_t>> Replicas(const records::RunRecord& run) {
  std::map<std::uint64_t, std::vector<std::size_t>> out;
  for (std::size_t i = 0; i < run.tests.size(); ++i) {
    const auto it = run.tests[i].numbers.find("seed");
    // A seed is an unsigned 64-bit integer; any other number belongs to no replica.
    if (it != run.tests[i].numbers.end() && it->second >= 0.0 && it->second < 0x1p64 &&
        std::floor(it->second) == it->second) {
      out[static_cast<std::uint64_t>(it->second)].push_back(i);
    }
  }
  return out;
}

// Each replica fitted alone; the spread of the parameters free in `pooled` and in every replica.
ReplicaSpread FitReplicas(const records::RunRecord& run,
                          const std::map<std::uint64_t, std::vector<std::size_t>>& replicas,
                          const CalibrationOptions& options, const dc::ModelParameters& initial,
                          const dc::ModelParameters& pooled) {
  ReplicaSpread spread;
  std::vector<dc::ModelParameters> fits;
  for (const auto& [seed, tests] : replicas) {
    // The run's header without its tests and checkpoint (copying the run would copy every
    // snapshot for each replica).
    records::RunRecord one;
    static_cast<records::RunHeader&>(one) = run;
    for (const std::size_t i : tests) {
      one.tests.push_back(run.tests[i]);
    }
    try {
      fits.push_back(CalibrateOnce(one, options, initial).parameters);
      spread.seeds.push_back(seed);
    } catch (const std::exception& e) {
      spread.failed.push_back("seed " + std::to_string(seed) + ": " + e.what());
    }
  }
  for (const auto& p : pooled.parameters()) {
    const bool everywhere = !p.fixed && std::all_of(fits.begin(), fits.end(), [&](const auto& f) {
      const int k = f.Index(p.name);
      return k >= 0 && !f.parameters()[static_cast<std::size_t>(k)].fixed;
    });
    if (everywhere) {
      spread.parameters.push_back(p.name);
    }
  }
  for (const auto& f : fits) {
    std::vector<double> v;
    for (const auto& name : spread.parameters) {
      v.push_back(f.value(name));
    }
    spread.values.push_back(std::move(v));
  }
  const std::size_t n = fits.size();
  for (std::size_t j = 0; j < spread.parameters.size(); ++j) {
    double sum = 0.0;
    for (const auto& v : spread.values) {
      sum += v[j];
    }
    const double mean = n > 0 ? sum / static_cast<double>(n) : 0.0;
    double ss = 0.0;
    for (const auto& v : spread.values) {
      ss += (v[j] - mean) * (v[j] - mean);
    }
    spread.mean.push_back(mean);
    spread.std_dev.push_back(n > 1 ? std::sqrt(ss / static_cast<double>(n - 1))
                                   : std::numeric_limits<double>::quiet_NaN());
  }
  return spread;
}

}  // namespace

CalibrationResult Calibrate(const records::RunRecord& run, const CalibrationOptions& options,
                            const dc::ModelParameters& initial) {
  std::string error;
  if (!options.IsValid(&error)) {
    throw std::invalid_argument(error);
  }
  CalibrationResult result = CalibrateOnce(run, options, initial);
  const auto replicas = Replicas(run);
  if (replicas.size() >= 2) {
    ReplicaSpread spread = FitReplicas(run, replicas, options, initial, result.parameters);
    for (const auto& f : spread.failed) {
      result.report.warnings.push_back("replica fit failed: " + f);
    }
    if (spread.seeds.size() < 2) {
      result.report.warnings.push_back(
          "fewer than two replicas could be fitted alone: no sample-to-sample spread");
    }
    result.report.replicas = std::move(spread);
  }
  return result;
}

CalibrationResult CalibrateFile(const std::filesystem::path& records_path,
                                const CalibrationOptions& options,
                                const dc::ModelParameters& initial,
                                const records::ReadOptions& read_options) {
  const records::RunRecord run = records::read_run(records_path.string(), read_options);
  CalibrationResult r = Calibrate(run, options, initial);
  r.report.provenance.records_path = std::filesystem::absolute(records_path).string();
  r.report.provenance.records_sha256 = Sha256File(records_path);
  return r;
}

std::string ParameterFileText(const CalibrationResult& result, const CalibrationOptions& options) {
  std::string head;
  const auto& warnings = result.report.warnings;
  if (!warnings.empty()) {
    head = "# WARNING: this fit has " + std::to_string(warnings.size()) +
           " warning(s) (calibration.status = \"warnings\"); check them before using the "
           "parameters:\n";
    for (const auto& w : warnings) {
      head += "#   " + common::printable(w, 2000) + "\n";  // one line, printable
    }
  }
  return head + result.parameters.ToToml() + "\n" + ReportToToml(result.report, options);
}

void WriteParameterFile(const CalibrationResult& result, const CalibrationOptions& options,
                        const std::filesystem::path& path) {
  constitutive::WriteTextFileAtomically(path, ParameterFileText(result, options));
}

std::string SummaryText(const CalibrationResult& result) {
  const CalibrationReport& rep = result.report;
  std::ostringstream os;
  os.precision(6);
  os << "isotropic block: " << rep.isotropic_states << " states, " << rep.isotropic.num_residuals
     << " residuals, " << rep.isotropic.num_free << " free parameters\n";
  os << "  objective (1/2 sum r^2): start " << rep.isotropic.initial_cost;
  if (rep.isotropic.global_used) {
    os << ", global stage " << rep.isotropic.global_cost << " (" << rep.isotropic.global_evaluations
       << " evaluations)";
  }
  os << ", final " << rep.isotropic.final_cost << "\n";
  for (const auto& p : result.parameters.parameters()) {
    os << "  " << p.name << " = " << p.value;
    if (p.std_error) {
      os << " +- " << *p.std_error;
    }
    if (p.fixed) {
      os << " (fixed)";
    }
    os << "\n";
  }
  os << "anisotropy block: " << rep.shear_fits.size() << " shear curves\n";
  for (const auto& f : rep.forms) {
    if (f.chosen) {
      os << "  " << f.quantity << ": " << dc::FormName(f.kind) << " (BIC " << f.bic << ", AIC "
         << f.aic << ")\n";
    }
  }
  os << "quality (block mode quantity role: points, rms, max rel. error, R^2):\n";
  for (const auto& q : rep.quality) {
    os << "  " << q.block << " " << q.mode << " " << q.quantity << " " << q.role << ": " << q.points
       << ", " << q.rms << ", " << q.max_relative_error << ", " << q.r_squared << "\n";
  }
  if (rep.replicas && !rep.replicas->parameters.empty()) {
    const ReplicaSpread& r = *rep.replicas;
    os << "replicas: " << r.seeds.size() << " fitted alone (seeds";
    for (const auto seed : r.seeds) {
      os << " " << seed;
    }
    os << "); pooled value +- standard error, replica mean +- sample standard deviation:\n";
    for (std::size_t j = 0; j < r.parameters.size(); ++j) {
      const auto& p = result.parameters.at(r.parameters[j]);
      os << "  " << p.name << " = " << p.value;
      if (p.std_error) {
        os << " +- " << *p.std_error;
      }
      os << "; replicas " << r.mean[j] << " +- " << r.std_dev[j] << "\n";
    }
  }
  if (!rep.warnings.empty()) {
    os << rep.warnings.size() << " warning(s) (report.warnings, [calibration] warnings)\n";
  }
  return os.str();
}

}  // namespace demcal::calibration
