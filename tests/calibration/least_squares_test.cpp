// The least-squares engine: NIST StRD Misra1a (certified values), the NLopt global start on a
// problem where Levenberg-Marquardt alone stops in a local minimum, and the rank check.
#include <cmath>
#include <vector>

#include <ceres/autodiff_cost_function.h>
#include <gtest/gtest.h>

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

dcal::FitResult SolveMisra(double b1, double b2, const dcal::SolverOptions& o,
                           std::optional<double> lo1 = {}, std::optional<double> hi1 = {},
                           std::optional<double> lo2 = {}, std::optional<double> hi2 = {}) {
  dcal::LeastSquaresProblem p({{"b1", b1, false, lo1, hi1}, {"b2", b2, false, lo2, hi2}});
  for (int i = 0; i < 14; ++i) {
    p.AddResidualBlock(
        new ceres::AutoDiffCostFunction<Misra1a, 1, 1, 1>(new Misra1a{kMisraX[i], kMisraY[i]}));
  }
  return p.Solve(o);
}

void ExpectCertified(const dcal::FitResult& r) {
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

dcal::FitResult SolveSine(bool global) {
  dcal::LeastSquaresProblem p({{"a", 1.0, false, 0.0, 5.0}, {"w", 0.8, false, 0.1, 10.0}});
  for (int i = 0; i < 120; ++i) {
    const double x = 10.0 * i / 119.0;
    p.AddResidualBlock(
        new ceres::AutoDiffCostFunction<Sine, 1, 1, 1>(new Sine{x, 1.5 * std::sin(3.7 * x)}));
  }
  dcal::SolverOptions o;
  o.global.enabled = global;
  o.global.max_evaluations = 3000;
  return p.Solve(o);
}

struct Sum {
  double x, y;
  template <typename T>
  bool operator()(const T* a, const T* b, const T* c, T* r) const {
    r[0] = (a[0] + b[0]) * T(x) + c[0] - T(y);
    return true;
  }
};

}  // namespace

TEST(NistMisra1a, Start1ReachesCertifiedValues) {
  ExpectCertified(SolveMisra(500.0, 1e-4, dcal::SolverOptions{}));
}

TEST(NistMisra1a, Start2ReachesCertifiedValues) {
  ExpectCertified(SolveMisra(250.0, 5e-4, dcal::SolverOptions{}));
}

TEST(NistMisra1a, GlobalStartThenPolishReachesCertifiedValues) {
  dcal::SolverOptions o;
  o.global.enabled = true;
  const auto r = SolveMisra(500.0, 1e-4, o, 1.0, 1000.0, 1e-6, 1e-2);
  EXPECT_TRUE(r.global_used);
  EXPECT_LE(r.final_cost, r.global_cost);
  ExpectCertified(r);
}

TEST(GlobalStart, ReachesGlobalMinimumWherePlainCeresStopsInALocalOne) {
  const auto plain = SolveSine(false);
  // Levenberg-Marquardt from w = 0.8 stays in a local minimum far from w = 3.7.
  EXPECT_GT(std::abs(plain.value("w") - 3.7), 0.5);
  EXPECT_GT(plain.final_cost, 10.0);
  const auto global = SolveSine(true);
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
    (void)SolveMisra(500.0, 1e-4, o, 1.0, 1000.0);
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
    p.AddResidualBlock(new ceres::AutoDiffCostFunction<Sum, 1, 1, 1, 1>(
        new Sum{x, 2.0 * x + 1.0 + 0.01 * ((i % 3) - 1)}));
  }
  const auto r = p.Solve(dcal::SolverOptions{});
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
  p.AddResidualBlock(new ceres::AutoDiffCostFunction<Misra1a, 1, 1, 1>(new Misra1a{1.0, 1.0}));
  EXPECT_THROW((void)p.Solve(dcal::SolverOptions{}), std::runtime_error);  // 1 residual, 2 free
  dcal::SolverOptions bad;
  bad.loss_scale = -1.0;
  EXPECT_THROW((void)p.Solve(bad), std::invalid_argument);
}
