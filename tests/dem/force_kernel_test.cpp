// The engine's force kernel (dem/src/kernels.cpp) against the generic contact loop, and the
// invariances that bitwise resume and the threaded engine rely on.
#include <gtest/gtest.h>

#include <limits>
#include <utility>

#include "demcal/dem/contact_loop.hpp"
#include "helpers.hpp"

namespace demcal::dem {
namespace {

// Forces summed independently of the kernel's loop: for_each_contact() visits only touching pairs
// and evaluates the engine's own law object (System::law()), each reaction added pair by pair.
std::vector<Vec3> loop_forces(const System& s) {
  const Particles& p = s.particles();
  std::vector<Vec3> f(p.size());
  const double gb = s.material().background_damping;
  for (std::size_t i = 0; i < p.size(); ++i) f[i] = -gb * Vec3(p.vx[i], p.vy[i], p.vz[i]);
  const LinearSpringDashpot& law = s.law();
  for_each_contact(p, s.cell(), s.neighbor_list(), [&](const Contact& c) {
    const Vec3 a = law(c.overlap, c.overlap_rate) * Vec3(c.nx, c.ny, c.nz);
    f[c.i] += a;
    f[c.j] -= a;
  });
  return f;
}

// A dense packing with thermal velocities, in a deforming box, with the given options.
System state(const SystemOptions& o) {
  System base = testing::packing(400, 0.72, 11);
  Particles p = base.particles();
  Random rng(5);
  const double v = 1e-4 * base.r_mean() / base.dt();
  for (std::size_t i = 0; i < p.size(); ++i) {
    p.vx[i] = v * rng.uniform(-1, 1);
    p.vy[i] = v * rng.uniform(-1, 1);
    p.vz[i] = v * rng.uniform(-1, 1);
  }
  PeriodicCell cell = base.cell();
  cell.set_strain_rates(Vec3(-0.3, 0.1, 0.2) / base.dt() * 1e-5);
  System s(std::move(p), cell, o);  // computes the forces
  return s;
}

double max_force(const Particles& p) {
  double m = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i)
    m = std::max(m, Vec3(p.fx[i], p.fy[i], p.fz[i]).norm());
  return m;
}

// The two forms of the kernel's sums (SystemOptions::masked_sums_from_pairs): with a branch at
// each new first particle, and restarted by a bit mask.
constexpr std::uint32_t kAlwaysMasked = 0;
constexpr std::uint32_t kNeverMasked = std::numeric_limits<std::uint32_t>::max();

TEST(ForceKernel, AgreesWithTheContactLoopWithAndWithoutClipping) {
  for (const auto& [clip, masked] : {std::pair{false, kNeverMasked},
                                     {true, kNeverMasked},
                                     {false, kAlwaysMasked},
                                     {true, kAlwaysMasked}}) {
    SystemOptions o;
    o.material.clip_attraction = clip;
    o.masked_sums_from_pairs = masked;
    o.material.damping = 5.0;  // strong dashpot: some total normal forces are attractive
    const System s = state(o);
    const auto ref = loop_forces(s);
    const Particles& p = s.particles();
    const double scale = max_force(p);
    ASSERT_GT(scale, 0.0);
    // There must be listed pairs out of contact, or the masking would go untested.
    ASSERT_GT(s.neighbor_list().pair_count(), measure(s).contacts + 100);
    for (std::size_t i = 0; i < p.size(); ++i)
      EXPECT_LT((Vec3(p.fx[i], p.fy[i], p.fz[i]) - ref[i]).norm(), 1e-12 * scale)
          << "particle " << i << (clip ? " (clipped)" : "") << ", masked from " << masked;
  }
}

// The masked sums add the same terms in the same order as the branch, so forces, and with them
// whole trajectories, must be bitwise the same, serial and threaded (halo partners), for lists
// whose particles have no pairs (the last ones of a half list) and whose sums span chunks.
TEST(ForceKernel, MaskedSumsGiveBitwiseTheForcesOfTheBranch) {
  for (int threads : {1, 2, 3}) {
    SystemOptions branch, masked;
    branch.threads = masked.threads = threads;
    branch.masked_sums_from_pairs = kNeverMasked;
    masked.masked_sums_from_pairs = kAlwaysMasked;
    System a = state(branch), b = state(masked);
    ASSERT_GT(a.neighbor_list().pair_count(), 1000u);  // several 256-pair chunks per thread
    EXPECT_EQ(a.particles().fx, b.particles().fx) << "threads " << threads;
    EXPECT_EQ(a.particles().fy, b.particles().fy) << "threads " << threads;
    EXPECT_EQ(a.particles().fz, b.particles().fz) << "threads " << threads;
    a.run(200);
    b.run(200);
    EXPECT_EQ(a.particles().x, b.particles().x) << "threads " << threads;
    EXPECT_EQ(a.particles().vy, b.particles().vy) << "threads " << threads;
  }
}

TEST(ForceKernel, ForcesDoNotDependOnTheSkinBitwise) {
  // A larger skin lists more non-touching pairs; they must add exact zeros, or a resumed run
  // (whose list was built at another step) would differ in the last bit.
  SystemOptions thin, thick;
  thin.skin_fraction = 0.1;
  thick.skin_fraction = 1.2;
  const System a = state(thin), b = state(thick);
  ASSERT_GT(b.neighbor_list().pair_count(), a.neighbor_list().pair_count() + 500);
  EXPECT_EQ(a.particles().fx, b.particles().fx);
  EXPECT_EQ(a.particles().fy, b.particles().fy);
  EXPECT_EQ(a.particles().fz, b.particles().fz);
}

TEST(ForceKernel, ThreadedEngineMatchesTheSerialOneToRoundOffAndItselfBitwise) {
  SystemOptions one, two;
  two.threads = 2;
  System a = state(one), b = state(two), c = state(two);
  const double scale = max_force(a.particles());
  for (std::size_t i = 0; i < a.particles().size(); ++i) {
    const Particles& p = a.particles();
    const Particles& q = b.particles();
    EXPECT_LT(Vec3(p.fx[i] - q.fx[i], p.fy[i] - q.fy[i], p.fz[i] - q.fz[i]).norm(), 1e-12 * scale);
  }
  // The threaded list build gives exactly the serial list.
  EXPECT_EQ(a.neighbor_list().neighbors(), b.neighbor_list().neighbors());
  EXPECT_EQ(a.neighbor_list().offsets(), b.neighbor_list().offsets());
  b.run(100);
  c.run(100);
  EXPECT_EQ(b.particles().x, c.particles().x);
  EXPECT_EQ(b.particles().vz, c.particles().vz);
}

// With T threads, thread t puts the reactions on partners owned by later threads into its halo
// buffer, and every thread adds the halos of all earlier threads to its particles and kicks them.
// Forces and trajectories must match the serial engine to round-off for any T (a dropped halo or
// a missing second kick would differ by whole contact forces), and the halos must be left zero
// for the next step (else forces would drift away from the serial ones step by step).
TEST(ForceKernel, EveryThreadCountMatchesTheSerialEngineOverManySteps) {
  System serial = state(SystemOptions{});
  serial.run(300);
  const double r = serial.r_mean();
  for (int t : {3, 4, 7}) {
    SystemOptions o;
    o.threads = t;
    System s = state(o);
    s.run(300);
    ASSERT_EQ(s.neighbor_list().builds(), serial.neighbor_list().builds()) << "threads " << t;
    const Particles& p = serial.particles();
    const Particles& q = s.particles();
    double worst = 0.0;
    for (std::size_t i = 0; i < p.size(); ++i)
      worst = std::max(worst, Vec3(p.x[i] - q.x[i], p.y[i] - q.y[i], p.z[i] - q.z[i]).norm());
    EXPECT_LT(worst, 1e-9 * r) << "threads " << t;
    System u = state(o);
    u.run(300);
    EXPECT_EQ(q.x, u.particles().x) << "threads " << t << ": not reproducible";
    EXPECT_EQ(q.vy, u.particles().vy) << "threads " << t << ": not reproducible";
  }
}

// Velocity Verlet: a step's two half kicks give v' = v + (dt/2)(f + f')/m for every particle,
// f the forces before the step and f' after it. The threaded engine kicks each range after the
// halo exchange: a particle left out (one with no pairs of its own, the tail of a range) or kicked
// before its force is complete would differ by a whole contact force.
TEST(ForceKernel, EveryParticleGetsBothHalfKicksOfItsForces) {
  for (int threads : {1, 2}) {
    SystemOptions o;
    o.threads = threads;
    System s = state(o);
    const Particles before = s.particles();
    s.step();
    const Particles& p = s.particles();
    const double h = 0.5 * s.dt();
    // The last particle lists no pairs of its own (a half list's partners have larger indices).
    ASSERT_EQ(s.neighbor_list().offsets()[p.size()], s.neighbor_list().offsets()[p.size() - 1]);
    for (std::size_t i = 0; i < p.size(); ++i) {
      const Vec3 f0(before.fx[i], before.fy[i], before.fz[i]), f1(p.fx[i], p.fy[i], p.fz[i]);
      const Vec3 v0(before.vx[i], before.vy[i], before.vz[i]), v1(p.vx[i], p.vy[i], p.vz[i]);
      const Vec3 kicks = h * before.inv_mass[i] * (f0 + f1);
      ASSERT_GT(kicks.norm(), 0.0);
      EXPECT_LT((v1 - v0 - kicks).norm(), 1e-13 * (v0.norm() + kicks.norm()))
          << "threads " << threads << ", particle " << i;
    }
  }
}

TEST(ForceKernel, FirstsNameTheFirstParticleOfEveryPair) {
  const System s = state(SystemOptions{});
  const auto& nl = s.neighbor_list();
  ASSERT_EQ(nl.firsts().size(), nl.neighbors().size());
  for (std::size_t i = 0; i + 1 < nl.offsets().size(); ++i)
    for (std::uint32_t k = nl.offsets()[i]; k < nl.offsets()[i + 1]; ++k) {
      ASSERT_EQ(nl.firsts()[k], i);
      ASSERT_GT(nl.neighbors()[k], i);
    }
}

}  // namespace
}  // namespace demcal::dem
