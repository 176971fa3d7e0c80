// The rotational degrees of freedom of the particles: absent for the frictionless engine,
// allocated on request with the moments of inertia of solid spheres, and carried along by every
// reordering of the particles.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <numeric>

#include "helpers.hpp"

namespace demcal::dem {
namespace {

TEST(Rotation, TheFrictionlessEngineHoldsNoRotationalArrays) {
  System s = testing::packing(200, 0.6, 3);
  s.run(1200);  // a sort at step 1000 permutes every array
  EXPECT_FALSE(s.particles().rotates());
  for (const auto* a : s.particles().rotational_arrays()) EXPECT_TRUE(a->empty());
}

// I = integral of rho (x^2 + y^2) dV over the ball = (8/15) pi rho r^5 = 2/5 m r^2.
TEST(Rotation, MomentsOfInertiaAreThoseOfSolidSpheres) {
  Particles p;
  p.add(0.0, 0.0, 0.0, 0.5, 2000.0);
  p.enable_rotation();
  p.add(1.0, 0.0, 0.0, 0.25, 3000.0);  // appended with its rotational state
  ASSERT_EQ(p.inv_inertia.size(), 2u);
  for (std::size_t i = 0; i < 2; ++i) {
    const double rho = i == 0 ? 2000.0 : 3000.0, r = p.radius[i];
    const double inertia = 8.0 / 15.0 * std::numbers::pi * rho * std::pow(r, 5);
    EXPECT_NEAR(p.inv_inertia[i] * inertia, 1.0, 1e-14) << i;
    EXPECT_EQ(p.wx[i], 0.0);
    EXPECT_EQ(p.tz[i], 0.0);
  }
  p.enable_rotation();  // idempotent: keeps the state
  EXPECT_EQ(p.wx.size(), 2u);
}

TEST(Rotation, PermutationCarriesTheRotationalState) {
  Particles p;
  for (int k = 0; k < 50; ++k) p.add(0.1 * k, 0.0, 0.0, 0.01 * (k + 1), 1000.0);
  p.enable_rotation();
  for (std::size_t i = 0; i < p.size(); ++i) {
    p.wx[i] = static_cast<double>(i);
    p.ty[i] = -static_cast<double>(i);
  }
  std::vector<std::size_t> order(p.size());
  std::iota(order.begin(), order.end(), 0);
  std::reverse(order.begin(), order.end());
  std::rotate(order.begin(), order.begin() + 7, order.end());
  const Particles before = p;
  p.permute(order);
  for (std::size_t k = 0; k < p.size(); ++k) {
    EXPECT_EQ(p.wx[k], static_cast<double>(order[k]));
    EXPECT_EQ(p.ty[k], -static_cast<double>(order[k]));
    EXPECT_EQ(p.inv_inertia[k], before.inv_inertia[order[k]]);
    EXPECT_EQ(p.radius[k], before.radius[order[k]]);
  }
}

}  // namespace
}  // namespace demcal::dem
