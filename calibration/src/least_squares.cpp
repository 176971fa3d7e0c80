#include "demcal/calibration/least_squares.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#include <ceres/ceres.h>
#include <ceres/covariance.h>
#include <Eigen/SVD>
#include <nlopt.hpp>

#include "enum_names.hpp"

namespace demcal::calibration {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string Num(double v) {
  std::ostringstream os;
  os.precision(6);
  os << v;
  return os.str();
}

std::string NloptResultName(nlopt::result r) {
  switch (r) {
    case nlopt::SUCCESS:
      return "success";
    case nlopt::STOPVAL_REACHED:
      return "stopval reached";
    case nlopt::FTOL_REACHED:
      return "ftol reached";
    case nlopt::XTOL_REACHED:
      return "xtol reached";
    case nlopt::MAXEVAL_REACHED:
      return "maxeval reached";
    case nlopt::MAXTIME_REACHED:
      return "maxtime reached";
    default:
      return "nlopt result " + std::to_string(static_cast<int>(r));
  }
}

std::unique_ptr<ceres::LossFunction> MakeLoss(LossKind kind, double scale) {
  switch (kind) {
    case LossKind::kNone:
      return nullptr;
    case LossKind::kHuber:
      return std::make_unique<ceres::HuberLoss>(scale);
    case LossKind::kCauchy:
      return std::make_unique<ceres::CauchyLoss>(scale);
  }
  return nullptr;
}

// A cost function whose residuals and Jacobian rows are those of `inner` times *weight: the
// residuals of one group weighted by 1 / sigma_g, the weight updated by Solve between polishes.
class GroupWeightedCost final : public ceres::CostFunction {
 public:
  GroupWeightedCost(const ceres::CostFunction* inner, const double* weight)
      : inner_(inner), weight_(weight) {
    set_num_residuals(inner->num_residuals());
    *mutable_parameter_block_sizes() = inner->parameter_block_sizes();
  }
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    if (!inner_->Evaluate(parameters, residuals, jacobians)) {
      return false;
    }
    const double w = *weight_;
    const int m = num_residuals();
    for (int i = 0; i < m; ++i) {
      residuals[i] *= w;
    }
    if (jacobians != nullptr) {
      const auto& sizes = parameter_block_sizes();
      for (std::size_t k = 0; k < sizes.size(); ++k) {
        if (jacobians[k] != nullptr) {
          for (int j = 0; j < m * sizes[k]; ++j) {
            jacobians[k][j] *= w;
          }
        }
      }
    }
    return true;
  }

 private:
  const ceres::CostFunction* inner_;
  const double* weight_;
};

// The Ceres problem over the parameter values x (one block of size 1 per parameter). With two or
// more residual groups every residual block is a GroupWeightedCost over weights[g], with the
// robust loss of its group (scale weights[g] c, so that c stays in the units of the unweighted
// residuals: w^2 rho_c(s / w^2) = rho_{w c}(s) for Huber and Cauchy).
struct Built {
  std::vector<double> x;
  std::vector<double> weights;
  std::vector<std::unique_ptr<ceres::CostFunction>> wrapped;
  std::vector<std::unique_ptr<ceres::LossFunctionWrapper>> group_losses;
  std::unique_ptr<ceres::LossFunction> loss;
  std::unique_ptr<ceres::Problem> problem;  // last: destroyed before what it points to
  std::vector<int> free;                    // indices of the free parameters
};

double Cost(ceres::Problem& problem) {
  double cost = 0.0;
  ceres::Problem::EvaluateOptions eo;
  eo.num_threads = 1;
  if (!problem.Evaluate(eo, &cost, nullptr, nullptr, nullptr)) {
    return kNaN;
  }
  return cost;
}

std::vector<double*> FreeBlocks(Built& b) {
  std::vector<double*> blocks;
  for (const int i : b.free) {
    blocks.push_back(&b.x[i]);
  }
  return blocks;
}

Eigen::MatrixXd Dense(const ceres::CRSMatrix& crs) {
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(crs.num_rows, crs.num_cols);
  for (int row = 0; row < crs.num_rows; ++row) {
    for (int k = crs.rows[row]; k < crs.rows[row + 1]; ++k) {
      J(row, crs.cols[k]) = crs.values[k];
    }
  }
  return J;
}

// The groups' sums, degrees of freedom and sigmas at b.x (ResidualGroup), from the unweighted
// residuals r = r_w / w_g and the hat matrix H = J (J'J)^+ J' of the weighted (and, with a robust
// loss, corrected) Jacobian J of the free parameters: h_ii = sum_k U_ik^2 over the singular
// values above rank_tolerance times the largest (U of the thin SVD of the column-scaled J, which
// spans the same columns). The diagonal sums to the rank of J, p for a full-rank J.
std::vector<ResidualGroup> EstimateGroups(const SolverOptions& o, Built& b,
                                          const std::vector<std::string>& names,
                                          const std::vector<int>& row_group) {
  std::vector<ResidualGroup> groups(names.size());
  for (std::size_t g = 0; g < names.size(); ++g) {
    groups[g].name = names[g];
  }
  ceres::Problem::EvaluateOptions eo;
  eo.parameter_blocks = FreeBlocks(b);
  eo.num_threads = 1;
  eo.apply_loss_function = false;
  std::vector<double> res;
  if (!b.problem->Evaluate(eo, nullptr, &res, nullptr, nullptr)) {
    return groups;
  }
  for (std::size_t i = 0; i < res.size(); ++i) {
    ResidualGroup& g = groups[row_group[i]];
    const double u = res[i] / b.weights[row_group[i]];
    double rho[3] = {u * u, 1.0, 0.0};
    if (b.loss != nullptr) {
      b.loss->Evaluate(u * u, rho);
    }
    g.rss += rho[0];
    ++g.residuals;
  }
  eo.apply_loss_function = true;
  ceres::CRSMatrix crs;
  if (!b.problem->Evaluate(eo, nullptr, nullptr, nullptr, &crs)) {
    return groups;
  }
  Eigen::MatrixXd J = Dense(crs);
  if (!J.allFinite()) {
    return groups;
  }
  for (int j = 0; j < J.cols(); ++j) {
    const double nrm = J.col(j).norm();
    if (nrm > 0.0) {
      J.col(j) /= nrm;
    }
  }
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(J, Eigen::ComputeThinU);
  const Eigen::VectorXd& sv = svd.singularValues();
  const double smax = sv.size() > 0 ? sv(0) : 0.0;
  std::vector<double> leverage(names.size(), 0.0);
  for (int k = 0; k < sv.size(); ++k) {
    if (sv(k) > o.rank_tolerance * smax) {
      for (int i = 0; i < J.rows(); ++i) {
        leverage[row_group[i]] += svd.matrixU()(i, k) * svd.matrixU()(i, k);
      }
    }
  }
  for (std::size_t g = 0; g < groups.size(); ++g) {
    ResidualGroup& gr = groups[g];
    gr.degrees_of_freedom = gr.residuals - leverage[g];
    // No degrees of freedom (the parameters fit the group exactly, up to rounding) or a zero
    // residual sum: no variance to estimate.
    if (gr.degrees_of_freedom > 1e-6 * gr.residuals && gr.rss > 0.0 && std::isfinite(gr.rss)) {
      gr.sigma = std::sqrt(gr.rss / gr.degrees_of_freedom);
      gr.estimated = true;
    }
  }
  return groups;
}

// Feasible generalised least squares over the residual groups, from the polished unweighted fit
// in b: estimate each group's sigma, weight its residuals by 1 / sigma, polish again (Ceres only),
// until no sigma changes by more than reweighting_tolerance (relative) or max_reweightings
// polishes. A group without an estimate keeps its weight. Fills the costs and the reweighting
// figures of r; `summary` becomes the last polish's.
std::vector<ResidualGroup> Reweight(const SolverOptions& o, const ceres::Solver::Options& so,
                                    Built& b, const std::vector<std::string>& names,
                                    const std::vector<int>& row_group,
                                    ceres::Solver::Summary& summary, FitResult& r) {
  std::vector<ResidualGroup> est = EstimateGroups(o, b, names, row_group);
  std::vector<bool> weighted(names.size(), false);  // weight from an estimate
  r.reweighting_converged = false;
  r.reweighting_iterations = 0;
  for (;;) {
    if (r.reweighting_iterations > 0) {
      bool settled = true;
      for (std::size_t g = 0; g < est.size(); ++g) {
        if (est[g].estimated != weighted[g] ||
            (est[g].estimated &&
             std::abs(est[g].sigma * b.weights[g] - 1.0) >= o.reweighting_tolerance)) {
          settled = false;
        }
      }
      if (settled) {
        r.reweighting_converged = true;
        break;
      }
    } else if (std::none_of(est.begin(), est.end(),
                            [](const ResidualGroup& g) { return g.estimated; })) {
      r.reweighting_converged = true;  // nothing to weight: the unweighted fit stands
      break;
    }
    if (r.reweighting_iterations >= o.max_reweightings) {
      break;
    }
    for (std::size_t g = 0; g < est.size(); ++g) {
      if (est[g].estimated) {
        b.weights[g] = 1.0 / est[g].sigma;
        weighted[g] = true;
        if (!b.group_losses.empty()) {
          b.group_losses[g]->Reset(MakeLoss(o.loss, o.loss_scale * b.weights[g]).release(),
                                   ceres::TAKE_OWNERSHIP);
        }
      }
    }
    ceres::Solve(so, b.problem.get(), &summary);
    ++r.reweighting_iterations;
    est = EstimateGroups(o, b, names, row_group);
  }
  double rss = 0.0;
  std::size_t counted = 0;
  for (std::size_t g = 0; g < est.size(); ++g) {
    rss += est[g].rss;
    counted += static_cast<std::size_t>(est[g].residuals);
    est[g].weight = b.weights[g];
  }
  // (The residuals could not be evaluated at the solution when none were counted.)
  r.final_cost = counted == row_group.size() ? 0.5 * rss : kNaN;
  r.weighted_cost = Cost(*b.problem);
  return est;
}

}  // namespace

namespace {
constexpr detail::EnumNames<LossKind, 3> kLosses{
    {{LossKind::kNone, "none"}, {LossKind::kHuber, "huber"}, {LossKind::kCauchy, "cauchy"}}};
constexpr detail::EnumNames<GlobalAlgorithm, 2> kGlobalAlgorithms{
    {{GlobalAlgorithm::kCrs2, "crs2"}, {GlobalAlgorithm::kMlsl, "mlsl"}}};
}  // namespace

std::string_view LossName(LossKind kind) {
  return detail::NameOf(kLosses, kind);
}

std::optional<LossKind> ParseLoss(std::string_view name) {
  return detail::ValueOf(kLosses, name);
}

std::string_view GlobalAlgorithmName(GlobalAlgorithm a) {
  return detail::NameOf(kGlobalAlgorithms, a);
}

std::optional<GlobalAlgorithm> ParseGlobalAlgorithm(std::string_view name) {
  return detail::ValueOf(kGlobalAlgorithms, name);
}

bool GlobalOptions::IsValid(std::string* error) const {
  if (max_evaluations < 1) {
    if (error != nullptr) {
      *error = "global.max_evaluations must be >= 1, is " + std::to_string(max_evaluations);
    }
    return false;
  }
  return true;
}

bool SolverOptions::IsValid(std::string* error) const {
  auto fail = [error](const std::string& m) {
    if (error != nullptr) {
      *error = m;
    }
    return false;
  };
  if (!(loss_scale > 0.0 && std::isfinite(loss_scale))) {
    return fail("loss_scale must be finite and > 0, is " + Num(loss_scale));
  }
  if (max_iterations < 1) {
    return fail("max_iterations must be >= 1, is " + std::to_string(max_iterations));
  }
  for (const auto& [name, v] : {std::pair{"function_tolerance", function_tolerance},
                                std::pair{"gradient_tolerance", gradient_tolerance},
                                std::pair{"parameter_tolerance", parameter_tolerance},
                                std::pair{"rank_tolerance", rank_tolerance}}) {
    if (!(v > 0.0 && v < 1.0)) {
      return fail(std::string(name) + " must lie in (0, 1), is " + Num(v));
    }
  }
  if (!(reweighting_tolerance > 0.0 && reweighting_tolerance < 1.0)) {
    return fail("reweighting_tolerance must lie in (0, 1), is " + Num(reweighting_tolerance));
  }
  if (!(min_covariance_scale >= 0.0 && std::isfinite(min_covariance_scale))) {
    return fail("min_covariance_scale must be finite and >= 0, is " + Num(min_covariance_scale));
  }
  if (max_reweightings < 1) {
    return fail("max_reweightings must be >= 1, is " + std::to_string(max_reweightings));
  }
  return global.IsValid(error);
}

int FitResult::Index(std::string_view name) const {
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (names[i] == name) {
      return static_cast<int>(i);
    }
  }
  return -1;
}

double FitResult::value(std::string_view name) const {
  const int i = Index(name);
  if (i < 0) {
    throw std::out_of_range("no fitted parameter named '" + std::string(name) + "'");
  }
  return values[static_cast<std::size_t>(i)];
}

LeastSquaresProblem::LeastSquaresProblem(std::vector<ParameterSpec> parameters)
    : params_(std::move(parameters)) {
  for (std::size_t i = 0; i < params_.size(); ++i) {
    const ParameterSpec& p = params_[i];
    const std::string what = "parameter '" + p.name + "'";
    if (p.name.empty()) {
      throw std::invalid_argument("parameter " + std::to_string(i) + " has no name");
    }
    for (std::size_t j = 0; j < i; ++j) {
      if (params_[j].name == p.name) {
        throw std::invalid_argument(what + " is listed twice");
      }
    }
    if (!std::isfinite(p.value)) {
      throw std::invalid_argument(what + ": start value " + Num(p.value) + " is not finite");
    }
    if ((p.lower && std::isnan(*p.lower)) || (p.upper && std::isnan(*p.upper))) {
      throw std::invalid_argument(what + ": a bound is NaN");
    }
    if (p.lower && p.upper && *p.lower > *p.upper) {
      throw std::invalid_argument(what + ": lower bound " + Num(*p.lower) +
                                  " exceeds upper bound " + Num(*p.upper));
    }
    if ((p.lower && p.value < *p.lower) || (p.upper && p.value > *p.upper)) {
      throw std::invalid_argument(what + ": start value " + Num(p.value) +
                                  " lies outside its bounds");
    }
  }
}

LeastSquaresProblem::~LeastSquaresProblem() = default;

void LeastSquaresProblem::AddResidualBlock(ceres::CostFunction* cost, const std::string& group) {
  std::unique_ptr<ceres::CostFunction> owned(cost);
  const auto& sizes = owned->parameter_block_sizes();
  if (sizes.size() != params_.size() ||
      std::any_of(sizes.begin(), sizes.end(), [](int s) { return s != 1; })) {
    throw std::invalid_argument("AddResidualBlock: the cost function must take " +
                                std::to_string(params_.size()) +
                                " parameter blocks of size 1, one per parameter");
  }
  num_residuals_ += owned->num_residuals();
  costs_.push_back(std::move(owned));
  const auto it = std::find(groups_.begin(), groups_.end(), group);
  cost_group_.push_back(static_cast<int>(it - groups_.begin()));
  if (it == groups_.end()) {
    groups_.push_back(group);
  }
}

FitResult LeastSquaresProblem::Solve(const SolverOptions& options) const {
  std::string error;
  if (!options.IsValid(&error)) {
    throw std::invalid_argument("solver options: " + error);
  }
  const int n = static_cast<int>(params_.size());
  Built b;
  b.x.resize(params_.size());
  for (int i = 0; i < n; ++i) {
    b.x[i] = params_[i].value;
    if (!params_[i].fixed) {
      b.free.push_back(i);
    }
  }
  const int p = static_cast<int>(b.free.size());
  if (p == 0) {
    throw std::invalid_argument("no free parameters to fit");
  }
  if (num_residuals_ < p) {
    throw std::runtime_error("too few data: " + std::to_string(num_residuals_) + " residuals for " +
                             std::to_string(p) + " free parameters");
  }

  ceres::Problem::Options po;
  po.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  po.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  b.problem = std::make_unique<ceres::Problem>(po);
  b.loss = MakeLoss(options.loss, options.loss_scale);
  std::vector<double*> blocks;
  for (double& v : b.x) {
    blocks.push_back(&v);
  }
  const int num_groups = static_cast<int>(groups_.size());
  const bool grouped = num_groups >= 2;
  if (grouped) {
    b.weights.assign(groups_.size(), 1.0);
    if (b.loss != nullptr) {
      for (int g = 0; g < num_groups; ++g) {
        b.group_losses.push_back(std::make_unique<ceres::LossFunctionWrapper>(
            MakeLoss(options.loss, options.loss_scale).release(), ceres::TAKE_OWNERSHIP));
      }
    }
    for (std::size_t k = 0; k < costs_.size(); ++k) {
      const int g = cost_group_[k];
      b.wrapped.push_back(std::make_unique<GroupWeightedCost>(costs_[k].get(), &b.weights[g]));
      b.problem->AddResidualBlock(b.wrapped.back().get(),
                                  b.loss != nullptr ? b.group_losses[g].get() : nullptr, blocks);
    }
  } else {
    for (const auto& c : costs_) {
      b.problem->AddResidualBlock(c.get(), b.loss.get(), blocks);
    }
  }
  for (int i = 0; i < n; ++i) {
    double* blk = &b.x[i];
    if (!b.problem->HasParameterBlock(blk)) {
      continue;
    }
    if (params_[i].fixed) {
      b.problem->SetParameterBlockConstant(blk);
      continue;
    }
    if (params_[i].lower) {
      b.problem->SetParameterLowerBound(blk, 0, *params_[i].lower);
    }
    if (params_[i].upper) {
      b.problem->SetParameterUpperBound(blk, 0, *params_[i].upper);
    }
  }

  FitResult r;
  for (const auto& ps : params_) {
    r.names.push_back(ps.name);
    r.fixed.push_back(ps.fixed);
  }
  r.num_residuals = num_residuals_;
  r.num_free = p;
  r.initial_cost = Cost(*b.problem);
  if (!std::isfinite(r.initial_cost) && !options.global.enabled) {
    throw std::runtime_error("the cost is not finite at the starting point");
  }

  bool polish_from_start_too = false;
  std::vector<double> start_values;
  // Global stage: NLopt over the free parameters within their bounds.
  if (options.global.enabled) {
    std::vector<double> lo, hi, x0;
    for (const int i : b.free) {
      const ParameterSpec& ps = params_[i];
      if (!ps.lower || !ps.upper) {
        throw std::invalid_argument(
            "the global start needs both bounds on every free "
            "parameter; '" +
            ps.name + "' has " + (ps.lower ? "no upper" : "no lower") + " bound");
      }
      lo.push_back(*ps.lower);
      hi.push_back(*ps.upper);
      x0.push_back(b.x[i]);
    }
    const auto np = static_cast<unsigned>(p);
    const bool mlsl = options.global.algorithm == GlobalAlgorithm::kMlsl;
    nlopt::opt opt(mlsl ? nlopt::G_MLSL_LDS : nlopt::GN_CRS2_LM, np);
    nlopt::opt local(nlopt::LN_BOBYQA, np);
    if (mlsl) {
      local.set_xtol_rel(1e-6);
      local.set_maxeval(std::max(50, options.global.max_evaluations / 20));
      opt.set_local_optimizer(local);
    }
    opt.set_lower_bounds(lo);
    opt.set_upper_bounds(hi);
    opt.set_maxeval(options.global.max_evaluations);
    opt.set_xtol_rel(1e-10);
    struct Ctx {
      Built* b;
      int evaluations = 0;
    } ctx{&b};
    auto objective = [](const std::vector<double>& xs, std::vector<double>& /*grad*/,
                        void* data) -> double {
      auto* c = static_cast<Ctx*>(data);
      for (std::size_t k = 0; k < xs.size(); ++k) {
        c->b->x[c->b->free[k]] = xs[k];
      }
      ++c->evaluations;
      const double cost = Cost(*c->b->problem);
      return std::isfinite(cost) ? cost : std::numeric_limits<double>::max();
    };
    opt.set_min_objective(objective, &ctx);
    nlopt::srand(options.global.seed);
    std::vector<double> xg = x0;
    double fg = 0.0;
    try {
      const nlopt::result res = opt.optimize(xg, fg);
      r.global_status = NloptResultName(res);
    } catch (const nlopt::roundoff_limited&) {
      r.global_status = "roundoff limited";
    } catch (const std::exception& e) {
      r.global_status = std::string("failed: ") + e.what();
    }
    r.global_used = true;
    r.global_evaluations = ctx.evaluations;
    for (std::size_t k = 0; k < xg.size(); ++k) {
      b.x[b.free[k]] = xg[k];
    }
    r.global_cost = Cost(*b.problem);
    if (!std::isfinite(r.global_cost)) {
      if (!std::isfinite(r.initial_cost)) {
        throw std::runtime_error(
            "the cost is not finite at the starting point, nor at the point "
            "the global stage found");
      }
      for (std::size_t k = 0; k < x0.size(); ++k) {
        b.x[b.free[k]] = x0[k];
      }
    } else if (std::isfinite(r.initial_cost)) {
      polish_from_start_too = true;
    }
    start_values.assign(x0.begin(), x0.end());
  }

  // Ceres polish.
  ceres::Solver::Options so;
  so.minimizer_type = ceres::TRUST_REGION;
  so.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  so.linear_solver_type = ceres::DENSE_QR;
  so.max_num_iterations = options.max_iterations;
  so.function_tolerance = options.function_tolerance;
  so.gradient_tolerance = options.gradient_tolerance;
  so.parameter_tolerance = options.parameter_tolerance;
  so.num_threads = 1;
  so.logging_type = ceres::SILENT;
  so.minimizer_progress_to_stdout = false;
  ceres::Solver::Summary summary;
  ceres::Solve(so, b.problem.get(), &summary);
  r.final_cost = Cost(*b.problem);
  if (polish_from_start_too) {
    // Polish the plain start as well and keep the better minimum: the global stage, with its
    // budget of evaluations, can end farther from the minimum than the start was.
    const std::vector<double> x_global = b.x;
    for (std::size_t k = 0; k < start_values.size(); ++k) {
      b.x[b.free[k]] = start_values[k];
    }
    ceres::Solver::Summary other;
    ceres::Solve(so, b.problem.get(), &other);
    const double cost = Cost(*b.problem);
    if (cost < r.final_cost) {
      r.final_cost = cost;
      summary = other;
      r.polished_from = "start";
    } else {
      b.x = x_global;
      r.polished_from = "global";
    }
  } else {
    r.polished_from = r.global_used ? "global" : "start";
  }
  r.weighted_cost = r.final_cost;
  if (grouped) {
    std::vector<int> row_group;
    for (std::size_t k = 0; k < costs_.size(); ++k) {
      row_group.insert(row_group.end(), static_cast<std::size_t>(costs_[k]->num_residuals()),
                       cost_group_[k]);
    }
    r.groups = Reweight(options, so, b, groups_, row_group, summary, r);
  } else if (!groups_.empty()) {
    ResidualGroup g;
    g.name = groups_[0];
    g.residuals = num_residuals_;
    g.rss = 2.0 * r.final_cost;
    g.degrees_of_freedom = num_residuals_ - p;
    if (g.degrees_of_freedom > 0.0 && g.rss > 0.0 && std::isfinite(g.rss)) {
      g.sigma = std::sqrt(g.rss / g.degrees_of_freedom);
      g.estimated = true;
    }
    r.groups.push_back(g);
  }
  r.converged = summary.termination_type == ceres::CONVERGENCE;
  r.termination = summary.message;
  r.report = summary.BriefReport();
  r.values = b.x;
  r.residual_variance = num_residuals_ > p ? 2.0 * r.weighted_cost / (num_residuals_ - p) : kNaN;
  for (const int i : b.free) {
    r.free_names.push_back(params_[i].name);
    const double v = b.x[i];
    if ((params_[i].lower && v <= *params_[i].lower) ||
        (params_[i].upper && v >= *params_[i].upper)) {
      r.at_bounds.push_back(params_[i].name);
    }
  }

  // Rank check on the column-scaled Jacobian of the free parameters.
  const std::vector<double*> free_blocks = FreeBlocks(b);
  ceres::Problem::EvaluateOptions eo;
  eo.parameter_blocks = free_blocks;
  eo.num_threads = 1;
  ceres::CRSMatrix crs;
  double cost_at = 0.0;
  std::vector<bool> undetermined(static_cast<std::size_t>(p), false);
  bool rank_deficient = false;
  bool ceres_covariance = true;
  Eigen::MatrixXd jacobian;
  if (b.problem->Evaluate(eo, &cost_at, nullptr, nullptr, &crs)) {
    Eigen::MatrixXd J = Dense(crs);
    bool finite = J.allFinite();
    if (finite) {
      Eigen::JacobiSVD<Eigen::MatrixXd> raw(J);
      const Eigen::VectorXd& rs = raw.singularValues();
      const double ratio = rs.size() > 0 && rs(0) > 0.0 ? rs(rs.size() - 1) / rs(0) : 0.0;
      ceres_covariance = ratio * ratio >= 1e-14;
      jacobian = J;
      for (int j = 0; j < p; ++j) {
        const double nrm = J.col(j).norm();
        if (nrm > 0.0) {
          J.col(j) /= nrm;
        } else {
          undetermined[j] = true;
          rank_deficient = true;
        }
      }
      Eigen::JacobiSVD<Eigen::MatrixXd> svd(J, Eigen::ComputeFullV);
      const Eigen::VectorXd& s = svd.singularValues();
      const double smax = s.size() > 0 ? s(0) : 0.0;
      for (int k = 0; k < s.size(); ++k) {
        if (!(s(k) > options.rank_tolerance * smax)) {
          rank_deficient = true;
          const Eigen::VectorXd v = svd.matrixV().col(k);
          for (int j = 0; j < p; ++j) {
            if (std::abs(v(j)) > 0.1) {
              undetermined[j] = true;
            }
          }
        }
      }
    } else {
      r.rank_message = "the Jacobian is not finite at the solution; no covariance";
    }
    if (rank_deficient) {
      std::string list;
      for (int j = 0; j < p; ++j) {
        if (undetermined[j]) {
          r.unidentifiable.push_back(params_[b.free[j]].name);
          list += (list.empty() ? "" : ", ") + params_[b.free[j]].name;
        }
      }
      r.rank_message = "the Jacobian is rank deficient: the data do not determine " + list +
                       " (hold one of them fixed or add data that separates them); their "
                       "standard errors are not reported";
    }
    if (!finite) {
      rank_deficient = true;
      std::fill(undetermined.begin(), undetermined.end(), true);
    }
  } else {
    r.rank_message = "the Jacobian could not be evaluated at the solution; no covariance";
    rank_deficient = true;
    std::fill(undetermined.begin(), undetermined.end(), true);
  }

  // Covariance (Ceres), scaled by the residual variance.
  r.std_errors.assign(params_.size(), std::nullopt);
  r.covariance = Eigen::MatrixXd::Constant(p, p, kNaN);
  r.correlation = Eigen::MatrixXd::Constant(p, p, kNaN);
  const bool all_undetermined =
      std::all_of(undetermined.begin(), undetermined.end(), [](bool u) { return u; });
  if (!all_undetermined && std::isfinite(r.residual_variance)) {
    ceres::Covariance::Options co;
    co.algorithm_type = ceres::DENSE_SVD;
    co.null_space_rank = rank_deficient ? -1 : 0;
    co.min_reciprocal_condition_number = 1e-14;
    co.num_threads = 1;
    ceres::Covariance cov(co);
    std::vector<std::pair<const double*, const double*>> pairs;
    for (int a = 0; a < p; ++a) {
      for (int c = a; c < p; ++c) {
        pairs.emplace_back(free_blocks[a], free_blocks[c]);
      }
    }
    Eigen::MatrixXd scaled_cov;
    bool have = false;
    if (ceres_covariance && cov.Compute(pairs, b.problem.get())) {
      have = true;
      r.covariance_method = "ceres";
    } else if (jacobian.size() > 0) {
      // The unscaled J'J is too ill-conditioned for Ceres (parameters of very different
      // magnitudes): the same pseudo-inverse on the column-scaled Jacobian, unscaled after.
      Eigen::VectorXd d(p);
      Eigen::MatrixXd Js = jacobian;
      for (int j = 0; j < p; ++j) {
        d(j) = Js.col(j).norm();
        if (d(j) > 0.0) {
          Js.col(j) /= d(j);
        }
      }
      Eigen::JacobiSVD<Eigen::MatrixXd> svd(Js, Eigen::ComputeFullV);
      const Eigen::VectorXd& sv = svd.singularValues();
      Eigen::VectorXd inv2 = Eigen::VectorXd::Zero(sv.size());
      for (int k = 0; k < sv.size(); ++k) {
        if (sv(k) > options.rank_tolerance * sv(0)) {
          inv2(k) = 1.0 / (sv(k) * sv(k));
        }
      }
      scaled_cov = svd.matrixV() * inv2.asDiagonal() * svd.matrixV().transpose();
      for (int a = 0; a < p; ++a) {
        for (int c = 0; c < p; ++c) {
          scaled_cov(a, c) = d(a) > 0.0 && d(c) > 0.0 ? scaled_cov(a, c) / (d(a) * d(c)) : kNaN;
        }
      }
      have = true;
      r.covariance_method = "scaled_svd";
    }
    if (have) {
      const double scale = std::max(options.min_covariance_scale, r.residual_variance);
      for (int a = 0; a < p; ++a) {
        for (int c = a; c < p; ++c) {
          double v = 0.0;
          if (r.covariance_method == "ceres") {
            cov.GetCovarianceBlock(free_blocks[a], free_blocks[c], &v);
          } else {
            v = scaled_cov(a, c);
          }
          v *= scale;
          if (undetermined[a] || undetermined[c]) {
            v = kNaN;
          }
          r.covariance(a, c) = v;
          r.covariance(c, a) = v;
        }
      }
      for (int a = 0; a < p; ++a) {
        const double va = r.covariance(a, a);
        if (std::isfinite(va) && va >= 0.0) {
          r.std_errors[b.free[a]] = std::sqrt(va);
        }
        for (int c = 0; c < p; ++c) {
          r.correlation(a, c) =
              r.covariance(a, c) / std::sqrt(r.covariance(a, a) * r.covariance(c, c));
        }
      }
    } else if (r.rank_message.empty()) {
      r.rank_message = "the covariance could not be computed (ill-conditioned Jacobian)";
    }
  }
  return r;
}

}  // namespace demcal::calibration
