// The rotational degrees of freedom of the particles: absent for the frictionless engine,
// allocated on request with the moments of inertia of solid spheres, and carried along by every
// reordering of the particles.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <numeric>

#include <Eigen/Geometry>

#include "demcal/dem/contact_history.hpp"
#include "demcal/dem/contact_laws.hpp"
#include "demcal/dem/contact_loop.hpp"
#include "helpers.hpp"

namespace demcal::dem {
namespace {

TEST(Rotation, TheFrictionlessEngineHoldsNoRotationalArrays) {
  System s = testing::packing(200, 0.6, 3);
  s.run(1200);  // a sort at step 1000 permutes every array
  EXPECT_FALSE(s.particles().rotates());
  for (const auto* a : s.particles().rotational_arrays()) {
    EXPECT_TRUE(a->empty());
  }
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
  for (int k = 0; k < 50; ++k) {
    p.add(0.1 * k, 0.0, 0.0, 0.01 * (k + 1), 1000.0);
  }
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

// Linear normal law with a linear tangential spring-dashpot-slider: history (the tangential
// spring) and torques.
using Sliding = FrictionalContactLaw<LinearNormal, LinearHistoryTangential, NoLaw, NoLaw>;

Sliding sliding_law() {
  Material m;
  m.stiffness = 1e4;
  m.damping = 0.05;
  ContactModel c;
  c.tangential = TangentialLaw::kLinearHistory;
  c.friction = 0.5;
  return Sliding{LinearNormal(m), LinearHistoryTangential(m, c), NoLaw{}, NoLaw{}};
}

ContactHistory history_of(const NeighborList& nl) {
  ContactHistory h(Sliding::kHistory,
                   std::vector<double>(Sliding::kSwapSigns.begin(), Sliding::kSwapSigns.end()));
  h.reset(nl);
  return h;
}

// Two overlapping spheres, the first sliding past the second and spinning, and a third far away.
Particles sliding_pair(double L) {
  Particles p;
  p.add(0.5 * L + 0.95e-3, 0.5 * L, 0.5 * L, 1e-3, 2000.0);
  p.add(0.5 * L - 0.95e-3, 0.5 * L + 1e-5, 0.5 * L, 1.05e-3, 2000.0);
  p.add(0.1 * L, 0.1 * L, 0.1 * L, 1e-3, 2000.0);
  p.enable_rotation();
  p.vy[0] = 0.01;
  p.wz[0] = 3.0;
  p.wx[1] = -1.0;
  return p;
}

Vec3 force(const Particles& p, std::size_t i) {
  return {p.fx[i], p.fy[i], p.fz[i]};
}
Vec3 torque(const Particles& p, std::size_t i) {
  return {p.tx[i], p.ty[i], p.tz[i]};
}

// The loop adds the law's force and torques for the one touching pair (the law evaluated here
// on a geometry computed independently), the reaction on the partner, and the torques balance
// the moment of the pair forces: tau_i + tau_j + (r_i - r_j) x f = 0.
TEST(FrictionalLoop, AddsTheLawsForceAndTorquesAndConservesAngularMomentum) {
  const double L = 0.05, dt = 1e-6;
  Particles p = sliding_pair(L);
  const PeriodicCell cell(Vec3::Constant(L));
  NeighborList nl(2e-4);
  nl.build(p, cell);
  ContactHistory history = history_of(nl);
  const Sliding law = sliding_law();
  p.clear_forces();
  add_frictional_contacts(p, cell, nl, law, history, dt);

  const Vec3 d(p.x[0] - p.x[1], p.y[0] - p.y[1], p.z[0] - p.z[1]);
  ContactGeometry g;
  g.n = d.normalized();
  g.overlap = p.radius[0] + p.radius[1] - d.norm();
  g.v_rel = Vec3(p.vx[0] - p.vx[1], p.vy[0] - p.vy[1], p.vz[0] - p.vz[1]);
  g.omega_i = Vec3(p.wx[0], p.wy[0], p.wz[0]);
  g.omega_j = Vec3(p.wx[1], p.wy[1], p.wz[1]);
  g.radius_i = p.radius[0];
  g.radius_j = p.radius[1];
  double xi[3] = {0.0, 0.0, 0.0};
  const ContactOutput expected = law(g, xi, dt);
  const double f = expected.force.norm();
  ASSERT_GT(g.overlap, 0.0);
  ASSERT_GT((expected.force - expected.normal_force * g.n).norm(), 1e-6 * f);  // it slides
  EXPECT_LT((force(p, 0) - expected.force).norm(), 1e-14 * f);
  EXPECT_LT((force(p, 1) + expected.force).norm(), 1e-14 * f);
  EXPECT_LT((torque(p, 0) - expected.torque_i).norm(), 1e-14 * f * p.radius[0]);
  EXPECT_LT((torque(p, 1) - expected.torque_j).norm(), 1e-14 * f * p.radius[0]);
  EXPECT_EQ(force(p, 2), Vec3::Zero());
  const Vec3 moment = torque(p, 0) + torque(p, 1) + d.cross(force(p, 0));
  EXPECT_LT(moment.norm(), 1e-12 * f * d.norm());
  EXPECT_EQ(history.pair(0)[0], xi[0]);
  EXPECT_EQ(history.pair(0)[1], xi[1]);
}

// The tangential spring follows its pair through a spatial sort (the pair's i and j exchanged):
// the second step's forces are those of the unsorted run, and not those of a fresh spring. When
// the contact opens, the history is forgotten.
TEST(FrictionalLoop, HistoryFollowsItsPairThroughASortAndIsForgottenWhenTheContactOpens) {
  const double L = 0.05, dt = 1e-6;
  const PeriodicCell cell(Vec3::Constant(L));
  const Sliding law = sliding_law();
  auto step = [&](Particles& p, const NeighborList& nl, ContactHistory& h) {
    p.clear_forces();
    add_frictional_contacts(p, cell, nl, law, h, dt);
  };
  Particles a = sliding_pair(L), b = a, fresh = a;
  NeighborList la(2e-4), lb(2e-4), lf(2e-4);
  la.build(a, cell);
  lb.build(b, cell);
  lf.build(fresh, cell);
  ContactHistory ha = history_of(la), hb = history_of(lb), hf = history_of(lf);
  step(a, la, ha);
  step(a, la, ha);
  step(b, lb, hb);
  const std::vector<std::size_t> order{2, 1, 0};  // old particle 0 is now 2
  b.permute(order);
  lb.build(b, cell);
  hb.permute_rebuild(order, lb);
  step(b, lb, hb);
  step(fresh, lf, hf);
  const double f = force(a, 0).norm();
  EXPECT_LT((force(b, 2) - force(a, 0)).norm(), 1e-12 * f);
  EXPECT_LT((torque(b, 2) - torque(a, 0)).norm(), 1e-12 * f * a.radius[0]);
  EXPECT_LT((torque(b, 1) - torque(a, 1)).norm(), 1e-12 * f * a.radius[0]);
  EXPECT_GT((force(fresh, 0) - force(a, 0)).norm(), 1e-6 * f);  // the spring did grow

  // Apart, still listed (within the skin): no force, no history.
  b.x[2] += 2e-4;
  lb.build(b, cell);
  hb.rebuild(lb);
  ASSERT_EQ(lb.pair_count(), 1u);
  step(b, lb, hb);
  EXPECT_EQ(force(b, 2), Vec3::Zero());
  for (const double v : hb.values()) {
    EXPECT_EQ(v, 0.0);
  }
}

// The half kick of the angular velocities: w += (dt/2) tau / I.
TEST(Rotation, HalfKickOfTheAngularVelocities) {
  Particles p;
  p.add(0.0, 0.0, 0.0, 0.5, 2000.0);
  p.kick_rotation(0.5);  // no rotation: nothing to do
  p.enable_rotation();
  p.tx[0] = 2.0;
  p.tz[0] = -1.0;
  p.wz[0] = 0.25;
  p.kick_rotation(1e-3);
  const double inertia = 0.4 * p.mass[0] * 0.25;
  EXPECT_NEAR(p.wx[0], 1e-3 * 2.0 / inertia, 1e-15 / inertia);
  EXPECT_EQ(p.wy[0], 0.0);
  EXPECT_NEAR(p.wz[0], 0.25 - 1e-3 / inertia, 1e-15 / inertia);
}

}  // namespace
}  // namespace demcal::dem
