// The isotropic block of the calibration (docs/calibration.md, "Isotropic block").
#include <algorithm>
#include <array>
#include <map>
#include <stdexcept>

#include <ceres/autodiff_cost_function.h>

#include "demcal/constitutive/laws.hpp"
#include "fit_blocks.hpp"

namespace demcal::calibration::detail {

namespace dc = demcal::constitutive;

namespace {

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

}  // namespace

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
              new IsoResidual{fit_states[i]->nu, y[i], inv[i], q}),
          kIsoQuantities[q]);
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

}  // namespace demcal::calibration::detail
