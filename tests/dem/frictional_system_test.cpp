// The engine's frictional path (System with a frictional ContactModel): its options, its time
// step, its agreement with the frictionless engine where the laws coincide, and its contact
// history across list builds and spatial sorts.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>
#include <vector>

#include "demcal/dem/contact_model.hpp"
#include "demcal/dem/measure.hpp"
#include "demcal/dem/system.hpp"
#include "helpers.hpp"

namespace demcal::dem {
namespace {

ContactModel friction(double mu) {
  ContactModel c;
  c.tangential = TangentialLaw::kLinearHistory;
  c.friction = mu;
  return c;
}

// The particle indices ordered by radius: the identity of a particle across spatial sorts (the
// radii of a random polydisperse packing are distinct).
std::vector<std::size_t> by_radius(const Particles& p) {
  std::vector<std::size_t> idx(p.size());
  std::iota(idx.begin(), idx.end(), std::size_t{0});
  std::sort(idx.begin(), idx.end(),
            [&](std::size_t a, std::size_t b) { return p.radius[a] < p.radius[b]; });
  return idx;
}

// The largest difference of the positions (minimum image) of the same particles in two states,
// over the mean radius.
double position_difference(const System& a, const System& b) {
  const std::vector<std::size_t> ia = by_radius(a.particles()), ib = by_radius(b.particles());
  const Particles &p = a.particles(), &q = b.particles();
  double worst = 0.0;
  for (std::size_t k = 0; k < ia.size(); ++k) {
    const std::size_t i = ia[k], j = ib[k];
    EXPECT_EQ(p.radius[i], q.radius[j]);
    const Vec3 d = a.cell().minimum_image(Vec3(p.x[i] - q.x[j], p.y[i] - q.y[j], p.z[i] - q.z[j]));
    worst = std::max(worst, d.norm());
  }
  return worst / a.r_mean();
}

TEST(FrictionalSystem, ThreadsAreRefusedWithFrictionAndTheLawsAreAccepted) {
  SystemOptions o;
  std::string error;
  o.contact = friction(0.5);
  EXPECT_TRUE(o.is_valid(&error)) << error;
  EXPECT_TRUE(o.frictional());
  o.threads = 2;
  EXPECT_FALSE(o.is_valid(&error));
  EXPECT_NE(error.find("threads > 1 is not yet supported with friction; use threads = 1"),
            std::string::npos)
      << error;
  EXPECT_NE(error.find("linear_history"), std::string::npos) << error;
  o.contact = ContactModel{};
  EXPECT_TRUE(o.is_valid(&error)) << error;
  EXPECT_FALSE(o.frictional());
  o.contact.normal = NormalLaw::kHertz;
  o.contact.hertz_modulus = 1e7;
  o.threads = 1;
  EXPECT_TRUE(o.is_valid(&error)) << error;
  EXPECT_TRUE(o.frictional());
}

// dt = 0 picks contact_time_step()'s default for the model's fastest mode, and a dt above its
// stability limit is refused; the frictionless default stays t_c/50 of the smallest pair.
TEST(FrictionalSystem, TimeStepIsTheModelsAndRotationIsOnlyForLawsWithTorques) {
  System packed = testing::packing(60, 0.6, 5);
  SystemOptions o;
  o.contact = testing::friction_and_rolling(0.5);
  o.contact.rolling_stiffness = 10.0 * o.material.stiffness;  // the rolling mode is the fastest
  const System s(packed.particles(), packed.cell(), o);
  const ContactTimeStep t = contact_time_step(o.material, o.contact, s.r_min(), s.r_max());
  EXPECT_EQ(t.fastest_mode, "rolling");
  EXPECT_EQ(s.dt(), t.default_dt);
  EXPECT_LT(s.dt(), packed.dt());
  EXPECT_EQ(packed.dt(), time_step_limits(o.material, s.r_min()).default_dt);
  EXPECT_TRUE(s.particles().rotates());
  EXPECT_EQ(s.contact_history().width(), 6u);
  o.dt = 1.01 * t.stability_limit;
  EXPECT_THROW(System(packed.particles(), packed.cell(), o), std::invalid_argument);

  SystemOptions hertz;
  hertz.contact.normal = NormalLaw::kHertz;
  hertz.contact.hertz_modulus = hertz_modulus(1e8, 0.3);
  System h(packed.particles(), packed.cell(), hertz);
  EXPECT_FALSE(h.particles().rotates());
  EXPECT_EQ(h.contact_history().width(), 0u);
  h.run(100);
  EXPECT_TRUE(std::isfinite(h.particles().x[0]));
}

// With mu = 0 the tangential law gives no force and no torque, so the frictional path integrates
// the frictionless engine's equations of motion with the same linear normal law: the
// trajectories (list builds, sorts, damping and affine motion included) agree to round-off (the
// frictionless kernel's vector sums round differently).
TEST(FrictionalSystem, WithoutFrictionTheTrajectoryIsTheFrictionlessEnginesToRoundOff) {
  System packed = testing::packing(150, 0.64, 7);
  SystemOptions o;
  o.sort_every = 300;
  System plain(packed.particles(), packed.cell(), o);
  o.contact = friction(0.0);
  o.dt = plain.dt();
  System fric(packed.particles(), packed.cell(), o);
  for (System* s : {&plain, &fric}) {
    s->mutable_cell().set_strain_rates(Vec3(-2e-3, 1e-3, 1e-3) / (500 * s->dt()));
    s->run(1000);
  }
  EXPECT_GT(fric.neighbor_list().builds(), 3u);
  EXPECT_LT(position_difference(plain, fric), 1e-10);
  double worst_w = 0.0;
  for (std::size_t i = 0; i < fric.particles().size(); ++i) {
    worst_w = std::max(worst_w, std::abs(fric.particles().wx[i]));
  }
  EXPECT_EQ(worst_w, 0.0);
  EXPECT_EQ(plain.time(), fric.time());
  EXPECT_EQ(plain.cell().lengths(), fric.cell().lengths());
}

// The step's vector kernel (add_frictional_forces(), kernels.hpp) against the scalar contact loop
// that the energy ledger's steps run (add_frictional_contacts(), contact_loop.hpp): two loops
// over the contacts, one evaluating the law on single contacts and one on lanes of them, must
// give bitwise the same trajectory, history and sliding counts, for laws with and without
// history and torques, through list builds, sorts, partial lane groups and slipping contacts.
TEST(FrictionalSystem, VectorKernelIsBitwiseTheScalarContactLoop) {
  System packed = testing::packing(150, 0.64, 11);
  const double r = packed.r_mean();
  const Material m;
  std::vector<ContactModel> models;
  models.push_back(friction(0.1));
  models.push_back(testing::friction_and_rolling(0.1));
  ContactModel all = testing::friction_and_rolling(0.1);
  all.normal = NormalLaw::kHertz;
  all.hertz_modulus = 1e7;
  all.twisting = TwistingLaw::kSds;
  all.twisting_stiffness = 0.1 * all.rolling_stiffness * r * r;
  all.twisting_damping = 0.01 * m.damping * r * r;
  all.twisting_friction = 0.05 * r;
  models.push_back(all);
  ContactModel hertz;
  hertz.normal = NormalLaw::kHertz;
  hertz.hertz_modulus = 1e7;
  models.push_back(hertz);
  for (const ContactModel& c : models) {
    SCOPED_TRACE(describe(c));
    SystemOptions o;
    o.contact = c;
    o.sort_every = 150;
    // Hertz: below the explicit-damping limit of its dashpot at the packing's overlaps.
    o.dt = c.normal == NormalLaw::kHertz ? 1.4e-7 : 0.0;
    System scalar(packed.particles(), packed.cell(), o);
    System vector(packed.particles(), packed.cell(), o);
    scalar.enable_energy_ledger();  // its steps run the scalar loop
    std::size_t most_sliding = 0;
    for (System* s : {&scalar, &vector}) {
      s->mutable_cell().set_strain_rates(Vec3(-2e-3, 1e-3, 1e-3) / (100 * s->dt()));
    }
    for (int step = 0; step < 600; ++step) {
      scalar.step();
      vector.step();
      ASSERT_EQ(scalar.sliding_contacts(), vector.sliding_contacts()) << "step " << step;
      most_sliding = std::max(most_sliding, vector.sliding_contacts());
    }
    const Particles &a = scalar.particles(), &b = vector.particles();
    for (const auto& [u, v] : {std::pair{&a.x, &b.x},
                               {&a.y, &b.y},
                               {&a.z, &b.z},
                               {&a.vx, &b.vx},
                               {&a.vy, &b.vy},
                               {&a.vz, &b.vz},
                               {&a.fx, &b.fx},
                               {&a.fy, &b.fy},
                               {&a.fz, &b.fz}}) {
      EXPECT_EQ(*u, *v);
    }
    if (c.needs_rotation()) {
      for (const auto& [u, v] : {std::pair{&a.wx, &b.wx},
                                 {&a.wy, &b.wy},
                                 {&a.wz, &b.wz},
                                 {&a.tx, &b.tx},
                                 {&a.ty, &b.ty},
                                 {&a.tz, &b.tz}}) {
        EXPECT_EQ(*u, *v);
      }
      EXPECT_GT(most_sliding, 0u);  // the Coulomb truncation was exercised
    }
    const auto hs = scalar.contact_history().values(), hv = vector.contact_history().values();
    EXPECT_TRUE(std::equal(hs.begin(), hs.end(), hv.begin(), hv.end()));
    EXPECT_GT(vector.neighbor_list().builds(), 2u);
  }
}

// The tangential springs follow their pairs through list builds and spatial sorts: a run that
// sorts every 100 steps follows the run that never sorts to round-off (the sort only reorders
// the sums), while the springs carry forces well above round-off (a lost history would change
// the forces of the contacts by k_t |xi|).
TEST(FrictionalSystem, HistoryFollowsItsPairsThroughBuildsAndSorts) {
  System packed = testing::packing(200, 0.66, 9);
  SystemOptions o;
  o.contact = testing::friction_and_rolling(0.5);
  o.sort_every = 0;
  System unsorted(packed.particles(), packed.cell(), o);
  o.sort_every = 100;
  System sorted(packed.particles(), packed.cell(), o);
  for (System* s : {&unsorted, &sorted}) {
    s->mutable_cell().set_strain_rates(Vec3(-4e-3, 2e-3, 2e-3) / (500 * s->dt()));
    s->run(1000);
  }
  EXPECT_GE(unsorted.neighbor_list().builds(), 2u);  // a rebuild of the list
  EXPECT_GE(sorted.neighbor_list().builds(), 11u);   // the first and one per sort
  EXPECT_LT(position_difference(unsorted, sorted), 1e-10);
  // The springs hold something: the largest tangential spring against the mean overlap.
  const ContactHistory& h = sorted.contact_history();
  double xi_max = 0.0;
  for (std::size_t k = 0; k < h.pair_count(); ++k) {
    const double* v = h.pair(k);
    xi_max = std::max(xi_max, std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]));
  }
  EXPECT_GT(xi_max, 1e-3 * measure(sorted).mean_overlap * sorted.r_mean());
}

}  // namespace
}  // namespace demcal::dem
