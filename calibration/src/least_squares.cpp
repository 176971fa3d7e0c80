#include "demcal/calibration/least_squares.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <ceres/ceres.h>
#include <ceres/covariance.h>
#include <Eigen/SVD>
#include <nlopt.hpp>

#include "demcal/common/toml_reader.hpp"
#include "enum_names.hpp"

namespace demcal::calibration {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string num(double v) {
  return common::format_number(v);
}

std::string nlopt_result_name(nlopt::result r) {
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

std::unique_ptr<ceres::LossFunction> make_loss(LossKind kind, double scale) {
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

double evaluate_cost(ceres::Problem& problem) {
  double cost = 0.0;
  ceres::Problem::EvaluateOptions eo;
  eo.num_threads = 1;
  if (!problem.Evaluate(eo, &cost, nullptr, nullptr, nullptr)) {
    return kNaN;
  }
  return cost;
}

std::vector<double*> free_parameter_blocks(Built& b) {
  std::vector<double*> blocks;
  for (const int i : b.free) {
    blocks.push_back(&b.x[i]);
  }
  return blocks;
}

Eigen::MatrixXd dense(const ceres::CRSMatrix& crs) {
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
std::vector<ResidualGroup> estimate_groups(const SolverOptions& o, Built& b,
                                           const std::vector<std::string>& names,
                                           const std::vector<int>& row_group) {
  std::vector<ResidualGroup> groups(names.size());
  for (std::size_t g = 0; g < names.size(); ++g) {
    groups[g].name = names[g];
  }
  ceres::Problem::EvaluateOptions eo;
  eo.parameter_blocks = free_parameter_blocks(b);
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
  Eigen::MatrixXd J = dense(crs);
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
std::vector<ResidualGroup> reweight(const SolverOptions& o, const ceres::Solver::Options& so,
                                    Built& b, const std::vector<std::string>& names,
                                    const std::vector<int>& row_group,
                                    ceres::Solver::Summary& summary, FitResult& r) {
  std::vector<ResidualGroup> est = estimate_groups(o, b, names, row_group);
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
          b.group_losses[g]->Reset(make_loss(o.loss, o.loss_scale * b.weights[g]).release(),
                                   ceres::TAKE_OWNERSHIP);
        }
      }
    }
    ceres::Solve(so, b.problem.get(), &summary);
    ++r.reweighting_iterations;
    est = estimate_groups(o, b, names, row_group);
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
  r.weighted_cost = evaluate_cost(*b.problem);
  return est;
}

}  // namespace

namespace {
constexpr detail::EnumNames<LossKind, 3> kLosses{
    {{LossKind::kNone, "none"}, {LossKind::kHuber, "huber"}, {LossKind::kCauchy, "cauchy"}}};
constexpr detail::EnumNames<GlobalAlgorithm, 2> kGlobalAlgorithms{
    {{GlobalAlgorithm::kCrs2, "crs2"}, {GlobalAlgorithm::kMlsl, "mlsl"}}};
}  // namespace

std::string_view loss_name(LossKind kind) {
  return detail::name_of(kLosses, kind);
}

std::optional<LossKind> parse_loss(std::string_view name) {
  return detail::value_of(kLosses, name);
}

std::string_view global_algorithm_name(GlobalAlgorithm a) {
  return detail::name_of(kGlobalAlgorithms, a);
}

std::optional<GlobalAlgorithm> parse_global_algorithm(std::string_view name) {
  return detail::value_of(kGlobalAlgorithms, name);
}

bool GlobalOptions::is_valid(std::string* error) const {
  if (max_evaluations < 1) {
    if (error != nullptr) {
      *error = "global.max_evaluations must be >= 1, is " + std::to_string(max_evaluations);
    }
    return false;
  }
  return true;
}

bool SolverOptions::is_valid(std::string* error) const {
  auto fail = [error](const std::string& m) {
    if (error != nullptr) {
      *error = m;
    }
    return false;
  };
  if (!(loss_scale > 0.0 && std::isfinite(loss_scale))) {
    return fail("loss_scale must be finite and > 0, is " + num(loss_scale));
  }
  if (max_iterations < 1) {
    return fail("max_iterations must be >= 1, is " + std::to_string(max_iterations));
  }
  for (const auto& [name, v] : {std::pair{"function_tolerance", function_tolerance},
                                std::pair{"gradient_tolerance", gradient_tolerance},
                                std::pair{"parameter_tolerance", parameter_tolerance},
                                std::pair{"rank_tolerance", rank_tolerance}}) {
    if (!(v > 0.0 && v < 1.0)) {
      return fail(std::string(name) + " must lie in (0, 1), is " + num(v));
    }
  }
  if (!(reweighting_tolerance > 0.0 && reweighting_tolerance < 1.0)) {
    return fail("reweighting_tolerance must lie in (0, 1), is " + num(reweighting_tolerance));
  }
  if (!(min_covariance_scale >= 0.0 && std::isfinite(min_covariance_scale))) {
    return fail("min_covariance_scale must be finite and >= 0, is " + num(min_covariance_scale));
  }
  if (max_reweightings < 1) {
    return fail("max_reweightings must be >= 1, is " + std::to_string(max_reweightings));
  }
  return global.is_valid(error);
}

int FitResult::index(std::string_view name) const {
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (names[i] == name) {
      return static_cast<int>(i);
    }
  }
  return -1;
}

double FitResult::value(std::string_view name) const {
  const int i = index(name);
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
      throw std::invalid_argument(what + ": start value " + num(p.value) + " is not finite");
    }
    if ((p.lower && std::isnan(*p.lower)) || (p.upper && std::isnan(*p.upper))) {
      throw std::invalid_argument(what + ": a bound is NaN");
    }
    if (p.lower && p.upper && *p.lower > *p.upper) {
      throw std::invalid_argument(what + ": lower bound " + num(*p.lower) +
                                  " exceeds upper bound " + num(*p.upper));
    }
    if ((p.lower && p.value < *p.lower) || (p.upper && p.value > *p.upper)) {
      throw std::invalid_argument(what + ": start value " + num(p.value) +
                                  " lies outside its bounds");
    }
  }
}

LeastSquaresProblem::~LeastSquaresProblem() = default;

void LeastSquaresProblem::add_residual_block(ceres::CostFunction* cost, const std::string& group) {
  std::unique_ptr<ceres::CostFunction> owned(cost);
  const auto& sizes = owned->parameter_block_sizes();
  if (sizes.size() != params_.size() ||
      std::any_of(sizes.begin(), sizes.end(), [](int s) { return s != 1; })) {
    throw std::invalid_argument("add_residual_block: the cost function must take " +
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

namespace {

// What Solve reads of a LeastSquaresProblem.
struct ProblemData {
  const std::vector<ParameterSpec>& params;
  const std::vector<std::unique_ptr<ceres::CostFunction>>& costs;
  const std::vector<int>& cost_group;      // group index of each cost
  const std::vector<std::string>& groups;  // group names
  int num_residuals;
};

// b.x at the parameters' start values and b.free the indices of the free ones; no problem yet.
Built start_point(const std::vector<ParameterSpec>& params) {
  const int n = static_cast<int>(params.size());
  Built b;
  b.x.resize(params.size());
  for (int i = 0; i < n; ++i) {
    b.x[i] = params[i].value;
    if (!params[i].fixed) {
      b.free.push_back(i);
    }
  }
  return b;
}

// The Ceres problem over b.x (see Built) with every cost of d, and with the options' loss: with
// two or more groups each cost wrapped in a GroupWeightedCost of its group at weight 1.
void add_costs(const SolverOptions& options, const ProblemData& d, Built& b) {
  ceres::Problem::Options po;
  po.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  po.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  b.problem = std::make_unique<ceres::Problem>(po);
  b.loss = make_loss(options.loss, options.loss_scale);
  std::vector<double*> blocks;
  for (double& v : b.x) {
    blocks.push_back(&v);
  }
  const int num_groups = static_cast<int>(d.groups.size());
  if (num_groups < 2) {
    for (const auto& c : d.costs) {
      b.problem->AddResidualBlock(c.get(), b.loss.get(), blocks);
    }
    return;
  }
  b.weights.assign(d.groups.size(), 1.0);
  if (b.loss != nullptr) {
    for (int g = 0; g < num_groups; ++g) {
      b.group_losses.push_back(std::make_unique<ceres::LossFunctionWrapper>(
          make_loss(options.loss, options.loss_scale).release(), ceres::TAKE_OWNERSHIP));
    }
  }
  for (std::size_t k = 0; k < d.costs.size(); ++k) {
    const int g = d.cost_group[k];
    b.wrapped.push_back(std::make_unique<GroupWeightedCost>(d.costs[k].get(), &b.weights[g]));
    b.problem->AddResidualBlock(b.wrapped.back().get(),
                                b.loss != nullptr ? b.group_losses[g].get() : nullptr, blocks);
  }
}

// Fixed parameters held constant, free ones within their bounds (a parameter no cost function
// reads is not in the problem and keeps its start value).
void set_bounds(const std::vector<ParameterSpec>& params, Built& b) {
  const int n = static_cast<int>(params.size());
  for (int i = 0; i < n; ++i) {
    double* blk = &b.x[i];
    if (!b.problem->HasParameterBlock(blk)) {
      continue;
    }
    if (params[i].fixed) {
      b.problem->SetParameterBlockConstant(blk);
      continue;
    }
    if (params[i].lower) {
      b.problem->SetParameterLowerBound(blk, 0, *params[i].lower);
    }
    if (params[i].upper) {
      b.problem->SetParameterUpperBound(blk, 0, *params[i].upper);
    }
  }
}

// The result's names, flags and sizes, and the cost at the start (which must be finite unless a
// global stage follows: std::runtime_error otherwise).
FitResult start_result(const SolverOptions& options, const ProblemData& d, Built& b) {
  FitResult r;
  for (const auto& ps : d.params) {
    r.names.push_back(ps.name);
    r.fixed.push_back(ps.fixed);
  }
  r.num_residuals = d.num_residuals;
  r.num_free = static_cast<int>(b.free.size());
  r.initial_cost = evaluate_cost(*b.problem);
  if (!std::isfinite(r.initial_cost) && !options.global.enabled) {
    throw std::runtime_error("the cost is not finite at the starting point");
  }
  return r;
}

// The box and start of the global stage over the free parameters; std::invalid_argument for a
// free parameter without both bounds.
struct GlobalBox {
  std::vector<double> lo, hi, x0;
};

GlobalBox global_bounds(const std::vector<ParameterSpec>& params, const Built& b) {
  GlobalBox box;
  for (const int i : b.free) {
    const ParameterSpec& ps = params[i];
    if (!ps.lower || !ps.upper) {
      throw std::invalid_argument(
          "the global start needs both bounds on every free "
          "parameter; '" +
          ps.name + "' has " + (ps.lower ? "no upper" : "no lower") + " bound");
    }
    box.lo.push_back(*ps.lower);
    box.hi.push_back(*ps.upper);
    box.x0.push_back(b.x[i]);
  }
  return box;
}

// NLopt (CRS2, or MLSL with BOBYQA local searches) minimising the cost over the box from its
// start, with the options' budget and seed; a non-finite cost counts as the largest double.
// Returns the point it found (the start where it found none) and fills r's global figures.
std::vector<double> run_global(const GlobalOptions& g, const GlobalBox& box, Built& b,
                               FitResult& r) {
  const auto np = static_cast<unsigned>(box.x0.size());
  const bool mlsl = g.algorithm == GlobalAlgorithm::kMlsl;
  nlopt::opt opt(mlsl ? nlopt::G_MLSL_LDS : nlopt::GN_CRS2_LM, np);
  nlopt::opt local(nlopt::LN_BOBYQA, np);
  if (mlsl) {
    local.set_xtol_rel(1e-6);
    local.set_maxeval(std::max(50, g.max_evaluations / 20));
    opt.set_local_optimizer(local);
  }
  opt.set_lower_bounds(box.lo);
  opt.set_upper_bounds(box.hi);
  opt.set_maxeval(g.max_evaluations);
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
    const double cost = evaluate_cost(*c->b->problem);
    return std::isfinite(cost) ? cost : std::numeric_limits<double>::max();
  };
  opt.set_min_objective(objective, &ctx);
  nlopt::srand(g.seed);
  std::vector<double> xg = box.x0;
  double fg = 0.0;
  try {
    const nlopt::result res = opt.optimize(xg, fg);
    r.global_status = nlopt_result_name(res);
  } catch (const nlopt::roundoff_limited&) {
    r.global_status = "roundoff limited";
  } catch (const std::exception& e) {
    r.global_status = std::string("failed: ") + e.what();
  }
  r.global_used = true;
  r.global_evaluations = ctx.evaluations;
  return xg;
}

// The global stage: b.x becomes the point NLopt found, or the start again where the cost is not
// finite there (std::runtime_error when it is finite at neither). Returns the start values of
// the free parameters when both costs are finite, for the polish to start from as well; else
// nothing.
std::vector<double> global_stage(const SolverOptions& options,
                                 const std::vector<ParameterSpec>& params, Built& b, FitResult& r) {
  const GlobalBox box = global_bounds(params, b);
  const std::vector<double> xg = run_global(options.global, box, b, r);
  for (std::size_t k = 0; k < xg.size(); ++k) {
    b.x[b.free[k]] = xg[k];
  }
  r.global_cost = evaluate_cost(*b.problem);
  if (!std::isfinite(r.global_cost)) {
    if (!std::isfinite(r.initial_cost)) {
      throw std::runtime_error(
          "the cost is not finite at the starting point, nor at the point "
          "the global stage found");
    }
    for (std::size_t k = 0; k < box.x0.size(); ++k) {
      b.x[b.free[k]] = box.x0[k];
    }
    return {};
  }
  return std::isfinite(r.initial_cost) ? box.x0 : std::vector<double>{};
}

// Levenberg-Marquardt with dense QR, single-threaded and silent, at the options' tolerances.
ceres::Solver::Options polish_options(const SolverOptions& options) {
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
  return so;
}

// The Ceres polish from b.x; with `also_from` (start values of the free parameters, from
// global_stage) a second polish from there, the lower minimum kept in b.x. Sets r.final_cost and
// r.polished_from; returns the summary of the polish kept.
ceres::Solver::Summary polish(const ceres::Solver::Options& so,
                              const std::vector<double>& also_from, Built& b, FitResult& r) {
  ceres::Solver::Summary summary;
  ceres::Solve(so, b.problem.get(), &summary);
  r.final_cost = evaluate_cost(*b.problem);
  if (also_from.empty()) {
    r.polished_from = r.global_used ? "global" : "start";
    return summary;
  }
  // Polish the plain start as well and keep the better minimum: the global stage, with its
  // budget of evaluations, can end farther from the minimum than the start was.
  const std::vector<double> x_global = b.x;
  for (std::size_t k = 0; k < also_from.size(); ++k) {
    b.x[b.free[k]] = also_from[k];
  }
  ceres::Solver::Summary other;
  ceres::Solve(so, b.problem.get(), &other);
  const double cost = evaluate_cost(*b.problem);
  if (cost < r.final_cost) {
    r.final_cost = cost;
    summary = other;
    r.polished_from = "start";
  } else {
    b.x = x_global;
    r.polished_from = "global";
  }
  return summary;
}

// r.groups after the polish: with two or more groups the reweighting (Reweight, which polishes
// again and replaces `summary` and the costs), with one its sigma from the unweighted fit, with
// none (no residual block) nothing.
void residual_groups(const SolverOptions& options, const ceres::Solver::Options& so,
                     const ProblemData& d, Built& b, ceres::Solver::Summary& summary,
                     FitResult& r) {
  const int p = r.num_free;
  if (d.groups.size() >= 2) {
    std::vector<int> row_group;
    for (std::size_t k = 0; k < d.costs.size(); ++k) {
      row_group.insert(row_group.end(), static_cast<std::size_t>(d.costs[k]->num_residuals()),
                       d.cost_group[k]);
    }
    r.groups = reweight(options, so, b, d.groups, row_group, summary, r);
  } else if (!d.groups.empty()) {
    ResidualGroup g;
    g.name = d.groups[0];
    g.residuals = d.num_residuals;
    g.rss = 2.0 * r.final_cost;
    g.degrees_of_freedom = d.num_residuals - p;
    if (g.degrees_of_freedom > 0.0 && g.rss > 0.0 && std::isfinite(g.rss)) {
      g.sigma = std::sqrt(g.rss / g.degrees_of_freedom);
      g.estimated = true;
    }
    r.groups.push_back(g);
  }
}

// Ceres' verdict, the solution, the residual variance and the free parameters on a bound.
void conclude(const ceres::Solver::Summary& summary, const ProblemData& d, const Built& b,
              FitResult& r) {
  const int p = r.num_free;
  r.converged = summary.termination_type == ceres::CONVERGENCE;
  r.termination = summary.message;
  r.report = summary.BriefReport();
  r.values = b.x;
  r.residual_variance = d.num_residuals > p ? 2.0 * r.weighted_cost / (d.num_residuals - p) : kNaN;
  for (const int i : b.free) {
    const ParameterSpec& ps = d.params[i];
    r.free_names.push_back(ps.name);
    const double v = b.x[i];
    if ((ps.lower && v <= *ps.lower) || (ps.upper && v >= *ps.upper)) {
      r.at_bounds.push_back(ps.name);
    }
  }
}

// The rank check of the Jacobian of the free parameters at the solution.
struct RankCheck {
  std::vector<bool> undetermined;  // per free parameter: no standard error
  bool rank_deficient = false;
  bool ceres_covariance = true;  // J'J conditioned well enough for ceres::Covariance
  Eigen::MatrixXd jacobian;      // unscaled; empty unless it was evaluated and finite
};

// Marks in rc the parameters J does not determine: a zero column, or a component above 0.1 of a
// right singular vector of the column-scaled J whose singular value is at most tol times the
// largest. J finite; rc.ceres_covariance from the condition of the unscaled J.
void mark_undetermined(Eigen::MatrixXd J, double tol, RankCheck& rc) {
  const int p = static_cast<int>(J.cols());
  Eigen::JacobiSVD<Eigen::MatrixXd> raw(J);
  const Eigen::VectorXd& rs = raw.singularValues();
  const double ratio = rs.size() > 0 && rs(0) > 0.0 ? rs(rs.size() - 1) / rs(0) : 0.0;
  rc.ceres_covariance = ratio * ratio >= 1e-14;
  rc.jacobian = J;
  for (int j = 0; j < p; ++j) {
    const double nrm = J.col(j).norm();
    if (nrm > 0.0) {
      J.col(j) /= nrm;
    } else {
      rc.undetermined[j] = true;
      rc.rank_deficient = true;
    }
  }
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(J, Eigen::ComputeFullV);
  const Eigen::VectorXd& s = svd.singularValues();
  const double smax = s.size() > 0 ? s(0) : 0.0;
  for (int k = 0; k < s.size(); ++k) {
    if (!(s(k) > tol * smax)) {
      rc.rank_deficient = true;
      const Eigen::VectorXd v = svd.matrixV().col(k);
      for (int j = 0; j < p; ++j) {
        if (std::abs(v(j)) > 0.1) {
          rc.undetermined[j] = true;
        }
      }
    }
  }
}

// The rank check at b.x, with r.unidentifiable and r.rank_message: a Jacobian that cannot be
// evaluated or is not finite leaves every free parameter undetermined.
RankCheck check_rank(const SolverOptions& options, const ProblemData& d, Built& b,
                     const std::vector<double*>& free_blocks, FitResult& r) {
  const int p = r.num_free;
  RankCheck rc;
  rc.undetermined.assign(static_cast<std::size_t>(p), false);
  ceres::Problem::EvaluateOptions eo;
  eo.parameter_blocks = free_blocks;
  eo.num_threads = 1;
  ceres::CRSMatrix crs;
  double cost_at = 0.0;
  if (!b.problem->Evaluate(eo, &cost_at, nullptr, nullptr, &crs)) {
    r.rank_message = "the Jacobian could not be evaluated at the solution; no covariance";
    rc.rank_deficient = true;
    std::fill(rc.undetermined.begin(), rc.undetermined.end(), true);
    return rc;
  }
  const Eigen::MatrixXd J = dense(crs);
  const bool finite = J.allFinite();
  if (finite) {
    mark_undetermined(J, options.rank_tolerance, rc);
  } else {
    r.rank_message = "the Jacobian is not finite at the solution; no covariance";
  }
  if (rc.rank_deficient) {
    std::string list;
    for (int j = 0; j < p; ++j) {
      if (rc.undetermined[j]) {
        r.unidentifiable.push_back(d.params[b.free[j]].name);
        list += (list.empty() ? "" : ", ") + d.params[b.free[j]].name;
      }
    }
    r.rank_message = "the Jacobian is rank deficient: the data do not determine " + list +
                     " (hold one of them fixed or add data that separates them); their "
                     "standard errors are not reported";
  }
  if (!finite) {
    rc.rank_deficient = true;
    std::fill(rc.undetermined.begin(), rc.undetermined.end(), true);
  }
  return rc;
}

// (J'J)^+ from the column-scaled Jacobian: J_s = J D^-1 (D the column norms), V S^-2 V' over the
// singular values of J_s above tol times the largest, unscaled to D^-1 (.) D^-1 (NaN in the rows
// and columns of zero columns).
Eigen::MatrixXd scaled_svd_covariance(const Eigen::MatrixXd& jacobian, double tol) {
  const int p = static_cast<int>(jacobian.cols());
  Eigen::VectorXd d(p);
  Eigen::MatrixXd js = jacobian;
  for (int j = 0; j < p; ++j) {
    d(j) = js.col(j).norm();
    if (d(j) > 0.0) {
      js.col(j) /= d(j);
    }
  }
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(js, Eigen::ComputeFullV);
  const Eigen::VectorXd& sv = svd.singularValues();
  Eigen::VectorXd inv2 = Eigen::VectorXd::Zero(sv.size());
  for (int k = 0; k < sv.size(); ++k) {
    if (sv(k) > tol * sv(0)) {
      inv2(k) = 1.0 / (sv(k) * sv(k));
    }
  }
  Eigen::MatrixXd scaled_cov = svd.matrixV() * inv2.asDiagonal() * svd.matrixV().transpose();
  for (int a = 0; a < p; ++a) {
    for (int c = 0; c < p; ++c) {
      scaled_cov(a, c) = d(a) > 0.0 && d(c) > 0.0 ? scaled_cov(a, c) / (d(a) * d(c)) : kNaN;
    }
  }
  return scaled_cov;
}

// The unscaled covariance (J'J)^-1 of the free parameters into `out` (the entries a <= c are
// set): by ceres::Covariance (DENSE_SVD) where rc allows it and it succeeds ("ceres"), else the
// same pseudo-inverse of the column-scaled Jacobian ("scaled_svd"): the unscaled J'J is too
// ill-conditioned for Ceres with parameters of very different magnitudes. Returns the method,
// empty when neither applies.
std::string unscaled_covariance(const SolverOptions& options, Built& b,
                                const std::vector<double*>& free_blocks, const RankCheck& rc,
                                Eigen::MatrixXd& out) {
  const int p = static_cast<int>(free_blocks.size());
  ceres::Covariance::Options co;
  co.algorithm_type = ceres::DENSE_SVD;
  co.null_space_rank = rc.rank_deficient ? -1 : 0;
  co.min_reciprocal_condition_number = 1e-14;
  co.num_threads = 1;
  ceres::Covariance cov(co);
  std::vector<std::pair<const double*, const double*>> pairs;
  for (int a = 0; a < p; ++a) {
    for (int c = a; c < p; ++c) {
      pairs.emplace_back(free_blocks[a], free_blocks[c]);
    }
  }
  if (rc.ceres_covariance && cov.Compute(pairs, b.problem.get())) {
    out = Eigen::MatrixXd::Zero(p, p);
    for (int a = 0; a < p; ++a) {
      for (int c = a; c < p; ++c) {
        double v = 0.0;
        cov.GetCovarianceBlock(free_blocks[a], free_blocks[c], &v);
        out(a, c) = v;
      }
    }
    return "ceres";
  }
  if (rc.jacobian.size() > 0) {
    out = scaled_svd_covariance(rc.jacobian, options.rank_tolerance);
    return "scaled_svd";
  }
  return "";
}

// r.covariance, r.correlation and r.std_errors from the unscaled covariance times
// max(min_covariance_scale, residual_variance); NaN in the rows and columns of the parameters
// the rank check left undetermined.
void store_covariance(const SolverOptions& options, const Eigen::MatrixXd& unscaled,
                      const RankCheck& rc, const Built& b, FitResult& r) {
  const int p = r.num_free;
  const double scale = std::max(options.min_covariance_scale, r.residual_variance);
  for (int a = 0; a < p; ++a) {
    for (int c = a; c < p; ++c) {
      double v = unscaled(a, c);
      v *= scale;
      if (rc.undetermined[a] || rc.undetermined[c]) {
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
      r.correlation(a, c) = r.covariance(a, c) / std::sqrt(r.covariance(a, a) * r.covariance(c, c));
    }
  }
}

// The covariance of the free parameters, scaled by the residual variance, with their standard
// errors and correlations (NaN, nullopt where not determined); none when no parameter is
// determined or the residual variance is not finite.
void estimate_covariance(const SolverOptions& options, Built& b,
                         const std::vector<double*>& free_blocks, const RankCheck& rc,
                         FitResult& r) {
  const int p = r.num_free;
  r.std_errors.assign(r.names.size(), std::nullopt);
  r.covariance = Eigen::MatrixXd::Constant(p, p, kNaN);
  r.correlation = Eigen::MatrixXd::Constant(p, p, kNaN);
  const bool all_undetermined =
      std::all_of(rc.undetermined.begin(), rc.undetermined.end(), [](bool u) { return u; });
  if (all_undetermined || !std::isfinite(r.residual_variance)) {
    return;
  }
  Eigen::MatrixXd unscaled;
  r.covariance_method = unscaled_covariance(options, b, free_blocks, rc, unscaled);
  if (!r.covariance_method.empty()) {
    store_covariance(options, unscaled, rc, b, r);
  } else if (r.rank_message.empty()) {
    r.rank_message = "the covariance could not be computed (ill-conditioned Jacobian)";
  }
}

}  // namespace

// The stages of the fit, each above with its contract: the problem, the global stage, the polish,
// the residual groups, the rank check and the covariance.
FitResult LeastSquaresProblem::solve(const SolverOptions& options) const {
  std::string error;
  if (!options.is_valid(&error)) {
    throw std::invalid_argument("solver options: " + error);
  }
  const ProblemData d{params_, costs_, cost_group_, groups_, num_residuals_};
  Built b = start_point(params_);
  const int p = static_cast<int>(b.free.size());
  if (p == 0) {
    throw std::invalid_argument("no free parameters to fit");
  }
  if (num_residuals_ < p) {
    throw std::runtime_error("too few data: " + std::to_string(num_residuals_) + " residuals for " +
                             std::to_string(p) + " free parameters");
  }
  add_costs(options, d, b);
  set_bounds(params_, b);
  FitResult r = start_result(options, d, b);
  // Global stage: NLopt over the free parameters within their bounds.
  std::vector<double> also_from;
  if (options.global.enabled) {
    also_from = global_stage(options, params_, b, r);
  }
  const ceres::Solver::Options so = polish_options(options);
  ceres::Solver::Summary summary = polish(so, also_from, b, r);
  r.weighted_cost = r.final_cost;
  residual_groups(options, so, d, b, summary, r);
  conclude(summary, d, b, r);
  const std::vector<double*> free_blocks = free_parameter_blocks(b);
  const RankCheck rank = check_rank(options, d, b, free_blocks, r);
  estimate_covariance(options, b, free_blocks, rank, r);
  return r;
}

}  // namespace demcal::calibration
