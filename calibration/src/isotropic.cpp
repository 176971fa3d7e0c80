// The isotropic block of the calibration (docs/calibration.md, "Isotropic block").
#include <algorithm>
#include <array>
#include <map>
#include <stdexcept>

#include <ceres/dynamic_autodiff_cost_function.h>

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
    r[0] = (IsoModel(T(nu), c, q) - T(y)) * T(inv_scale);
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
  // Jamming branches (StateSample::jamming_branch): "compression" first when present (its nu_c
  // is the model's "nu_c", where a path starts), then in order of first appearance.
  std::vector<std::string> branches;
  std::map<std::string, int> branch_index;
  std::map<std::string, double> branch_lowest;  // lowest nu of each branch's states
  for (const auto* s : fit_states) {
    if (branch_index.emplace(s->jamming_branch, 0).second) {
      branches.push_back(s->jamming_branch);
      branch_lowest[s->jamming_branch] = s->nu;
    }
    branch_lowest[s->jamming_branch] = std::min(branch_lowest[s->jamming_branch], s->nu);
  }
  const auto comp = std::find(branches.begin(), branches.end(), "compression");
  if (comp != branches.end()) {
    std::rotate(branches.begin(), comp, comp + 1);
  }
  // Parameter order: kIsoBounds with the first branch's nu_c in the place of nu_c, then the nu_c
  // of the other branches.
  for (std::size_t k = 0; k < branches.size(); ++k) {
    branch_index[branches[k]] = k == 0 ? kNuCIndex : static_cast<int>(kIsoBounds.size() + k - 1);
  }
  const dc::Parameter& plain = params.at("nu_c");
  auto nu_c_spec = [&](const std::string& branch) {
    const std::string name = std::string(dc::ModelParameters::kBranchPrefix) + branch;
    // A held nu_c holds every branch; otherwise the branch's own entry of `params` (an earlier
    // fit's) gives start, bounds and flag, else nu_c does.
    const bool own = !plain.fixed && params.Index(name) >= 0;
    ParameterSpec s = SpecFrom(own ? params.at(name) : plain, kIsoBounds[kNuCIndex].lower,
                               kIsoBounds[kNuCIndex].upper);
    s.name = name;
    // Every fitted state stays above jamming for every admissible nu_c of its branch: the
    // objective is smooth (no state crosses the branch of the laws at x = 0).
    const double lowest = branch_lowest.at(branch);
    const double cap = lowest * (1.0 - 1e-9);
    s.upper = std::min(*s.upper, cap);
    if (*s.lower > *s.upper) {
      s.lower = std::min(*s.lower, 0.9 * cap);
    }
    if (!s.fixed) {
      s.value = std::clamp(s.value, *s.lower, *s.upper);
    } else if (s.value >= lowest) {
      throw DataError(name + " is fixed at " + Num(s.value) +
                      ", at or above the lowest selected volume fraction " + Num(lowest) +
                      " of that branch");
    }
    return s;
  };
  std::vector<ParameterSpec> specs;
  for (const auto& b : kIsoBounds) {
    specs.push_back(std::string(b.name) == "nu_c" ? nu_c_spec(branches.front())
                                                  : SpecFrom(params.at(b.name), b.lower, b.upper));
  }
  for (std::size_t k = 1; k < branches.size(); ++k) {
    specs.push_back(nu_c_spec(branches[k]));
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
      auto* cost = new ceres::DynamicAutoDiffCostFunction<IsoResidual, 4>(new IsoResidual{
          fit_states[i]->nu, y[i], inv[i], q, branch_index.at(fit_states[i]->jamming_branch)});
      for (std::size_t k = 0; k < specs.size(); ++k) {
        cost->AddParameterBlock(1);
      }
      cost->SetNumResiduals(1);
      problem.AddResidualBlock(cost, kIsoQuantities[q]);
    }
  }
  try {
    rep.isotropic = problem.Solve(io.solver);
  } catch (const std::runtime_error& e) {
    throw DataError(std::string("isotropic block: ") + e.what() + " (" +
                    std::to_string(fit_states.size()) + " selected state(s))");
  }
  const FitResult& f = rep.isotropic;
  params.ClearBranchNuC();
  for (std::size_t i = 0; i < specs.size(); ++i) {
    dc::Parameter fitted;
    fitted.value = f.values[i];
    fitted.fixed = specs[i].fixed;
    fitted.lower = specs[i].lower;
    fitted.upper = specs[i].upper;
    fitted.std_error = f.std_errors[i];
    const bool branch = specs[i].name.starts_with(dc::ModelParameters::kBranchPrefix);
    if (branch) {
      params.SetBranchNuC(specs[i].name.substr(dc::ModelParameters::kBranchPrefix.size()), fitted);
    }
    if (!branch || static_cast<int>(i) == kNuCIndex) {
      dc::Parameter& p = params.at(branch ? "nu_c" : specs[i].name);
      p.value = fitted.value;
      p.lower = fitted.lower;
      p.upper = fitted.upper;
      p.std_error = fitted.std_error;
    }
  }
  AddFitWarnings("isotropic block", f, rep.warnings);

  // Quality per mode (fit or prediction), and end states of the deviatoric tests: a state of a
  // fitted branch with its branch's nu_c, any other with nu_c.
  const dc::IsotropicCoefficients<double> c0 = params.Coefficients().iso;
  auto coefficients = [&](const StateSample& s) {
    dc::IsotropicCoefficients<double> c = c0;
    const auto it = branch_index.find(s.jamming_branch);
    if (it != branch_index.end() && Contains(o.selection.modes, s.mode)) {
      c.nu_c = f.values[static_cast<std::size_t>(it->second)];
    }
    return c;
  };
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
        m.push_back(IsoModel(s->nu, coefficients(*s), q));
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
