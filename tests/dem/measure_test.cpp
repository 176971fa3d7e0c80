// Measurements of small hand-computed configurations, and of a compressed random packing.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "demcal/dem/measure.hpp"
#include "helpers.hpp"

namespace demcal::dem {
namespace {

SystemOptions quiet(double k = 10.0) {
  SystemOptions o;
  o.material.stiffness = k;
  o.material.density = 1.0;
  o.material.damping = 0.0;
  o.material.background_damping = 0.0;
  o.dt = 1e-3;
  return o;
}

TEST(DeviatoricInvariant, ModeVectorsOfPhysicsSpec) {
  const double e = 0.1;
  EXPECT_NEAR(deviatoric_invariant_diagonal(Vec3(0, 0, 1) * e), e, 1e-15);                    // UNI
  EXPECT_NEAR(deviatoric_invariant_diagonal(Vec3(-1, 0, 1) * e), std::sqrt(3.0) * e, 1e-15);  // D2
  EXPECT_NEAR(deviatoric_invariant_diagonal(Vec3(-0.5, -0.5, 1) * e), 1.5 * e, 1e-15);        // D3
  EXPECT_NEAR(deviatoric_invariant_diagonal(Vec3(1, 1, 1) * e), 0.0, 1e-15);                  // ISO
  // Full tensor: pure shear xy = t has sqrt(3 J2) = sqrt(3) t.
  Mat3 a = Mat3::Zero();
  a(0, 1) = a(1, 0) = 0.2;
  EXPECT_NEAR(deviatoric_invariant(a), std::sqrt(3.0) * 0.2, 1e-15);
}

TEST(Measure, TwoSpheresAlongXByHand) {
  // Radii 1 and 2 at distance 2.5: overlap 0.5, force k * 0.5 = 5, branch length 2.5.
  const Vec3 L(20, 20, 20);
  Particles p;
  p.add(5.0, 7.0, 7.0, 1.0, 1.0);
  p.add(7.5, 7.0, 7.0, 2.0, 1.0);
  p.vy[0] = 0.3;  // kinetic stress m v v / V
  System s(std::move(p), PeriodicCell(L), quiet());
  const Measurements m = measure(s);
  const double V = 8000.0;
  EXPECT_NEAR(m.stress.contact(0, 0), 5.0 * 2.5 / V, 1e-15);
  EXPECT_NEAR(m.stress.contact(1, 1), 0.0, 1e-15);
  EXPECT_NEAR(m.stress.contact(0, 1), 0.0, 1e-15);
  const double m0 = 4.0 / 3.0 * std::numbers::pi;
  EXPECT_NEAR(m.stress.kinetic(1, 1), m0 * 0.09 / V, 1e-15);
  EXPECT_NEAR(m.pressure, (5.0 * 2.5 + m0 * 0.09) / V / 3.0, 1e-15);
  // p* = 2<r>/(3k) tr(sigma), <r> = 1.5
  EXPECT_NEAR(m.p_star, 2 * 1.5 / 30.0 * (5.0 * 2.5 + m0 * 0.09) / V, 1e-15);
  // Fabric (1/V) sum_p V_p sum_c n n: both particles see n n = e_x e_x.
  const double vp = 4.0 / 3.0 * std::numbers::pi * (1.0 + 8.0);
  EXPECT_NEAR(m.fabric(0, 0), vp / V, 1e-15);
  EXPECT_NEAR(m.fabric_trace, vp / V, 1e-15);
  EXPECT_NEAR(m.fabric_dev, vp / V, 1e-15);  // diag(1,0,0) has invariant 1
  EXPECT_NEAR(m.elastic_energy, 0.5 * 10.0 * 0.25, 1e-15);
  EXPECT_EQ(m.contacts, 1u);
  EXPECT_DOUBLE_EQ(m.coordination, 1.0);
  EXPECT_EQ(m.N4, 0u);
  EXPECT_DOUBLE_EQ(m.phi_r, 1.0);
  EXPECT_DOUBLE_EQ(m.C_star, 0.0);
  EXPECT_NEAR(m.mean_overlap, 0.5 / 1.5, 1e-15);
  EXPECT_NEAR(m.max_overlap, 0.5 / 1.5, 1e-15);
}

TEST(Measure, ObliquePairGivesShearStressAcrossTheBoundary) {
  // Two unit spheres at 45 degrees in the xy plane, separated through the x = 0 face.
  const Vec3 L(10, 10, 10);
  const double d = 1.6;
  Particles p;
  p.add(0.2, 3.0, 5.0, 1.0, 1.0);
  p.add(0.2 - d / std::sqrt(2.0) + 10.0, 3.0 - d / std::sqrt(2.0), 5.0, 1.0, 1.0);
  System s(std::move(p), PeriodicCell(L), quiet());
  const Measurements m = measure(s);
  const double f = 10.0 * 0.4;
  EXPECT_NEAR(m.stress.contact(0, 1), f * d * 0.5 / 1000.0, 1e-14);
  EXPECT_NEAR(m.stress.contact(0, 0), f * d * 0.5 / 1000.0, 1e-14);
  EXPECT_NEAR(m.stress.contact(2, 2), 0.0, 1e-15);
  EXPECT_NEAR(m.stress.contact(0, 1), m.stress.contact(1, 0), 1e-15);
  // Forces are equal and opposite, along the normal.
  EXPECT_NEAR(s.particles().fx[0], f / std::sqrt(2.0), 1e-12);
  EXPECT_NEAR(s.particles().fy[0], f / std::sqrt(2.0), 1e-12);
  EXPECT_NEAR(s.particles().fx[0] + s.particles().fx[1], 0.0, 1e-15);
}

TEST(Measure, RattlersCorrectedCoordinationAndRecursiveVariant) {
  // A centre sphere touching four spheres at tetrahedral directions, plus one free sphere.
  const Vec3 L(30, 30, 30);
  const Vec3 c(15, 15, 15);
  Particles p;
  p.add(c.x(), c.y(), c.z(), 1.0, 1.0);
  const Vec3 dirs[4] = {Vec3(1, 1, 1), Vec3(1, -1, -1), Vec3(-1, 1, -1), Vec3(-1, -1, 1)};
  for (const Vec3& dir : dirs) {
    const Vec3 x = c + 1.9 * dir.normalized();
    p.add(x.x(), x.y(), x.z(), 1.0, 1.0);
  }
  p.add(3.0, 3.0, 3.0, 1.0, 1.0);
  System s(std::move(p), PeriodicCell(L), quiet());
  const Measurements m = measure(s);
  EXPECT_EQ(m.contacts, 4u);
  EXPECT_DOUBLE_EQ(m.coordination, 8.0 / 6.0);
  EXPECT_EQ(m.N4, 1u);
  EXPECT_EQ(m.M4, 4u);
  EXPECT_DOUBLE_EQ(m.C_star, 4.0);
  EXPECT_DOUBLE_EQ(m.phi_r, 5.0 / 6.0);
  EXPECT_DOUBLE_EQ(m.C, 4.0 / 6.0);
  EXPECT_NEAR(m.C, m.C_star * (1.0 - m.phi_r), 1e-15);
  // Recursively, the centre loses its rattler partners and becomes a rattler too.
  EXPECT_DOUBLE_EQ(m.phi_r_recursive, 1.0);
  // Tetrahedral contacts: sum of n n over four directions is (4/3) I, so the fabric is isotropic.
  EXPECT_NEAR(m.fabric_dev / m.fabric_trace, 0.0, 1e-14);
  // Newton's third law: the forces sum to zero.
  double fx = 0, fy = 0, fz = 0;
  for (std::size_t i = 0; i < 6; ++i) {
    fx += s.particles().fx[i];
    fy += s.particles().fy[i];
    fz += s.particles().fz[i];
  }
  EXPECT_NEAR(fx, 0.0, 1e-14);
  EXPECT_NEAR(fy, 0.0, 1e-14);
  EXPECT_NEAR(fz, 0.0, 1e-14);
}

TEST(Measure, IsotropicCompressionGivesEqualDiagonalStresses) {
  System s = testing::packing(800, 0.72, 9);
  s.run(20000);  // relax at fixed volume
  const Measurements m = measure(s);
  ASSERT_GT(m.pressure, 0.0);
  const Mat3 sig = m.stress.total();
  // Finite-size noise of a random packing of N = 800: a few per cent of P.
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(sig(k, k) / m.pressure, 1.0, 0.08) << k;
  for (int a = 0; a < 3; ++a)
    for (int b = a + 1; b < 3; ++b) EXPECT_NEAR(sig(a, b) / m.pressure, 0.0, 0.05);
  EXPECT_LT(m.stress_ratio, 0.1);
  // Jammed: C* above the isostatic 6, most particles carry load.
  EXPECT_GT(m.C_star, 6.0);
  EXPECT_LT(m.phi_r, 0.2);
  EXPECT_NEAR(m.C, m.C_star * (1.0 - m.phi_r), 1e-12);
}

TEST(Measure, GasHasNoContactStress) {
  GasOptions g;
  g.count = 300;
  Gas gas = random_gas(g);
  System s(std::move(gas.particles), gas.cell, SystemOptions{});
  const Measurements m = measure(s);
  EXPECT_EQ(m.contacts, 0u);
  EXPECT_EQ(m.p_star, 0.0);
  EXPECT_DOUBLE_EQ(m.phi_r, 1.0);
  EXPECT_NEAR(m.nu, 0.3, 1e-12);
}

TEST(Determinism, SameSeedGivesBitwiseSameTrajectory) {
  auto run = [](std::uint64_t seed) {
    System s = testing::packing(300, 0.66, seed, 3.0, 3e-3);
    s.mutable_cell().set_strain_rates(
        Vec3(-1, 0, 1) * 1e-3 / time_step_limits(s.material(), s.r_min()).contact_time_smallest);
    s.run(3000);
    return s.particles();
  };
  const Particles a = run(4), b = run(4), c = run(5);
  EXPECT_EQ(a.x, b.x);
  EXPECT_EQ(a.vz, b.vz);
  EXPECT_EQ(a.fy, b.fy);
  EXPECT_NE(a.x, c.x);
}

}  // namespace
}  // namespace demcal::dem

namespace demcal::dem {
namespace {

// The threaded engine: forces agree with the serial engine to round-off, and a given thread
// count reproduces its own trajectory bit for bit.
TEST(Threads, ForcesMatchSerialAndTrajectoryIsReproducibleForAThreadCount) {
  const System base = testing::packing(300, 0.70, 8);
  SystemOptions two;
  two.threads = 2;
  const System s1 = System::restore(base.particles(), base.cell(), SystemOptions{}, 0.0, 0);
  System a = System::restore(base.particles(), base.cell(), two, 0.0, 0);
  a.refresh();
  System s1r = s1;
  s1r.refresh();
  double fmax = 0.0;
  for (double f : s1r.particles().fx) fmax = std::max(fmax, std::abs(f));
  for (std::size_t i = 0; i < a.particles().size(); ++i)
    EXPECT_NEAR(a.particles().fx[i], s1r.particles().fx[i], 1e-12 * fmax) << i;
  System b = a;
  const double rate = 1e-3 / time_step_limits(a.material(), a.r_min()).contact_time_smallest;
  a.mutable_cell().set_strain_rates(Vec3(-1, 0, 1) * rate);
  b.mutable_cell().set_strain_rates(Vec3(-1, 0, 1) * rate);
  a.run(1500);
  b.run(1500);
  EXPECT_EQ(a.particles().x, b.particles().x);
  EXPECT_EQ(a.particles().vy, b.particles().vy);
  EXPECT_EQ(a.neighbor_list().builds(), b.neighbor_list().builds());
}

}  // namespace
}  // namespace demcal::dem

namespace demcal::dem {
namespace {

// System::run(n) gives the second half kick of each step in the next step's kick-drift pass and,
// with threads, keeps one parallel region between list builds: its contract is the state of n
// calls of step(), bit for bit. Checked while the box deforms (the cell is advanced on copies in
// the threads), with list builds and sorts inside the calls (a sort moves the particle arrays), in
// calls of several lengths, on 1, 2 and 3 threads.
TEST(Determinism, RunOfNStepsIsBitwiseNCallsOfStep) {
  const System base = testing::packing(400, 0.68, 6, 3.0, 3e-3);
  const double rate = 2e-3 / time_step_limits(base.material(), base.r_min()).contact_time_smallest;
  for (int threads : {1, 2, 3}) {
    SystemOptions o;
    o.threads = threads;
    o.sort_every = 97;
    o.skin_fraction = 0.05;  // thin, for rebuilds between the sorts despite the extra skins
    System a = System::restore(base.particles(), base.cell(), o, base.time(), base.steps());
    a.mutable_cell().set_strain_rates(Vec3(-2, 1, 1) * rate);
    System b = a;
    for (int k = 0; k < 1200; ++k) a.step();
    for (std::int64_t n : {1, 2, 331, 5, 600, 261}) b.run(n);
    SCOPED_TRACE(threads);
    ASSERT_EQ(b.steps(), base.steps() + 1200);
    EXPECT_EQ(a.time(), b.time());
    EXPECT_EQ(a.cell().lengths(), b.cell().lengths());
    EXPECT_GT(a.neighbor_list().builds(), 12 + 1200 / 97);  // rebuilds as well as sorts
    // and extra skins, carried over the sorts' permutations
    EXPECT_GT(std::count_if(a.neighbor_list().extra_skins().begin(),
                            a.neighbor_list().extra_skins().end(), [](float e) { return e > 0; }),
              0);
    EXPECT_EQ(a.neighbor_list().builds(), b.neighbor_list().builds());
    const Particles& p = a.particles();
    const Particles& q = b.particles();
    // Every array, the radii for the same sorts.
    for (auto array :
         {&Particles::radius, &Particles::x, &Particles::y, &Particles::z, &Particles::vx,
          &Particles::vy, &Particles::vz, &Particles::fx, &Particles::fy, &Particles::fz})
      EXPECT_EQ(p.*array, q.*array);
  }
}

}  // namespace
}  // namespace demcal::dem
