// The periodic cell: strain control, log strains, minimum image and affine motion.
#include <gtest/gtest.h>

#include <cmath>

#include "demcal/dem/cell.hpp"
#include "demcal/dem/generate.hpp"
#include "demcal/dem/measure.hpp"
#include "demcal/dem/system.hpp"
#include "helpers.hpp"

namespace demcal::dem {
namespace {

TEST(Cell, AdvanceScalesLengthsExponentiallyAndLogStrainIsExact) {
  PeriodicCell c(Vec3(1.0, 2.0, 3.0));
  c.set_strain_rates(Vec3(0.5, 0.0, -1.0));
  for (int k = 0; k < 1000; ++k) c.advance(1e-3);
  EXPECT_NEAR(c.lengths().x(), std::exp(0.5), 1e-12);
  EXPECT_DOUBLE_EQ(c.lengths().y(), 2.0);
  EXPECT_NEAR(c.lengths().z(), 3.0 * std::exp(-1.0), 1e-12);
  EXPECT_NEAR(c.log_strain().x(), 0.5, 1e-12);
  EXPECT_NEAR(c.log_strain().z(), -1.0, 1e-12);
  EXPECT_NEAR(c.log_strain().sum(), std::log(c.volume() / 6.0), 1e-12);
}

TEST(Cell, MinimumImageAcrossEveryFaceAndCorner) {
  PeriodicCell c(Vec3(10.0, 12.0, 14.0));
  for (int a = -1; a <= 1; ++a)
    for (int b = -1; b <= 1; ++b)
      for (int d = -1; d <= 1; ++d) {
        const Vec3 dir(a, b, d);
        if (dir.isZero()) continue;
        // A true separation of 1.5 along dir, seen through the periodic boundary.
        const Vec3 sep = 1.5 * dir.normalized();
        const Vec3 raw = sep - c.lengths().cwiseProduct(dir);
        EXPECT_TRUE(c.minimum_image(raw).isApprox(sep, 1e-12)) << dir.transpose();
      }
}

TEST(Cell, WrapMapsIntoHalfOpenBox) {
  PeriodicCell c(Vec3(2.0, 3.0, 4.0));
  EXPECT_DOUBLE_EQ(c.wrap(-0.5, 0), 1.5);
  EXPECT_DOUBLE_EQ(c.wrap(2.0, 0), 0.0);
  EXPECT_DOUBLE_EQ(c.wrap(7.25, 1), 1.25);
  const double w = c.wrap(-1e-17, 2);
  EXPECT_GE(w, 0.0);
  EXPECT_LT(w, 4.0);
}

TEST(Cell, IsValidNamesTheProblem) {
  PeriodicCell c(Vec3(1.0, -1.0, 1.0));
  std::string error;
  EXPECT_FALSE(c.is_valid(&error));
  EXPECT_NE(error.find("axis y"), std::string::npos) << error;
}

// A contact-free gas under a strong deformation moves exactly affinely: fractional coordinates
// are unchanged.
TEST(Cell, AffineDeformationOfContactFreeGasKeepsFractionalCoordinates) {
  GasOptions g;
  g.count = 200;
  g.volume_fraction = 0.05;
  g.seed = 7;
  const Gas gas = random_gas(g);
  // Halve the radii: every pair is then separated by at least twice its contact distance, and
  // no stretch below 1/2 can bring it into contact, so the motion must stay purely affine.
  Particles p;
  for (std::size_t i = 0; i < gas.particles.size(); ++i)
    p.add(gas.particles.x[i], gas.particles.y[i], gas.particles.z[i], 0.5 * gas.particles.radius[i],
          g.density);
  SystemOptions o;
  o.sort_every = 0;  // the check follows particles by index
  System s(std::move(p), gas.cell, o);
  const Vec3 L0 = s.cell().lengths();
  std::vector<Vec3> s0;
  for (std::size_t i = 0; i < s.particles().size(); ++i)
    s0.emplace_back(s.particles().x[i] / L0.x(), s.particles().y[i] / L0.y(),
                    s.particles().z[i] / L0.z());
  // x grows by e^0.7 (factor 2), y by e^0.35, z shrinks by e^-0.6: over 2000 steps.
  const double steps = 2000;
  s.mutable_cell().set_strain_rates(Vec3(0.7, 0.35, -0.6) / (steps * s.dt()));
  s.run(static_cast<std::int64_t>(steps));
  ASSERT_NEAR(s.cell().lengths().x() / L0.x(), std::exp(0.7), 1e-9);
  ASSERT_EQ(testing::brute_force_contacts(s.particles(), s.cell()).size(), 0u);
  const Vec3 L = s.cell().lengths();
  for (std::size_t i = 0; i < s.particles().size(); ++i) {
    const Vec3 si(s.particles().x[i] / L.x(), s.particles().y[i] / L.y(),
                  s.particles().z[i] / L.z());
    EXPECT_TRUE(si.isApprox(s0[i], 1e-12)) << i;
    EXPECT_EQ(s.particles().vx[i], 0.0);
  }
}

TEST(Cell, VolumeFractionFollowsVolumetricStrain) {
  GasOptions g;
  g.count = 100;
  g.volume_fraction = 0.1;
  Gas gas = random_gas(g);
  System s(std::move(gas.particles), gas.cell, SystemOptions{});
  const double nu0 = volume_fraction(s.particles(), s.cell());
  s.mutable_cell().set_strain_rates(Vec3(-1.0, -1.0, 0.5) / (1000 * s.dt()) * 0.1);
  s.run(1000);
  const Measurements m = measure(s);
  EXPECT_NEAR(m.eps_v, -0.15, 1e-9);
  EXPECT_NEAR(m.nu, nu0 * std::exp(0.15), 1e-9);
}

}  // namespace
}  // namespace demcal::dem
