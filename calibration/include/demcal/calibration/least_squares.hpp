#pragma once
// The one least-squares engine of calibration: named scalar parameters (each a Ceres parameter
// block of size 1, so fixed flags and bounds map one to one onto Ceres), residual blocks given as
// Ceres cost functions over all parameters in order, an optional NLopt global search for the
// starting point, a Ceres polish (Levenberg-Marquardt), and the covariance of the estimate with a
// rank check that names the parameters the data cannot determine. The NIST StRD tests, the
// isotropic block and the anisotropy block all go through it. Method: docs/calibration.md.
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <ceres/cost_function.h>
#include <Eigen/Core>

namespace demcal::calibration {

// One scalar parameter of a least-squares problem.
struct ParameterSpec {
  std::string name;
  double value = 0.0;  // starting value (held there when fixed)
  bool fixed = false;
  std::optional<double> lower;  // inclusive bounds
  std::optional<double> upper;
};

// Robust loss applied to every residual: rho(r^2) with scale c (docs/calibration.md).
enum class LossKind { kNone, kHuber, kCauchy };
// "none", "huber", "cauchy".
std::string_view loss_name(LossKind kind);
std::optional<LossKind> parse_loss(std::string_view name);

// The derivative-free global search that finds the starting point of the Ceres polish.
enum class GlobalAlgorithm { kCrs2, kMlsl };
// "crs2" (NLopt GN_CRS2_LM, controlled random search with local mutation), "mlsl" (NLopt
// G_MLSL_LDS: multi-start from a low-discrepancy sequence, each start polished by LN_BOBYQA).
std::string_view global_algorithm_name(GlobalAlgorithm a);
std::optional<GlobalAlgorithm> parse_global_algorithm(std::string_view name);

struct GlobalOptions {
  bool enabled = false;
  GlobalAlgorithm algorithm = GlobalAlgorithm::kCrs2;
  int max_evaluations = 4000;  // objective evaluations of the global stage
  unsigned long seed = 1;      // NLopt's random seed (set before every global stage)

  bool is_valid(std::string* error) const;
};

struct SolverOptions {
  LossKind loss = LossKind::kNone;
  double loss_scale = 1.0;  // c of the robust loss, in the units of the (weighted) residuals
  int max_iterations = 500;
  double function_tolerance = 1e-14;
  double gradient_tolerance = 1e-14;
  double parameter_tolerance = 1e-12;
  GlobalOptions global;
  // The column-scaled Jacobian is rank deficient when its smallest singular value is below
  // rank_tolerance times its largest.
  double rank_tolerance = 1e-8;
  // Residual groups (two or more): the reweighting stops when every group's sigma changes by
  // less than reweighting_tolerance (relative) from one polish to the next, or after
  // max_reweightings polishes (FitResult::reweighting_converged false).
  double reweighting_tolerance = 1e-3;
  int max_reweightings = 20;
  // The covariance is (J'J)^-1 times max(min_covariance_scale, residual_variance). 0: the
  // residual variance, the scale of residuals in arbitrary units. 1 for residuals already divided
  // by their standard errors: a scatter above those errors widens the covariance, a residual
  // variance below 1 (chance, with few residuals) does not narrow it.
  double min_covariance_scale = 0.0;

  bool is_valid(std::string* error) const;
};

// One group of residuals with its own variance (LeastSquaresProblem::add_residual_block).
struct ResidualGroup {
  std::string name;
  int residuals = 0;
  // At the solution, from the unweighted residuals r (as the cost functions return them):
  // rss = sum rho(r^2), degrees_of_freedom = residuals - sum of the hat-matrix diagonal over the
  // group's rows, sigma = sqrt(rss / degrees_of_freedom) in the units of r. With one group
  // degrees_of_freedom = num_residuals - num_free and sigma^2 = residual_variance.
  double rss = 0.0;
  double degrees_of_freedom = 0.0;
  double sigma = std::numeric_limits<double>::quiet_NaN();
  // false (sigma NaN) when the group has no degrees of freedom or a zero RSS: its residuals keep
  // weight 1 (docs/calibration.md, "Uncertainties").
  bool estimated = false;
  // The factor of the group's residuals and Jacobian rows in the last polish and the covariance:
  // 1 / sigma of the estimate before that polish (within reweighting_tolerance of 1 / sigma when
  // the reweighting converged); 1 with one group or without an estimate.
  double weight = 1.0;
};

struct FitResult {
  std::vector<std::string> names;  // all parameters, in order
  std::vector<double> values;
  std::vector<bool> fixed;
  // Standard errors (sqrt of the diagonal of the covariance scaled by the residual variance);
  // nullopt for fixed parameters and for those the data do not determine.
  std::vector<std::optional<double>> std_errors;
  std::vector<std::string> free_names;  // the free parameters, in order (rows of correlation)
  Eigen::MatrixXd correlation;          // correlation matrix of the free parameters (NaN where
                                        // a parameter is not determined)
  Eigen::MatrixXd covariance;           // covariance of the free parameters (same rows)

  // Costs 1/2 sum rho(r^2) of the unweighted residuals r (as the cost functions return them),
  // whatever the group weights.
  double initial_cost = 0.0;  // at the starting point
  bool global_used = false;
  double global_cost = 0.0;  // at the point the global stage returned (if used)
  int global_evaluations = 0;
  std::string global_status;  // NLopt's result code, in words
  double final_cost = 0.0;    // at the solution
  // With two or more groups, 1/2 sum rho((r / sigma_g)^2) at the solution, the objective of the
  // last polish (sigma_g the weights it ran with); with one group, final_cost.
  double weighted_cost = 0.0;
  // Where the kept polish started: "start", or "global" (with the global stage on, Ceres
  // polishes both the start and the global result and keeps the lower minimum).
  std::string polished_from;
  // "ceres" (ceres::Covariance, DENSE_SVD) or "scaled_svd" (the same pseudo-inverse of the
  // column-scaled Jacobian, used when the unscaled J'J is too ill-conditioned for Ceres).
  std::string covariance_method;
  int num_residuals = 0;
  int num_free = 0;
  // 2 weighted_cost / (num_residuals - num_free) (about 1 with two or more groups, whose
  // residuals are then weighted to unit variance); the covariance is (J'J)^-1 times
  // max(SolverOptions::min_covariance_scale, residual_variance).
  double residual_variance = 0.0;
  // One entry per group, in the order of their first residual block.
  std::vector<ResidualGroup> groups;
  int reweighting_iterations = 0;     // polishes after the first one (0 with one group)
  bool reweighting_converged = true;  // false: max_reweightings reached first
  bool converged = false;
  std::string termination;  // Ceres' termination message
  std::string report;       // Ceres' BriefReport()

  // Rank check of the Jacobian at the solution: the parameters spanning its (numerical) null
  // space, and a sentence naming them. Empty when the Jacobian has full column rank.
  std::vector<std::string> unidentifiable;
  std::string rank_message;
  std::vector<std::string> at_bounds;  // free parameters that ended on a bound

  // Index of a parameter by name, or -1.
  int index(std::string_view name) const;
  double value(std::string_view name) const;
};

class LeastSquaresProblem {
 public:
  // Throws std::invalid_argument for an empty or duplicate name, a non-finite value, crossed
  // bounds or a value outside its bounds.
  explicit LeastSquaresProblem(std::vector<ParameterSpec> parameters);
  ~LeastSquaresProblem();
  LeastSquaresProblem(const LeastSquaresProblem&) = delete;
  LeastSquaresProblem& operator=(const LeastSquaresProblem&) = delete;

  const std::vector<ParameterSpec>& parameters() const { return params_; }

  // Adds a residual block and takes ownership of the cost function, whose parameter blocks must
  // be the problem's parameters, in order, each of size 1 (throws std::invalid_argument
  // otherwise). `group` names the residual group the block belongs to (docs/calibration.md,
  // "Uncertainties"): with one group (the default) the fit is ordinary least squares; with two or
  // more, Solve estimates each group's variance from its own residuals and reweights.
  void add_residual_block(ceres::CostFunction* cost, const std::string& group = "");
  int num_residuals() const { return num_residuals_; }

  // Global stage (if enabled), Ceres polish, the per-group reweighting (two or more groups),
  // covariance. Throws std::invalid_argument for invalid
  // options (or a global stage over a free parameter without both bounds) and
  // std::runtime_error when there are fewer residuals than free parameters or the cost is not
  // finite at the start.
  FitResult solve(const SolverOptions& options) const;

 private:
  std::vector<ParameterSpec> params_;
  std::vector<std::unique_ptr<ceres::CostFunction>> costs_;
  std::vector<int> cost_group_;      // group index of each cost
  std::vector<std::string> groups_;  // group names, in order of first use
  int num_residuals_ = 0;
};

}  // namespace demcal::calibration
