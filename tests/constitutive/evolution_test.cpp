// The saturation law of the stress ratio and the fabric: numerical integration (RK4, written
// here) against the closed form, exactness of composed steps, reversal and symmetry.
#include <cmath>

#include <gtest/gtest.h>

#include "demcal/constitutive/laws.hpp"
#include "rk4.hpp"

namespace dc = demcal::constitutive;

namespace {}  // namespace

TEST(Evolution, ClosedFormMatchesIndependentValues) {
  // Python: ym - (ym - y0)*math.exp(-b*e)
  EXPECT_DOUBLE_EQ(dc::saturation_closed_form(0.1, 0.0, 15.0, 0.25), 0.19421745996289255);
  EXPECT_DOUBLE_EQ(dc::saturation_closed_form(0.3, 0.05, 8.0, 0.3), 0.2773205116776469);
  EXPECT_DOUBLE_EQ(dc::saturation_closed_form(0.05, -0.2, 20.0, 0.25), 0.08445425147285093);
}

TEST(Evolution, Rk4MatchesClosedForm) {
  for (const double beta : {2.0, 15.0, 40.0}) {
    for (const double y0 : {-0.2, 0.0, 0.1}) {
      const double y_max = 0.25;
      const auto g = [&](double, double y) { return dc::saturation_rate(y, beta, y_max); };
      for (const double e : {0.01, 0.1, 0.5}) {
        EXPECT_NEAR(rk4(g, y0, e, 2000), dc::saturation_closed_form(e, y0, beta, y_max), 1e-12)
            << "beta " << beta << " y0 " << y0 << " e " << e;
      }
    }
  }
}

TEST(Evolution, RateIsDerivativeOfClosedForm) {
  const double beta = 12.0, y0 = 0.05, y_max = 0.3, e = 0.07, h = 1e-6;
  const double fd = (dc::saturation_closed_form(e + h, y0, beta, y_max) -
                     dc::saturation_closed_form(e - h, y0, beta, y_max)) /
                    (2 * h);
  const double y = dc::saturation_closed_form(e, y0, beta, y_max);
  EXPECT_NEAR(dc::saturation_rate(y, beta, y_max), fd, 1e-7);
}

TEST(Evolution, ComposedStepsReproduceClosedForm) {
  const double beta = 15.0, y_max = 0.25;
  double y = 0.0;
  const int n = 300;
  const double e = 0.3;
  for (int i = 0; i < n; ++i) y = dc::saturation_step(y, e / n, beta, y_max);
  EXPECT_NEAR(y, dc::saturation_closed_form(e, 0.0, beta, y_max), 1e-14);
  EXPECT_NEAR(y, 0.25 - 0.25 * std::exp(-4.5), 1e-14);
}

TEST(Evolution, ReversalDrivesTowardMinusYMax) {
  const double beta = 15.0, y_max = 0.25;
  // Load to saturation, then reverse: the reversed branch is the closed form toward -y_max,
  // y(e') = -y_max + (y1 + y_max) exp(-beta e').
  const double y1 = dc::saturation_step(0.0, 0.4, beta, y_max);
  EXPECT_NEAR(y1, y_max, 1e-2);
  const double y2 = dc::saturation_step(y1, -0.1, beta, y_max);
  EXPECT_NEAR(y2, -y_max + (y1 + y_max) * std::exp(-1.5), 1e-15);
  EXPECT_LT(y2, y1);
  const double y3 = dc::saturation_step(y1, -2.0, beta, y_max);
  EXPECT_NEAR(y3, -y_max, 1e-12);
  // Numerical integration of the reversed law, dy/de' = -beta (y_max + y) with e' = |de|.
  const auto g = [&](double, double y) { return -beta * (y_max + y); };
  EXPECT_NEAR(rk4(g, y1, 0.1, 2000), y2, 1e-12);
}

TEST(Evolution, SignSymmetry) {
  // Flipping the sign of the deviatoric strain flips the response: y(-e; -y0) = -y(e; y0).
  const double beta = 9.0, y_max = 0.3;
  for (const double y0 : {0.0, 0.1, -0.05}) {
    for (const double de : {0.01, 0.2}) {
      EXPECT_DOUBLE_EQ(dc::saturation_step(-y0, -de, beta, y_max),
                       -dc::saturation_step(y0, de, beta, y_max));
    }
  }
  EXPECT_EQ(dc::saturation_step(0.1, 0.0, beta, y_max), 0.1);
}

// The evolution law of the jamming density (docs/theory.md, "Evolution of the jamming density").
namespace {

dc::JammingCoefficients<double> jamming() {
  return {0.658, 0.661, 0.6655, 8.0, 11.0, 0.6615, 0.008, 20.0};
}

}  // namespace

// Steps of one kind at fixed targets compose to the closed form t + (n0 - t) exp(-beta e):
// isotropic compression (target nu_c_compression, rate beta_v per |eps_v|), decompression
// (nu_c_decompression), and shear at constant volume (the shear target at that nu, beta_d).
TEST(JammingEvolution, StepsComposeToTheClosedForm) {
  const auto c = jamming();
  struct Case {
    double d_eps_v, d_eps_dev, target, rate;
  };
  const double nu = 0.70;
  const double shear = c.nu_c_shear - c.delta_shear * std::exp(-c.k_shear * (nu / c.nu_c0 - 1.0));
  for (const Case& k :
       {Case{-1e-3, 0.0, c.nu_c_compression, c.beta_v},
        Case{1e-3, 0.0, c.nu_c_decompression, c.beta_v}, Case{0.0, 1e-3, shear, c.beta_d}}) {
    double n = 0.6602;
    for (int i = 0; i < 150; ++i) {
      n = dc::jamming_step(n, k.d_eps_v, k.d_eps_dev, nu, c);
    }
    const double e = 0.15;
    EXPECT_NEAR(n, k.target + (0.6602 - k.target) * std::exp(-k.rate * e), 1e-14) << k.target;
  }
  EXPECT_NEAR(dc::jamming_shear_target(nu, c), shear, 1e-15);
  // Below the start's jamming density the shear target is its value at x0 = 0.
  EXPECT_NEAR(dc::jamming_shear_target(0.6, c), c.nu_c_shear - c.delta_shear, 1e-15);
  // No strain, no change.
  EXPECT_EQ(dc::jamming_step(0.6602, 0.0, 0.0, nu, c), 0.6602);
}

// Combined increments (UNI: volume and shear together) against RK4 of the ODE
// dn/de = beta_v (t_v - n) |eps_v'| + beta_d (t_d(nu(e)) - n) |eps_dev'| with nu rising along the
// path; the driver's update freezes the targets at the mid-step nu (second order).
TEST(JammingEvolution, CombinedIncrementsMatchRk4) {
  const auto c = jamming();
  const double nu0 = 0.673, e_end = 0.15;  // UNI: |d eps_v| = |d eps_dev| = de
  auto nu_at = [&](double e) { return nu0 * std::exp(e); };
  auto rhs = [&](double e, double n) {
    return c.beta_v * (c.nu_c_compression - n) +
           c.beta_d * (dc::jamming_shear_target(nu_at(e), c) - n);
  };
  const double ref = rk4(rhs, c.nu_c0, e_end, 4000);
  for (const int steps : {150, 1500}) {
    const double h = e_end / steps;
    double n = c.nu_c0;
    for (int i = 0; i < steps; ++i) {
      n = dc::jamming_step(n, -h, h, nu_at((i + 0.5) * h), c);
    }
    EXPECT_NEAR(n, ref, steps == 150 ? 1e-7 : 1e-9) << steps;
  }
}
