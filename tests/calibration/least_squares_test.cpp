// The least-squares engine: NIST StRD Misra1a (certified values), the residual groups with their
// own variances, the NLopt global start on a problem where Levenberg-Marquardt alone stops in a
// local minimum, and the rank check.
#include <cmath>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include <ceres/autodiff_cost_function.h>
#include <gtest/gtest.h>
#include <Eigen/Dense>

#include "demcal/calibration/least_squares.hpp"

namespace dcal = demcal::calibration;

namespace {

// NIST StRD, Misra1a (average difficulty): y = b1 (1 - exp(-b2 x)), 14 observations.
// https://www.itl.nist.gov/div898/strd/nls/data/misra1a.shtml
constexpr double kMisraX[14] = {77.6,  114.9, 141.1, 190.8, 239.9, 289.0, 332.8,
                                378.4, 434.8, 477.3, 536.8, 593.1, 689.1, 760.0};
constexpr double kMisraY[14] = {10.07, 14.73, 17.94, 23.93, 29.61, 35.18, 40.02,
                                44.82, 50.76, 55.05, 61.01, 66.40, 75.47, 81.78};
// Certified values.
constexpr double kB1 = 2.3894212918E+02;
constexpr double kB2 = 5.5015643181E-04;
constexpr double kSdB1 = 2.7070075241E+00;
constexpr double kSdB2 = 7.2668688436E-06;
constexpr double kRss = 1.2455138894E-01;

struct Misra1a {
  double x, y;
  template <typename T>
  bool operator()(const T* b1, const T* b2, T* r) const {
    using std::exp;
    r[0] = T(y) - b1[0] * (T(1.0) - exp(-b2[0] * T(x)));
    return true;
  }
};

dcal::FitResult solve_misra(double b1, double b2, const dcal::SolverOptions& o,
                            std::optional<double> lo1 = {}, std::optional<double> hi1 = {},
                            std::optional<double> lo2 = {}, std::optional<double> hi2 = {},
                            const std::optional<std::string>& group = {}) {
  dcal::LeastSquaresProblem p({{"b1", b1, false, lo1, hi1}, {"b2", b2, false, lo2, hi2}});
  for (int i = 0; i < 14; ++i) {
    auto* cost =
        new ceres::AutoDiffCostFunction<Misra1a, 1, 1, 1>(new Misra1a{kMisraX[i], kMisraY[i]});
    if (group) {
      p.add_residual_block(cost, *group);
    } else {
      p.add_residual_block(cost);
    }
  }
  return p.solve(o);
}

void expect_certified(const dcal::FitResult& r) {
  ASSERT_TRUE(r.converged) << r.report;
  EXPECT_NEAR(r.value("b1") / kB1, 1.0, 1e-7);
  EXPECT_NEAR(r.value("b2") / kB2, 1.0, 1e-7);
  EXPECT_NEAR(2.0 * r.final_cost / kRss, 1.0, 1e-8);
  ASSERT_TRUE(r.std_errors[0] && r.std_errors[1]);
  EXPECT_NEAR(*r.std_errors[0] / kSdB1, 1.0, 1e-5);
  EXPECT_NEAR(*r.std_errors[1] / kSdB2, 1.0, 1e-5);
  EXPECT_TRUE(r.unidentifiable.empty());
  EXPECT_NEAR(r.correlation(0, 0), 1.0, 1e-12);
  EXPECT_NEAR(r.correlation(0, 1), r.correlation(1, 0), 1e-12);
  EXPECT_LT(r.correlation(0, 1), -0.9);  // b1 and b2 trade off along the data
}

struct Sine {
  double x, y;
  template <typename T>
  bool operator()(const T* a, const T* w, T* r) const {
    using std::sin;
    r[0] = a[0] * sin(w[0] * T(x)) - T(y);
    return true;
  }
};

dcal::FitResult solve_sine(bool global) {
  dcal::LeastSquaresProblem p({{"a", 1.0, false, 0.0, 5.0}, {"w", 0.8, false, 0.1, 10.0}});
  for (int i = 0; i < 120; ++i) {
    const double x = 10.0 * i / 119.0;
    p.add_residual_block(
        new ceres::AutoDiffCostFunction<Sine, 1, 1, 1>(new Sine{x, 1.5 * std::sin(3.7 * x)}));
  }
  dcal::SolverOptions o;
  o.global.enabled = global;
  o.global.max_evaluations = 3000;
  return p.solve(o);
}

struct Sum {
  double x, y;
  template <typename T>
  bool operator()(const T* a, const T* b, const T* c, T* r) const {
    r[0] = (a[0] + b[0]) * T(x) + c[0] - T(y);
    return true;
  }
};

// A straight line a + b x, and a residual on one parameter alone.
struct Line {
  double x, y;
  template <typename T>
  bool operator()(const T* a, const T* b, T* r) const {
    r[0] = a[0] + b[0] * T(x) - T(y);
    return true;
  }
};

struct Only {
  int which;  // 0: a, 1: b
  double y;
  template <typename T>
  bool operator()(const T* a, const T* b, T* r) const {
    r[0] = (which == 0 ? a[0] : b[0]) - T(y);
    return true;
  }
};

struct LineGroup {
  const char* name;
  int n;
  double sd;
};

// Two groups on the line a = 1, b = 2 with x in [0, 1] and Gaussian noise of their own sd.
dcal::LeastSquaresProblem* line_problem(const std::vector<LineGroup>& groups, bool one_group,
                                        std::vector<std::vector<double>>* xs = nullptr,
                                        std::vector<std::vector<double>>* ys = nullptr) {
  auto* p = new dcal::LeastSquaresProblem({{"a", 0.0, false, {}, {}}, {"b", 0.0, false, {}, {}}});
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 1.0);
  for (const auto& g : groups) {
    std::vector<double> gx, gy;
    for (int i = 0; i < g.n; ++i) {
      const double x = (i + 0.5) / g.n;
      const double y = 1.0 + 2.0 * x + g.sd * noise(rng);
      p->add_residual_block(new ceres::AutoDiffCostFunction<Line, 1, 1, 1>(new Line{x, y}),
                            one_group ? "" : g.name);
      gx.push_back(x);
      gy.push_back(y);
    }
    if (xs != nullptr) {
      xs->push_back(gx);
      ys->push_back(gy);
    }
  }
  return p;
}

}  // namespace

// One named group is the plain fit: the same numbers, bit for bit.
TEST(ResidualGroups, OneNamedGroupIsThePlainFit) {
  const dcal::FitResult plain = solve_misra(500.0, 1e-4, dcal::SolverOptions{});
  const dcal::FitResult named =
      solve_misra(500.0, 1e-4, dcal::SolverOptions{}, {}, {}, {}, {}, std::string("y"));
  EXPECT_EQ(plain.values, named.values);
  EXPECT_EQ(plain.std_errors, named.std_errors);
  EXPECT_EQ(plain.final_cost, named.final_cost);
  EXPECT_EQ(plain.residual_variance, named.residual_variance);
  EXPECT_TRUE(plain.covariance == named.covariance);
  expect_certified(named);
  ASSERT_EQ(named.groups.size(), 1U);
  EXPECT_EQ(named.groups[0].name, "y");
  EXPECT_EQ(named.groups[0].residuals, 14);
  EXPECT_EQ(named.groups[0].degrees_of_freedom, 12.0);
  EXPECT_EQ(named.groups[0].weight, 1.0);
  EXPECT_NEAR(named.groups[0].sigma * named.groups[0].sigma / named.residual_variance, 1.0, 1e-14);
  EXPECT_NEAR(named.groups[0].sigma, std::sqrt(kRss / 12.0), 1e-8);
  EXPECT_EQ(named.reweighting_iterations, 0);
}

// Two groups of known, different noise: each sigma is its RSS over its degrees of freedom
// (leverage-corrected, recomputed here from the analytic Jacobian), the values are the weighted
// least-squares solution with the reported weights, and the errors are those of the weighted
// problem, near the ones the true sigmas give, far below the pooled fit's.
TEST(ResidualGroups, TwoGroupsOfDifferentNoiseGiveBackEachSigma) {
  const std::vector<LineGroup> groups = {{"fine", 100, 0.01}, {"coarse", 40, 0.5}};
  std::vector<std::vector<double>> xs, ys;
  std::unique_ptr<dcal::LeastSquaresProblem> p(line_problem(groups, false, &xs, &ys));
  const dcal::FitResult r = p->solve(dcal::SolverOptions{});
  ASSERT_TRUE(r.converged) << r.report;
  EXPECT_TRUE(r.reweighting_converged);
  EXPECT_GE(r.reweighting_iterations, 1);
  ASSERT_EQ(r.groups.size(), 2U);
  // The weighted normal equations with the reported weights, solved here.
  Eigen::MatrixXd J(140, 2);
  Eigen::VectorXd y(140);
  Eigen::Index row = 0;
  for (std::size_t g = 0; g < 2; ++g) {
    const double w = r.groups[g].weight;
    EXPECT_NEAR(r.groups[g].sigma * w, 1.0, 1e-3) << groups[g].name;
    for (std::size_t i = 0; i < xs[g].size(); ++i, ++row) {
      J(row, 0) = w;
      J(row, 1) = w * xs[g][i];
      y(row) = w * ys[g][i];
    }
  }
  const Eigen::MatrixXd inv = (J.transpose() * J).inverse();
  const Eigen::Vector2d beta = inv * J.transpose() * y;
  EXPECT_NEAR(r.value("a"), beta(0), 1e-9);
  EXPECT_NEAR(r.value("b"), beta(1), 1e-9);
  const Eigen::VectorXd res = J * beta - y;
  const double s2 = res.squaredNorm() / 138.0;
  EXPECT_NEAR(r.residual_variance, s2, 1e-9);
  EXPECT_NEAR(*r.std_errors[0], std::sqrt(s2 * inv(0, 0)), 1e-9 * std::sqrt(inv(0, 0)));
  EXPECT_NEAR(*r.std_errors[1], std::sqrt(s2 * inv(1, 1)), 1e-9 * std::sqrt(inv(1, 1)));
  const Eigen::MatrixXd H = J * inv * J.transpose();
  row = 0;
  double dof = 0.0;
  for (std::size_t g = 0; g < 2; ++g) {
    const auto n = static_cast<Eigen::Index>(xs[g].size());
    const double w = r.groups[g].weight;
    const double rss = res.segment(row, n).squaredNorm() / (w * w);
    const double h = H.diagonal().segment(row, n).sum();
    row += n;
    EXPECT_EQ(r.groups[g].name, groups[g].name);
    EXPECT_EQ(r.groups[g].residuals, groups[g].n);
    EXPECT_TRUE(r.groups[g].estimated);
    EXPECT_NEAR(r.groups[g].rss, rss, 1e-9 * rss);
    EXPECT_NEAR(r.groups[g].degrees_of_freedom, static_cast<double>(n) - h, 1e-9);
    EXPECT_NEAR(r.groups[g].sigma, std::sqrt(rss / (static_cast<double>(n) - h)),
                1e-9 * r.groups[g].sigma);
    // The noise comes back to within its sampling error (about 10 % with 40 residuals).
    EXPECT_NEAR(r.groups[g].sigma / groups[g].sd, 1.0, 0.25) << groups[g].name;
    dof += r.groups[g].degrees_of_freedom;
  }
  EXPECT_NEAR(dof, 138.0, 1e-9);  // N - p
  // The error of b with the true sigmas (known-variance weighted least squares).
  double sw = 0.0, swx = 0.0, swxx = 0.0;
  for (std::size_t g = 0; g < 2; ++g) {
    for (const double x : xs[g]) {
      const double w = 1.0 / (groups[g].sd * groups[g].sd);
      sw += w;
      swx += w * x;
      swxx += w * x * x;
    }
  }
  const double se_b_true = std::sqrt(sw / (sw * swxx - swx * swx));
  EXPECT_NEAR(*r.std_errors[1] / se_b_true, 1.0, 0.2);
  std::unique_ptr<dcal::LeastSquaresProblem> pooled(line_problem(groups, true));
  const dcal::FitResult rp = pooled->solve(dcal::SolverOptions{});
  EXPECT_GT(*rp.std_errors[1], 5.0 * se_b_true);  // the coarse group's scatter, pooled
}

// With a robust loss, its scale c stays in the units of the unweighted residuals: the weighted
// problem minimises sum_g w_g^2 sum_i rho_c(r_i^2) (Huber: w^2 rho_c(s / w^2) = rho_{w c}(s)),
// whose gradient, by central differences here, vanishes at the solution. c = 0.1 is 10 sigma of
// the fine group (Huber quadratic there) and 0.2 sigma of the coarse one (linear there).
TEST(ResidualGroups, ARobustLossKeepsTheScaleOfTheUnweightedResiduals) {
  const std::vector<LineGroup> groups = {{"fine", 100, 0.01}, {"coarse", 40, 0.5}};
  std::vector<std::vector<double>> xs, ys;
  std::unique_ptr<dcal::LeastSquaresProblem> p(line_problem(groups, false, &xs, &ys));
  dcal::SolverOptions o;
  o.loss = dcal::LossKind::kHuber;
  o.loss_scale = 0.1;
  const dcal::FitResult r = p->solve(o);
  ASSERT_TRUE(r.converged) << r.report;
  ASSERT_EQ(r.groups.size(), 2U);
  const double c = o.loss_scale;
  auto huber = [c](double s) { return s <= c * c ? s : 2.0 * c * std::sqrt(s) - c * c; };
  auto objective = [&](double a, double b, bool weighted) {
    double f = 0.0;
    for (std::size_t g = 0; g < 2; ++g) {
      const double w2 = weighted ? r.groups[g].weight * r.groups[g].weight : 1.0;
      for (std::size_t i = 0; i < xs[g].size(); ++i) {
        const double res = a + b * xs[g][i] - ys[g][i];
        f += w2 * huber(res * res);
      }
    }
    return f;
  };
  auto gradient = [&](double a, double b) {
    const double h = 1e-7;
    return std::hypot((objective(a + h, b, true) - objective(a - h, b, true)) / (2 * h),
                      (objective(a, b + h, true) - objective(a, b - h, true)) / (2 * h));
  };
  const double a = r.value("a"), b = r.value("b");
  ASSERT_TRUE(r.std_errors[0].has_value());
  EXPECT_LT(gradient(a, b), 1e-4 * gradient(a + 10.0 * *r.std_errors[0], b));
  // The costs and each group's RSS use rho_c of the unweighted residuals.
  EXPECT_NEAR(r.final_cost, 0.5 * objective(a, b, false), 1e-9 * r.final_cost);
  for (std::size_t g = 0; g < 2; ++g) {
    double rss = 0.0;
    for (std::size_t i = 0; i < xs[g].size(); ++i) {
      const double res = a + b * xs[g][i] - ys[g][i];
      rss += huber(res * res);
    }
    EXPECT_NEAR(r.groups[g].rss, rss, 1e-9 * rss) << groups[g].name;
  }
}

// A group whose parameters fit it exactly (one residual, the only one on b) has no degrees of
// freedom: no sigma, weight 1; the other group is still reweighted.
TEST(ResidualGroups, AGroupWithoutDegreesOfFreedomKeepsWeightOne) {
  dcal::LeastSquaresProblem p({{"a", 0.0, false, {}, {}}, {"b", 0.0, false, {}, {}}});
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0.0, 0.1);
  double sum = 0.0, sq = 0.0;
  std::vector<double> ya;
  for (int i = 0; i < 30; ++i) {
    ya.push_back(1.0 + noise(rng));
    sum += ya.back();
    p.add_residual_block(new ceres::AutoDiffCostFunction<Only, 1, 1, 1>(new Only{0, ya.back()}),
                         "many");
  }
  p.add_residual_block(new ceres::AutoDiffCostFunction<Only, 1, 1, 1>(new Only{1, 2.0}), "one");
  const dcal::FitResult r = p.solve(dcal::SolverOptions{});
  ASSERT_EQ(r.groups.size(), 2U);
  EXPECT_TRUE(r.reweighting_converged);
  const double mean = sum / 30.0;
  for (const double v : ya) {
    sq += (v - mean) * (v - mean);
  }
  EXPECT_NEAR(r.value("a"), mean, 1e-7);  // to Ceres' function tolerance
  EXPECT_NEAR(r.value("b"), 2.0, 1e-7);
  EXPECT_TRUE(r.groups[0].estimated);
  EXPECT_NEAR(r.groups[0].degrees_of_freedom, 29.0, 1e-9);
  EXPECT_NEAR(r.groups[0].sigma, std::sqrt(sq / 29.0), 1e-9);
  EXPECT_FALSE(r.groups[1].estimated);
  EXPECT_TRUE(std::isnan(r.groups[1].sigma));
  EXPECT_EQ(r.groups[1].weight, 1.0);
  EXPECT_NEAR(r.groups[1].degrees_of_freedom, 0.0, 1e-9);
  // The standard error of a: the sample standard deviation over sqrt(n).
  EXPECT_NEAR(*r.std_errors[0], std::sqrt(sq / 29.0 / 30.0), 1e-9);
}

TEST(NistMisra1a, Start1ReachesCertifiedValues) {
  expect_certified(solve_misra(500.0, 1e-4, dcal::SolverOptions{}));
}

TEST(NistMisra1a, Start2ReachesCertifiedValues) {
  expect_certified(solve_misra(250.0, 5e-4, dcal::SolverOptions{}));
}

TEST(NistMisra1a, GlobalStartThenPolishReachesCertifiedValues) {
  dcal::SolverOptions o;
  o.global.enabled = true;
  const auto r = solve_misra(500.0, 1e-4, o, 1.0, 1000.0, 1e-6, 1e-2);
  EXPECT_TRUE(r.global_used);
  EXPECT_LE(r.final_cost, r.global_cost);
  expect_certified(r);
}

TEST(GlobalStart, ReachesGlobalMinimumWherePlainCeresStopsInALocalOne) {
  const auto plain = solve_sine(false);
  // Levenberg-Marquardt from w = 0.8 stays in a local minimum far from w = 3.7.
  EXPECT_GT(std::abs(plain.value("w") - 3.7), 0.5);
  EXPECT_GT(plain.final_cost, 10.0);
  const auto global = solve_sine(true);
  EXPECT_TRUE(global.global_used);
  EXPECT_NEAR(global.value("w"), 3.7, 1e-8);
  EXPECT_NEAR(global.value("a"), 1.5, 1e-8);
  EXPECT_LT(global.final_cost, 1e-12);
  EXPECT_LT(global.global_cost, plain.final_cost);
  EXPECT_GT(global.global_evaluations, 0);
}

TEST(GlobalStart, NeedsBothBounds) {
  dcal::SolverOptions o;
  o.global.enabled = true;
  try {
    (void)solve_misra(500.0, 1e-4, o, 1.0, 1000.0);
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("'b2'"), std::string::npos) << e.what();
  }
}

TEST(RankCheck, NamesTheParametersTheDataCannotSeparate) {
  dcal::LeastSquaresProblem p(
      {{"a", 1.0, false, {}, {}}, {"b", 0.5, false, {}, {}}, {"c", 0.0, false, {}, {}}});
  for (int i = 0; i < 10; ++i) {
    const double x = i;
    p.add_residual_block(new ceres::AutoDiffCostFunction<Sum, 1, 1, 1, 1>(
        new Sum{x, 2.0 * x + 1.0 + 0.01 * ((i % 3) - 1)}));
  }
  const auto r = p.solve(dcal::SolverOptions{});
  EXPECT_EQ(r.unidentifiable, (std::vector<std::string>{"a", "b"}));
  EXPECT_NE(r.rank_message.find("a, b"), std::string::npos) << r.rank_message;
  EXPECT_FALSE(r.std_errors[0].has_value());
  EXPECT_FALSE(r.std_errors[1].has_value());
  ASSERT_TRUE(r.std_errors[2].has_value());  // c is still determined
  EXPECT_GT(*r.std_errors[2], 0.0);
  EXPECT_NEAR(r.value("a") + r.value("b"), 2.0, 1e-2);
}

TEST(LeastSquares, RejectsBadSetUps) {
  EXPECT_THROW(dcal::LeastSquaresProblem({{"a", 1.0, false, 2.0, 3.0}}), std::invalid_argument);
  EXPECT_THROW(dcal::LeastSquaresProblem({{"a", 1.0, false, {}, {}}, {"a", 2.0, false, {}, {}}}),
               std::invalid_argument);
  dcal::LeastSquaresProblem p({{"b1", 1.0, false, {}, {}}, {"b2", 1e-3, false, {}, {}}});
  p.add_residual_block(new ceres::AutoDiffCostFunction<Misra1a, 1, 1, 1>(new Misra1a{1.0, 1.0}));
  EXPECT_THROW((void)p.solve(dcal::SolverOptions{}), std::runtime_error);  // 1 residual, 2 free
  dcal::SolverOptions bad;
  bad.loss_scale = -1.0;
  EXPECT_THROW((void)p.solve(bad), std::invalid_argument);
  for (const double tol : {0.0, 1.0}) {
    dcal::SolverOptions o;
    o.reweighting_tolerance = tol;
    EXPECT_THROW((void)p.solve(o), std::invalid_argument) << tol;
  }
  dcal::SolverOptions few;
  few.max_reweightings = 0;
  EXPECT_THROW((void)p.solve(few), std::invalid_argument);
  dcal::SolverOptions neg;
  neg.min_covariance_scale = -1.0;
  EXPECT_THROW((void)p.solve(neg), std::invalid_argument);
}
