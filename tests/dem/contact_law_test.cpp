// Two-particle head-on collisions against the analytic damped linear oscillator
//   m_red d2(delta)/dt2 = -k delta - gamma d(delta)/dt,  delta(0) = 0, d(delta)/dt(0) = v0.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "demcal/dem/contact_law.hpp"
#include "demcal/dem/material.hpp"
#include "demcal/dem/system.hpp"

namespace demcal::dem {
namespace {

struct Collision {
  double duration = 0.0;     // time from first touch until the overlap is gone
  double restitution = 0.0;  // separation speed / approach speed
  bool separated = false;
  double min_force = 0.0;  // most attractive total normal force seen during contact
};

// Two spheres on the x axis, touching at t = 0 and approaching with relative speed v0. The time
// step is t_c/4000 of the pair so that the integrator's error is far below the tolerances.
System make_pair(const Material& m, double r1, double r2, double v0) {
  Particles p;
  const double L = 20.0 * (r1 + r2);
  p.add(0.5 * L - r1, 0.5 * L, 0.5 * L, r1, m.density);
  p.add(0.5 * L + r2, 0.5 * L, 0.5 * L, r2, m.density);
  const double m1 = p.mass[0], m2 = p.mass[1];
  // Centre of mass at rest.
  p.vx[0] = v0 * m2 / (m1 + m2);
  p.vx[1] = -v0 * m1 / (m1 + m2);
  SystemOptions o;
  o.material = m;
  o.dt = pair_oscillator(m, r1, r2).contact_time / 4000.0;
  return System(std::move(p), PeriodicCell(Vec3::Constant(L)), o);
}

double overlap(const System& s) {
  const auto& p = s.particles();
  return p.radius[0] + p.radius[1] - std::abs(p.x[1] - p.x[0]);
}

Collision collide(const Material& m, double r1, double r2, double v0, double t_max) {
  System s = make_pair(m, r1, r2, v0);
  Collision c;
  while (s.time() < t_max) {
    s.step();
    c.min_force = std::min(c.min_force, -s.particles().fx[0]);  // repulsion pushes 0 to -x
    if (overlap(s) <= 0.0) {
      c.separated = true;
      c.duration = s.time();
      c.restitution = (s.particles().vx[1] - s.particles().vx[0]) / v0;
      break;
    }
  }
  return c;
}

TEST(ContactLaw, UnderdampedDurationAndRestitutionMatchOscillator) {
  Material m;
  m.damping = 0.2;  // damping ratio about 0.15 for the 1 mm pair
  m.background_damping = 0.0;
  for (auto [r1, r2] : {std::pair{1e-3, 1e-3}, std::pair{0.5e-3, 1.5e-3}}) {
    const PairOscillator o = pair_oscillator(m, r1, r2);
    ASSERT_LT(o.damping_ratio, 1.0);
    // Independent closed forms: t = pi / sqrt(w0^2 - eta^2), e = exp(-eta t).
    const double w = std::sqrt(o.omega0 * o.omega0 - o.eta * o.eta);
    EXPECT_NEAR(o.damped_contact_time, std::numbers::pi / w, 1e-15);
    const Collision c = collide(m, r1, r2, 0.1, 10 * o.contact_time);
    ASSERT_TRUE(c.separated);
    EXPECT_NEAR(c.duration / o.damped_contact_time, 1.0, 2e-3) << r1 << " " << r2;
    EXPECT_NEAR(c.restitution / std::exp(-o.eta * std::numbers::pi / w), 1.0, 2e-3);
    // Without clipping the dashpot pulls at the end of the contact.
    EXPECT_LT(c.min_force, 0.0);
  }
}

TEST(ContactLaw, UndampedIsElastic) {
  Material m;
  m.damping = 0.0;
  m.background_damping = 0.0;
  const PairOscillator o = pair_oscillator(m, 1e-3, 0.7e-3);
  const Collision c = collide(m, 1e-3, 0.7e-3, 0.05, 10 * o.contact_time);
  ASSERT_TRUE(c.separated);
  EXPECT_NEAR(c.duration / o.contact_time, 1.0, 1e-3);
  EXPECT_NEAR(c.restitution, 1.0, 1e-6);
}

TEST(ContactLaw, OverdampedOverlapFollowsAnalyticSolution) {
  Material m;
  m.damping = 3.0;  // damping ratio about 1.2 for the 1 mm pair
  m.background_damping = 0.0;
  const double r = 1e-3, v0 = 0.1;
  const PairOscillator o = pair_oscillator(m, r, r);
  ASSERT_GT(o.damping_ratio, 1.0);
  EXPECT_EQ(o.restitution, 0.0);
  const double root = std::sqrt(o.eta * o.eta - o.omega0 * o.omega0);
  const double s1 = -o.eta + root, s2 = -o.eta - root;
  auto analytic = [&](double t) { return v0 / (s1 - s2) * (std::exp(s1 * t) - std::exp(s2 * t)); };
  System s = make_pair(m, r, r, v0);
  double peak = 0.0;
  for (int k = 1; k <= 6; ++k) {
    while (s.time() < k * o.contact_time) s.step();
    peak = std::max(peak, analytic(s.time()));
    EXPECT_NEAR(overlap(s), analytic(s.time()), 2e-3 * peak) << "t = " << s.time();
    // The unclipped linear model never separates when overdamped: the overlap only decays.
    EXPECT_GT(overlap(s), 0.0);
  }
}

TEST(ContactLaw, ClippingRemovesAttractionAndLetsOverdampedPairsSeparate) {
  Material m;
  m.damping = 0.2;
  m.background_damping = 0.0;
  const PairOscillator o = pair_oscillator(m, 1e-3, 1e-3);
  const Collision free = collide(m, 1e-3, 1e-3, 0.1, 10 * o.contact_time);
  m.clip_attraction = true;
  const Collision clipped = collide(m, 1e-3, 1e-3, 0.1, 10 * o.contact_time);
  ASSERT_TRUE(clipped.separated);
  EXPECT_GE(clipped.min_force, 0.0);
  // No pull at the end of contact: the pair leaves faster and sooner.
  EXPECT_GT(clipped.restitution, free.restitution);
  EXPECT_LT(clipped.duration, free.duration);

  m.damping = 3.0;
  const Collision over = collide(m, 1e-3, 1e-3, 0.1, 20 * o.contact_time);
  EXPECT_TRUE(over.separated);
  EXPECT_GT(over.restitution, 0.0);
  EXPECT_LT(over.restitution, 0.2);
}

TEST(ContactLaw, LawIsSpringPlusDashpot) {
  Material m;
  m.stiffness = 7.0;
  m.damping = 0.5;
  LinearSpringDashpot law(m);
  EXPECT_DOUBLE_EQ(law(0.1, 0.0), 0.7);
  EXPECT_DOUBLE_EQ(law(0.1, 2.0), 1.7);
  EXPECT_DOUBLE_EQ(law(0.1, -2.0), -0.3);
  m.clip_attraction = true;
  EXPECT_DOUBLE_EQ(LinearSpringDashpot(m)(0.1, -2.0), 0.0);
  // Without clipping an attractive total force stays attractive; the visitor call and the
  // kernel's call are one function.
  const LinearSpringDashpot plain(7.0, 0.5, false), clipped(7.0, 0.5, true);
  EXPECT_DOUBLE_EQ(plain.normal_force(0.1, -2.0), -0.3);
  EXPECT_EQ(clipped.normal_force(0.1, -2.0), clipped(0.1, -2.0));
  EXPECT_DOUBLE_EQ(clipped.normal_force(0.1, 0.0), 0.7);
}

// The engine evaluates the law of its material: System::law() carries the material's stiffness,
// damping and clipping, and the law declares no per-contact history and no torques (the
// frictionless kernel's requirements).
TEST(ContactLaw, EngineLawIsTheMaterials) {
  Material m;
  m.stiffness = 3.0e4;
  m.damping = 0.25;
  m.clip_attraction = true;
  m.background_damping = 0.0;
  const System s = make_pair(m, 1e-3, 1e-3, 0.01);
  EXPECT_EQ(s.law().k, m.stiffness);
  EXPECT_EQ(s.law().gamma, m.damping);
  EXPECT_TRUE(s.law().clip);
  static_assert(CentralContactLaw<LinearSpringDashpot>);
  static_assert(!LinearSpringDashpot::kTorques);
}

TEST(TimeStep, DefaultIsFiftiethOfSmallestContactTimeAndLimitsAreEnforced) {
  Material m;  // the paper's SI values
  const double r_min = 0.5e-3;
  const TimeStepLimits t = time_step_limits(m, r_min);
  // Paper values: t_c = pi sqrt(m_red / k) with m_red = rho 4/3 pi r^3 / 2.
  const double m_red = 2000.0 * 4.0 / 3.0 * std::numbers::pi * std::pow(r_min, 3) / 2.0;
  EXPECT_NEAR(t.contact_time_smallest, std::numbers::pi * std::sqrt(m_red / 1e5), 1e-18);
  EXPECT_NEAR(t.default_dt, 1.44e-7, 0.01e-7);  // docs/theory.md, "Contact law and integration"
  EXPECT_NEAR(t.damping_limit, 2.0 * m_red / 1.0, 1e-18);
  std::string error;
  EXPECT_TRUE(check_time_step(m, r_min, t.default_dt, &error));
  m.damping = 10.0;  // damping limit 2 m_red / gamma falls below t_c/50
  EXPECT_FALSE(check_time_step(m, r_min, t.default_dt, &error));
  EXPECT_NE(error.find("explicit-damping limit"), std::string::npos) << error;
  m.damping = 0.0;
  EXPECT_FALSE(check_time_step(m, r_min, t.contact_time_smallest, &error));
  EXPECT_NE(error.find("stability limit"), std::string::npos) << error;
}

TEST(DimensionlessGroups, PaperValuesInSiReading) {
  const Material m;
  const DimensionlessGroups g = dimensionless_groups(m, 0.5e-3, 1e-3, 1.5e-3, 1.44e-7, 5.0, 1e3);
  // Critical damping of a 0.5 mm pair is 0.46 kg/s < gamma: overdamped (docs/theory.md, "Pair
  // oscillator and dimensionless groups").
  EXPECT_GT(g.smallest.damping_ratio, 1.0);
  EXPECT_NEAR(1.0 / g.smallest.damping_ratio, 0.458, 0.002);
  EXPECT_EQ(g.smallest.restitution, 0.0);
  EXPECT_LT(g.largest.damping_ratio, 1.0);
  EXPECT_NEAR(g.dt_over_tc, 1.44e-7 / g.smallest.contact_time, 1e-12);
  // I = rate * 2<r> * sqrt(rho / P)
  EXPECT_NEAR(g.inertial_number, 5.0 * 2e-3 * std::sqrt(2000.0 / 1e3), 1e-15);
}

}  // namespace
}  // namespace demcal::dem
