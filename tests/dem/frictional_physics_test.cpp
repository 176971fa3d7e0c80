// Physics of the frictional engine through System, against analytic results: the coupled
// translational-rotational tangential mode of two spheres, the onset of Coulomb sliding under a
// ramping tangential load, rolling resistance bringing a rolling pair to rest, and the measured
// series of the frictional path (sliding fraction, rotational kinetic energy, the antisymmetric
// stress and its contract).
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <vector>

#include "demcal/dem/contact_model.hpp"
#include "demcal/dem/measure.hpp"
#include "demcal/dem/system.hpp"
#include "helpers.hpp"

namespace demcal::dem {
namespace {

constexpr double kRadius = 1e-3;
constexpr double kBox = 20 * kRadius;

// Two spheres (radii a0, a1) touching along x with overlap delta in the middle of a large box, at
// rest, and options without any damping and without sorts (the indices stay put).
struct Pair {
  Particles particles;
  PeriodicCell cell{Vec3::Constant(kBox)};
  SystemOptions options;
};

Pair pair(double a0, double a1, double delta, const ContactModel& model) {
  Pair p;
  const double c = 0.5 * kBox, d = a0 + a1 - delta;
  p.particles.add(c + 0.5 * d, c, c, a0, p.options.material.density);
  p.particles.add(c - 0.5 * d, c, c, a1, p.options.material.density);
  p.options.material.damping = 0.0;
  p.options.material.background_damping = 0.0;
  p.options.contact = model;
  p.options.sort_every = 0;
  return p;
}

// Before a step: sets particle i's velocity components `held` (x, y, z) and, if hold_spin, its
// angular velocity so that the step's first half kick makes them exactly zero; these coordinates
// then do not move in the step, while the rest follows the equations of motion.
void hold(System& s, std::size_t i, std::array<bool, 3> held, bool hold_spin) {
  Particles& p = s.mutable_particles();
  const double h = 0.5 * s.dt();
  double* v[3] = {&p.vx[i], &p.vy[i], &p.vz[i]};
  const double f[3] = {p.fx[i], p.fy[i], p.fz[i]};
  for (std::size_t d = 0; d < 3; ++d) {
    if (held[d]) {
      *v[d] = -h * f[d] * p.inv_mass[i];
    }
  }
  if (hold_spin) {
    p.wx[i] = -h * p.tx[i] * p.inv_inertia[i];
    p.wy[i] = -h * p.ty[i] * p.inv_inertia[i];
    p.wz[i] = -h * p.tz[i] * p.inv_inertia[i];
  }
}

// The tangential part of the contact force on particle 1 (the pair's only contact) and the
// normal from 1 to 0.
double tangential_force(const System& s) {
  const Particles& p = s.particles();
  const Vec3 n = Vec3(p.x[0] - p.x[1], p.y[0] - p.y[1], p.z[0] - p.z[1]).normalized();
  const Vec3 f(p.fx[1], p.fy[1], p.fz[1]);
  return (f - f.dot(n) * n).norm();
}

// (a) Two equal spheres (mass m, radius a, I = 2/5 m a^2) held at a fixed overlap delta along
// n = x, the contact sticking (mu large), no damping. A tangential force F on sphere 0 (-F on 1)
// at the contact point gives the slip velocity v_c = v_0 - v_1 - (a w_0 + a w_1) x n the rate
//   dv_c/dt = 2 F / m + a (d_0 + d_1) F / I,
// from the translations (each sphere F/m) and the rotations (torque -d_i n x F on each, with the
// lever arm d_i = a - delta/2 of contact_laws.hpp, and (n x F) x n = F for F in the tangent
// plane). With F = -k_t xi and dxi/dt = v_c:
//   omega^2 = k_t (2/m + 2 a (a - delta/2) / I)  ~=  7 k_t / m,
// i.e. the mode of an effective mass m_eff = m/2 * 2/7 (the translational m/2 reduced by the
// rotational inertia). Without rotation it would be 2 k_t / m, sqrt(3.5) slower. The period is
// measured from the zero crossings of the tangential force over 20 periods, within 1 %: velocity
// Verlet shifts it by (omega dt)^2 / 24, about 2e-4 at the model's dt, and the normal's tilt
// under the tangential displacement, with the held normal coordinates, by a few 1e-3.
TEST(FrictionalPhysics, TangentialModeOfTwoSpheresHasTheCoupledPeriod) {
  ContactModel model;
  model.tangential = TangentialLaw::kLinearHistory;
  model.friction = 1e3;  // never slides
  const double delta = 1e-3 * kRadius;
  Pair pr = pair(kRadius, kRadius, delta, model);
  const double u = 1e-6;  // relative tangential velocity: xi ~ u / omega << a
  pr.particles.vy[0] = 0.5 * u;
  pr.particles.vy[1] = -0.5 * u;
  System s(pr.particles, pr.cell, pr.options);
  const double m = s.particles().mass[0];
  const double inertia = 0.4 * m * kRadius * kRadius;
  const double kt = model.tangential_stiffness_ratio * pr.options.material.stiffness;
  const double omega =
      std::sqrt(kt * (2.0 / m + 2.0 * kRadius * (kRadius - 0.5 * delta) / inertia));
  const double period = 2.0 * std::numbers::pi / omega;
  std::vector<double> crossings;
  double prev = s.particles().fy[0];
  const auto steps = static_cast<int>(20.5 * period / s.dt());
  for (int k = 1; k <= steps; ++k) {
    hold(s, 0, {true, false, false}, false);
    hold(s, 1, {true, false, false}, false);
    s.step();
    const double f = s.particles().fy[0];
    if ((prev < 0.0) != (f < 0.0)) {
      crossings.push_back(s.time() - s.dt() * f / (f - prev));  // linear interpolation
    }
    prev = f;
  }
  ASSERT_GE(crossings.size(), 40u);
  // Whole periods, between crossings in the same direction (so that a slow drift of the force's
  // mean, which shifts alternate crossings either way, cancels).
  const std::size_t last = (crossings.size() - 1) / 2 * 2;
  const double measured = (crossings[last] - crossings[0]) / static_cast<double>(last / 2);
  EXPECT_NEAR(measured / period, 1.0, 1e-2);
  // The spheres spin together: w_0 = w_1 (equal torques), the contact sticks.
  EXPECT_NEAR(s.particles().wz[0], s.particles().wz[1], 1e-9 * std::abs(u / kRadius));
  EXPECT_EQ(measure(s).sliding_contacts, 0u);
}

// (b) A small sphere on a big one, both held but for the small sphere's tangential drive at the
// constant velocity u: the tangential spring grows by u dt a step, so |f_t| = k_t u t ramps at
// the fixed normal force f_n = k delta, until the slider takes over at mu f_n. Sliding starts
// within one step's load increment k_t u dt of |f_t| = mu |f_n|, and then |f_t| stays at the
// limit.
TEST(FrictionalPhysics, SlidingStartsWhenTheTangentialForceReachesMuTimesTheNormalForce) {
  ContactModel model;
  model.tangential = TangentialLaw::kLinearHistory;
  model.friction = 0.4;
  const double delta = 1e-3 * kRadius;
  Pair pr = pair(kRadius, 3 * kRadius, delta, model);
  System s(pr.particles, pr.cell, pr.options);
  const double k = pr.options.material.stiffness;
  const double kt = model.tangential_stiffness_ratio * k;
  const double fn = k * delta;
  const double limit = model.friction * fn;
  // About 200 steps to the limit.
  const double u = limit / (200 * kt * s.dt());
  const double increment = kt * u * s.dt();
  int first_slide = -1;
  double before = 0.0;
  for (int step = 1; step <= 400; ++step) {
    // Sphere 0 moves at u along y, sphere 1 is held, neither spins.
    hold(s, 0, {true, false, true}, true);
    hold(s, 1, {true, true, true}, true);
    Particles& p = s.mutable_particles();
    p.vy[0] = u - 0.5 * s.dt() * p.fy[0] * p.inv_mass[0];
    s.step();
    const double ft = tangential_force(s);
    const bool slides = s.sliding_contacts() == 1;
    if (slides && first_slide < 0) {
      first_slide = step;
      EXPECT_GE(before, limit - increment * 1.001);
      EXPECT_LT(before, limit * (1 + 1e-3));
    }
    if (!slides && first_slide < 0) {
      before = ft;
      EXPECT_NEAR(ft, increment * step, 1e-4 * limit) << step;  // the linear ramp k_t u t
    }
    if (first_slide > 0) {
      EXPECT_NEAR(ft, limit, 1e-3 * limit) << step;
    }
  }
  ASSERT_GT(first_slide, 0);
  EXPECT_NEAR(first_slide, 200, 2);
}

// (c) Two equal spheres held at a fixed overlap (centres fixed), rolling on each other without
// slip (w_0 = -w_1 = w z: the contact points move together, v_c = 0, the relative rotation
// w_0 - w_1 = 2 w is pure rolling). The rolling spring-dashpot-slider resists: its torque
// a_ij n x f_r on each sphere is bounded by mu_r |f_n| a_ij at every step (the slider holds it
// there while the initial spin is large), and its dashpot and slider bring the pair to rest.
// Mode of the rolling spring: xi_r' = 2 a_ij w, I w' = -a_ij k_r xi_r, so omega_r^2 =
// 2 a_ij^2 k_r / I; gamma_r is set for a damping ratio of 1/2, so after 40 periods of that mode
// the spin is below 1e-6 of its start.
TEST(FrictionalPhysics, RollingResistanceBoundsTheTorqueAndBringsTheRollingPairToRest) {
  const double delta = 1e-3 * kRadius;
  ContactModel model;
  model.tangential = TangentialLaw::kLinearHistory;
  model.friction = 0.5;
  model.rolling = RollingLaw::kSds;
  model.rolling_friction = 0.05;
  Pair pr = pair(kRadius, kRadius, delta, model);
  const double m = pr.particles.mass[0], inertia = 0.4 * m * kRadius * kRadius;
  const double a = 0.5 * kRadius;  // a_ij
  const double kr = 0.2 * pr.options.material.stiffness;
  const double omega_r = std::sqrt(2.0 * a * a * kr / inertia);
  pr.options.contact.rolling_stiffness = kr;
  // Damping ratio gamma_r a_ij^2 / I / omega_r = 1/2 (xi_r'' = -(2 a^2 / I)(k_r xi + gamma_r xi')).
  pr.options.contact.rolling_damping = 0.5 * 2.0 * omega_r * inertia / (2.0 * a * a);
  const double fn = pr.options.material.stiffness * delta;
  const double bound = model.rolling_friction * fn * a;
  // A spin whose rolling spring would need ten times the slider's limit.
  const double w0 = 10.0 * bound / (a * kr * a) * omega_r / 2.0;
  pr.particles.enable_rotation();
  pr.particles.wz[0] = w0;
  pr.particles.wz[1] = -w0;
  System s(pr.particles, pr.cell, pr.options);
  const auto steps = static_cast<int>(40 * 2 * std::numbers::pi / omega_r / s.dt());
  double largest = 0.0;
  int at_bound = 0;
  for (int k = 0; k < steps; ++k) {
    hold(s, 0, {true, true, true}, false);
    hold(s, 1, {true, true, true}, false);
    s.step();
    const double t = std::abs(s.particles().tz[0]);
    largest = std::max(largest, t);
    at_bound += t > (1 - 1e-9) * bound ? 1 : 0;
  }
  EXPECT_LE(largest, bound * (1 + 1e-12));
  EXPECT_GT(at_bound, 10);  // the slider held the torque at its bound for a while
  EXPECT_LT(std::abs(s.particles().wz[0]), 1e-6 * w0);
  EXPECT_LT(std::abs(s.particles().wz[1]), 1e-6 * w0);
  EXPECT_LT(rotational_kinetic_energy(s.particles()), 1e-12 * inertia * w0 * w0);
}

// The measured series on a sheared frictional packing: the rotational kinetic energy is
// sum 1/2 I w^2 by hand, the sliding fraction lies in [0, 1] and is not zero under shear, and the
// antisymmetric stress obeys its contract eps : A = (1/V) sum_i tau_i (the contact torques of the
// last force computation) to round-off, while a single contact's share f (x) d is not symmetric.
TEST(FrictionalPhysics, MeasuredSeriesAndTheContractOfTheAntisymmetricStress) {
  System packed = testing::packing(200, 0.66, 13);
  SystemOptions o;
  o.contact = testing::friction_and_rolling(0.3);
  System s(packed.particles(), packed.cell(), o);
  s.mutable_cell().set_strain_rates(Vec3(-2e-3, 1e-3, 1e-3) / (50 * s.dt()));
  s.run(2000);
  s.refresh();  // the torques of the present state, as measure() evaluates it
  const Measurements m = measure(s);
  const Particles& p = s.particles();
  double erot = 0.0;
  Vec3 torque = Vec3::Zero();
  double scale = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    const double inertia = 0.4 * p.mass[i] * p.radius[i] * p.radius[i];
    erot += 0.5 * inertia * (p.wx[i] * p.wx[i] + p.wy[i] * p.wy[i] + p.wz[i] * p.wz[i]);
    torque += Vec3(p.tx[i], p.ty[i], p.tz[i]);
    scale += std::abs(p.tx[i]) + std::abs(p.ty[i]) + std::abs(p.tz[i]);
  }
  EXPECT_GT(m.rotational_kinetic_energy, 0.0);
  EXPECT_NEAR(m.rotational_kinetic_energy, erot, 1e-12 * erot);
  EXPECT_GT(m.sliding_fraction, 0.0);
  EXPECT_LE(m.sliding_fraction, 1.0);
  EXPECT_EQ(m.sliding_contacts, s.sliding_contacts());
  const Mat3 A = m.stress.antisymmetric();
  EXPECT_EQ(A, antisymmetric_stress(s));
  const Vec3 axial(A(1, 2) - A(2, 1), A(2, 0) - A(0, 2), A(0, 1) - A(1, 0));
  const double volume = s.cell().volume();
  EXPECT_LT((axial - torque / volume).norm(), 1e-10 * scale / volume);
  // Not vacuous: the torques do not cancel in this unrelaxed state, and the symmetric part is
  // the ordinary stress.
  EXPECT_GT(torque.norm(), 1e-3 * scale / static_cast<double>(p.size()));
  EXPECT_GT(m.pressure, 0.0);
}

}  // namespace
}  // namespace demcal::dem
