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
