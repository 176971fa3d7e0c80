// The measured series and groups with the frictional and Hertz contact models: the kinetic ratio
// counts rotation, the contact time t_c of the groups is the model's (contact_time_step()), the
// Hertz t_c against a Hertz collision, and the rattler rule on a hand-built cluster under every
// model.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include "demcal/dem/contact_model.hpp"
#include "demcal/dem/material.hpp"
#include "demcal/dem/measure.hpp"
#include "demcal/dem/protocol.hpp"
#include "helpers.hpp"

namespace demcal::dem {
namespace {

// No damping, unit density, k = 10: hand-sized numbers.
SystemOptions quiet(const ContactModel& model) {
  SystemOptions o;
  o.material.stiffness = 10.0;
  o.material.density = 1.0;
  o.material.damping = 0.0;
  o.material.background_damping = 0.0;
  o.contact = model;
  o.dt = 1e-3;
  o.sort_every = 0;
  return o;
}

ContactModel coulomb(double mu) {
  ContactModel c;
  c.tangential = TangentialLaw::kLinearHistory;
  c.friction = mu;
  return c;
}

struct Recorder : TestObserver {
  std::vector<Sample> samples;
  std::vector<std::string> warnings;
  void on_sample(const Sample& s) override { samples.push_back(s); }
  void on_snapshot(const std::string&, const System&) override {}
  void on_checkpoint(const System&, const Cursor&) override {}
  void on_warning(const std::string& w) override { warnings.push_back(w); }
};

double ball_mass(double r, double density) {
  return density * 4.0 / 3.0 * std::numbers::pi * r * r * r;
}

// A pair of unit spheres pressed together by delta = 0.1 at rest (E_el = 1/2 k delta^2) and a free
// sphere of radius 0.5 moving at v = 0.3 and spinning at w = 2 about z: the quasi-static ratio is
// (1/2 m v^2 + 1/2 (2/5 m r^2) w^2) / (1/2 k delta^2) with the frictional model, and without
// rotation (frictionless) (1/2 m v^2) / (1/2 k delta^2).
TEST(MeasureModels, KineticRatioCountsTheSpinOfARotatingSphere) {
  const double delta = 0.1, v = 0.3, w = 2.0, r = 0.5;
  Particles p;
  p.add(10.0, 10.0, 10.0, 1.0, 1.0);
  p.add(12.0 - delta, 10.0, 10.0, 1.0, 1.0);
  p.add(20.0, 20.0, 20.0, r, 1.0);
  p.vx[2] = v;
  const double m = ball_mass(r, 1.0);
  const double e_el = 0.5 * 10.0 * delta * delta;
  const double e_kin = 0.5 * m * v * v;
  const double e_rot = 0.5 * (0.4 * m * r * r) * w * w;
  const TestPlan plan{"spin", "iso", modes::iso(), "", {}};

  System frictional(p, PeriodicCell(Vec3::Constant(30.0)), quiet(coulomb(0.5)));
  frictional.mutable_particles().wz[2] = w;
  const Sample s = make_sample(frictional, plan, 0, 0.0);
  EXPECT_NEAR(s.m.elastic_energy, e_el, 1e-14 * e_el);
  EXPECT_NEAR(s.m.rotational_kinetic_energy, e_rot, 1e-14 * e_rot);
  EXPECT_NEAR(s.m.total_kinetic_energy(), e_kin + e_rot, 1e-14 * (e_kin + e_rot));
  EXPECT_NEAR(s.kinetic_ratio, (e_kin + e_rot) / e_el, 1e-13 * (e_kin + e_rot) / e_el);
  EXPECT_EQ(s.kinetic_ratio, kinetic_ratio(s.m));

  System frictionless(p, PeriodicCell(Vec3::Constant(30.0)), quiet(ContactModel{}));
  const Sample f = make_sample(frictionless, plan, 0, 0.0);
  EXPECT_EQ(f.m.rotational_kinetic_energy, 0.0);
  EXPECT_EQ(f.m.total_kinetic_energy(), f.m.kinetic_energy);  // bit for bit
  EXPECT_EQ(f.kinetic_ratio, f.m.kinetic_energy / f.m.elastic_energy);
  EXPECT_NEAR(f.kinetic_ratio, e_kin / e_el, 1e-13 * e_kin / e_el);
}

// A relax stage is calm when (E_kin + E_rot) < tolerance max(E_el, E_floor): two free spheres at
// rest are calm at the first check, while a spinning one (its spin is damped by contacts alone,
// so it keeps it) runs to max_steps with the warning.
TEST(MeasureModels, RelaxationWaitsForTheSpinToDecay) {
  RelaxStage r;
  r.max_steps = 2000;
  r.check_every = 500;
  const TestPlan plan{"relax", "iso", modes::iso(), "", {r}};
  SamplingOptions so;
  so.checkpoint_every_samples = 0;
  for (const bool spin : {false, true}) {
    Particles p;
    p.add(10.0, 10.0, 10.0, 1.0, 1.0);
    p.add(20.0, 20.0, 20.0, 1.0, 1.0);
    System s(p, PeriodicCell(Vec3::Constant(30.0)), quiet(coulomb(0.5)));
    if (spin) {
      s.mutable_particles().wy[1] = 1e-2;
    }
    Recorder rec;
    ASSERT_TRUE(run_test(plan, s, so, rec));
    ASSERT_FALSE(rec.samples.empty());
    EXPECT_EQ(rec.samples.back().m.step, spin ? 2000 : 500) << spin;
    EXPECT_EQ(rec.warnings.size(), spin ? 1u : 0u) << spin;
  }
}

// The frictionless linear law: the model's time step is time_step_limits()' of the smallest pair
// bit for bit, and t_c = pi sqrt(m_red / k) by hand in the groups.
TEST(MeasureModels, FrictionlessContactTimeIsThePairOscillatorsBitForBit) {
  const Material m;
  const double r_min = 0.5e-3, r_mean = 1e-3, r_max = 1.5e-3, dt = 1.44e-7;
  const TimeStepLimits l = time_step_limits(m, r_min);
  const ContactTimeStep t = contact_time_step(m, ContactModel{}, r_min, r_max);
  EXPECT_EQ(t.contact_time, l.contact_time_smallest);
  EXPECT_EQ(t.default_dt, l.default_dt);
  EXPECT_EQ(t.stability_limit, l.stability_limit);
  EXPECT_EQ(t.damping_limit, l.damping_limit);
  EXPECT_EQ(t.fastest_mode, "normal");
  const double m_red = 0.5 * ball_mass(r_min, m.density);
  const double tc = std::numbers::pi * std::sqrt(m_red / m.stiffness);
  const DimensionlessGroups g =
      dimensionless_groups(m, ContactModel{}, r_min, r_mean, r_max, dt, 5.0, 1e3);
  EXPECT_NEAR(g.contact_time / tc, 1.0, 1e-14);
  EXPECT_EQ(g.contact_time, g.smallest.contact_time);
  EXPECT_NEAR(g.dt_over_tc * tc / dt, 1.0, 1e-14);
  EXPECT_NEAR(g.rate_times_tc / (5.0 * tc), 1.0, 1e-14);
  const double m_mean = ball_mass(r_mean, m.density);
  const double tc_mean = std::numbers::pi * std::sqrt(0.5 * m_mean / m.stiffness);
  EXPECT_NEAR(g.background_relaxation_over_tc / (m_mean / m.background_damping / tc_mean), 1.0,
              1e-14);
}

// Hertz: t_c = pi sqrt(m_red / k_n), k_n = (3/2) k_h a_ij sqrt(f) the tangent stiffness at the
// reference overlap delta = f a_ij, in the time step and the groups; the groups' oscillators are
// the law linearised there.
TEST(MeasureModels, HertzContactTimeIsTheTangentHalfPeriodAtTheReferenceOverlap) {
  Material m;
  m.damping = 0.0;
  ContactModel h;
  h.normal = NormalLaw::kHertz;
  h.hertz_modulus = 1e8;
  h.hertz_overlap_limit = 0.01;
  const double r_min = 0.5e-3, r_mean = 1e-3, r_max = 1.5e-3, dt = 1e-7;
  auto tc = [&](double r) {
    const double kn = 1.5 * h.hertz_modulus * (r / 2) * std::sqrt(h.hertz_overlap_limit);
    return std::numbers::pi * std::sqrt(0.5 * ball_mass(r, m.density) / kn);
  };
  EXPECT_NEAR(contact_time_step(m, h, r_min, r_max).contact_time / tc(r_min), 1.0, 1e-14);
  const DimensionlessGroups g = dimensionless_groups(m, h, r_min, r_mean, r_max, dt, 5.0, 1e3);
  EXPECT_EQ(g.fastest_mode, "normal");
  EXPECT_NEAR(g.contact_time / tc(r_min), 1.0, 1e-14);
  EXPECT_NEAR(g.smallest.contact_time / tc(r_min), 1.0, 1e-14);
  EXPECT_NEAR(g.mean.contact_time / tc(r_mean), 1.0, 1e-14);
  EXPECT_NEAR(g.largest.contact_time / tc(r_max), 1.0, 1e-14);
  EXPECT_EQ(g.smallest.restitution, 1.0);  // no damping
  EXPECT_NEAR(g.dt_over_tc * tc(r_min) / dt, 1.0, 1e-14);
  EXPECT_NEAR(g.rate_times_tc / (5.0 * tc(r_min)), 1.0, 1e-14);
  const double m_mean = ball_mass(r_mean, m.density);
  EXPECT_NEAR(g.background_relaxation_over_tc / (m_mean / m.background_damping / tc(r_mean)), 1.0,
              1e-14);
  // Not the linear law's t_c of the Material's k.
  EXPECT_GT(std::abs(g.contact_time / time_step_limits(m, r_min).contact_time_smallest - 1.0), 0.1);
}

// What t_c means for Hertz: an undamped Hertz collision of two equal spheres (mass m, reduced
// mass m/2) that reaches the reference overlap delta_max = f a_ij, i.e. with the approach speed
// v0 of 1/2 (m/2) v0^2 = (2/5) k_h sqrt(a_ij) delta_max^(5/2), lasts
//   T = 2 (delta_max / v0) int_0^1 dx / sqrt(1 - x^(5/2)) = (4/5) B(2/5, 1/2) delta_max / v0,
// about 1.2828 t_c (the stiffness is largest at delta_max, so no collision within the limit is
// shorter than its t_c). Integrated by the engine at dt = t_c / 2000.
TEST(MeasureModels, HertzCollisionReachingTheReferenceOverlapLastsAboutOnePointTwoEightTc) {
  const double r = 1e-3, box = 20 * r;
  SystemOptions o;
  o.material.damping = 0.0;
  o.material.background_damping = 0.0;
  o.contact.normal = NormalLaw::kHertz;
  o.contact.hertz_modulus = 1e8;
  o.contact.hertz_overlap_limit = 0.01;
  o.sort_every = 0;
  const double tc = contact_time_step(o.material, o.contact, r, r).contact_time;
  o.dt = tc / 2000;
  const double a = r / 2, delta_max = o.contact.hertz_overlap_limit * a;
  const double m_red = 0.5 * ball_mass(r, o.material.density);
  const double v0 = std::sqrt(2.0 / m_red * 0.4 * o.contact.hertz_modulus * std::sqrt(a) *
                              std::pow(delta_max, 2.5));
  Particles p;
  p.add(0.5 * box + r, 0.5 * box, 0.5 * box, r, o.material.density);
  p.add(0.5 * box - r, 0.5 * box, 0.5 * box, r, o.material.density);
  p.vx[0] = -0.5 * v0;
  p.vx[1] = 0.5 * v0;
  System s(std::move(p), PeriodicCell(Vec3::Constant(box)), o);
  auto overlap = [&s, r] {
    const Particles& q = s.particles();
    return 2 * r - std::abs(q.x[0] - q.x[1]);
  };
  double deepest = 0.0, last = 0.0, duration = 0.0;
  for (int k = 1; k < 10000; ++k) {
    s.step();
    const double d = overlap();
    deepest = std::max(deepest, d);
    if (d <= 0.0) {  // separated between steps k - 1 and k: interpolate the crossing
      duration = (k - 1 + last / (last - d)) * o.dt;
      break;
    }
    last = d;
  }
  const double beta = std::tgamma(0.4) * std::tgamma(0.5) / std::tgamma(0.9);
  const double expected = 0.8 * beta * delta_max / v0;
  EXPECT_NEAR(deepest / delta_max, 1.0, 1e-4);
  EXPECT_NEAR(duration / expected, 1.0, 1e-3);
  EXPECT_NEAR(expected / tc, 1.2828, 1e-4);
  EXPECT_NEAR(duration / tc, 1.2828, 2e-3);
}

// A stiff rolling spring makes the smallest pair's fastest mode rotational: t_c is that mode's
// (the default dt is t_c / 50 of it) in the groups, while their oscillators are the normal law's.
// The diagnostics of a failing test: Protocol.DiagnosticsUseTheContactTimeOfTheModel.
TEST(MeasureModels, RollingModeSetsTheContactTimeOfTheGroups) {
  const System packed = testing::packing(200, 0.70, 7);
  SystemOptions o;
  o.contact = testing::rolling_dominated();
  System s(packed.particles(), packed.cell(), o);
  const ContactTimeStep t = contact_time_step(o.material, o.contact, s.r_min(), s.r_max());
  ASSERT_EQ(t.fastest_mode, "rolling");
  EXPECT_EQ(s.dt(), t.default_dt);
  const double tc_linear = time_step_limits(o.material, s.r_min()).contact_time_smallest;
  EXPECT_GT(tc_linear / t.contact_time, 1.2);
  const DimensionlessGroups g = dimensionless_groups(o.material, o.contact, s.r_min(), s.r_mean(),
                                                     s.r_max(), s.dt(), 1.0, 1.0);
  EXPECT_EQ(g.fastest_mode, "rolling");
  EXPECT_EQ(g.contact_time, t.contact_time);
  EXPECT_NEAR(g.dt_over_tc, 0.02, 1e-15);
  EXPECT_GT(g.smallest.contact_time, g.contact_time);  // the normal law's oscillator is slower
}

// The rattler rule is the paper's for every model (kRattlerContacts = 4). A hand-built cluster
// (box 30, far from its images):
// - an octahedron: a centre (radius 0.5) touching six unit spheres at distance 1.35 along +-x,
//   +-y, +-z, each touching its four neighbours (1.35 sqrt 2 < 2), not the opposite one (2.7);
// - a tripod: a sphere (radius 0.5) on the face (+x, +y, +z), touching those three only;
// - a star: a unit sphere touching four unit spheres at tetrahedral directions (distance 1.9),
//   which touch nothing else.
// Counts: centre 6; outer 5, or 6 where the tripod sits; tripod 3; star centre 4; arms 1. So 25
// contacts, the rattlers are the tripod and the four arms (N4 = 8, M4 = 6 + 3 * 6 + 3 * 5 + 4 =
// 43); recursively the star's centre follows its arms (6 of 13), while the octahedron without
// the tripod keeps 5 contacts per outer sphere. The tripod is a rattler with friction too, though
// three frictional contacts can hold it.
TEST(MeasureModels, RattlerRuleIsThePapersForEveryModel) {
  Particles p;
  const Vec3 o(8, 8, 8);
  p.add(o.x(), o.y(), o.z(), 0.5, 1.0);
  for (int axis = 0; axis < 3; ++axis) {
    for (const double sign : {1.0, -1.0}) {
      Vec3 x = o;
      x[axis] += sign * 1.35;
      p.add(x.x(), x.y(), x.z(), 1.0, 1.0);
    }
  }
  const Vec3 tripod = o + Vec3::Constant(0.45 + 0.9 / std::sqrt(3.0));
  p.add(tripod.x(), tripod.y(), tripod.z(), 0.5, 1.0);
  const Vec3 q(22, 22, 22);
  p.add(q.x(), q.y(), q.z(), 1.0, 1.0);
  for (const Vec3& dir : {Vec3(1, 1, 1), Vec3(1, -1, -1), Vec3(-1, 1, -1), Vec3(-1, -1, 1)}) {
    const Vec3 x = q + 1.9 * dir.normalized();
    p.add(x.x(), x.y(), x.z(), 1.0, 1.0);
  }
  ASSERT_EQ(p.size(), 13u);
  ContactModel rolling = coulomb(0.5);
  rolling.rolling = RollingLaw::kSds;
  rolling.rolling_stiffness = 1.0;
  for (const ContactModel& model : {ContactModel{}, coulomb(0.5), rolling}) {
    System s(p, PeriodicCell(Vec3::Constant(30.0)), quiet(model));
    ASSERT_EQ(testing::brute_force_contacts(s.particles(), s.cell()).size(), 25u);
    const Measurements m = measure(s);
    EXPECT_EQ(m.contacts, 25u) << describe(model);
    EXPECT_EQ(m.N4, 8u);
    EXPECT_EQ(m.M4, 43u);
    EXPECT_DOUBLE_EQ(m.coordination, 50.0 / 13.0);
    EXPECT_DOUBLE_EQ(m.C_star, 43.0 / 8.0);
    EXPECT_DOUBLE_EQ(m.phi_r, 5.0 / 13.0);
    EXPECT_DOUBLE_EQ(m.C, 43.0 / 13.0);
    EXPECT_DOUBLE_EQ(m.phi_r_recursive, 6.0 / 13.0);
    const ContactStatistics st = contact_statistics(s);
    const std::vector<std::uint32_t> expected{6, 6, 5, 6, 5, 6, 5, 3, 4, 1, 1, 1, 1};
    EXPECT_EQ(st.per_particle, expected);
    EXPECT_EQ(st.rattlers_recursive, 6u);
  }
}

}  // namespace
}  // namespace demcal::dem
