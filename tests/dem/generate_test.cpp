// The random polydisperse gas.
#include <gtest/gtest.h>

#include <cmath>

#include "demcal/dem/generate.hpp"
#include "demcal/dem/measure.hpp"
#include "helpers.hpp"

namespace demcal::dem {
namespace {

TEST(Random, UniformIsInUnitIntervalWithMeanHalf) {
  Random r(42);
  double sum = 0.0;
  const int n = 100000;
  for (int k = 0; k < n; ++k) {
    const double u = r.uniform();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    sum += u;
  }
  // Standard error of the mean of U(0,1): 1/sqrt(12 n) = 9.1e-4; allow 5 sigma.
  EXPECT_NEAR(sum / n, 0.5, 5 * 9.1e-4);
}

TEST(RadiusDistribution, PaperValues) {
  RadiusDistribution d;  // <r> = 1 mm, w = 3
  EXPECT_DOUBLE_EQ(d.r_min(), 0.5e-3);
  EXPECT_DOUBLE_EQ(d.r_max(), 1.5e-3);
}

TEST(RandomGas, NoOverlapsExactVolumeFractionAndRadiiInRange) {
  for (double w : {1.0, 3.0, 5.0}) {
    GasOptions o;
    o.count = 600;
    o.volume_fraction = 0.3;
    o.radii.width_ratio = w;
    o.seed = 5;
    const Gas g = random_gas(o);
    ASSERT_EQ(g.particles.size(), 600u);
    EXPECT_NEAR(volume_fraction(g.particles, g.cell), 0.3, 1e-12);
    EXPECT_EQ(testing::brute_force_contacts(g.particles, g.cell).size(), 0u) << "w = " << w;
    double mean = 0.0;
    for (double r : g.particles.radius) {
      EXPECT_GE(r, o.radii.r_min());
      EXPECT_LE(r, o.radii.r_max());
      mean += r / 600.0;
    }
    // Uniform radii: standard deviation (r_max - r_min)/sqrt(12); 5 sigma of the mean.
    const double sd = (o.radii.r_max() - o.radii.r_min()) / std::sqrt(12.0);
    EXPECT_NEAR(mean, 1e-3, 5 * sd / std::sqrt(600.0) + 1e-15);
    for (std::size_t i = 0; i < g.particles.size(); ++i) {
      EXPECT_GE(g.particles.x[i], 0.0);
      EXPECT_LT(g.particles.x[i], g.cell.lengths().x());
    }
  }
}

TEST(RandomGas, SameSeedSameGasOtherSeedOtherGas) {
  GasOptions o;
  o.count = 300;
  const Gas a = random_gas(o), b = random_gas(o);
  o.seed = 2;
  const Gas c = random_gas(o);
  EXPECT_EQ(a.particles.x, b.particles.x);
  EXPECT_EQ(a.particles.radius, b.particles.radius);
  EXPECT_NE(a.particles.x, c.particles.x);
}

TEST(RandomGas, RejectsBadOptionsWithMessage) {
  GasOptions o;
  o.volume_fraction = 0.7;
  std::string error;
  EXPECT_FALSE(o.is_valid(&error));
  EXPECT_NE(error.find("gas.volume_fraction"), std::string::npos);
  EXPECT_THROW((void)random_gas(o), std::invalid_argument);
}

}  // namespace
}  // namespace demcal::dem
