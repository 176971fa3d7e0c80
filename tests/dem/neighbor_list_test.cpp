// Contact detection: the Verlet/cell lists against a brute-force O(N^2) search.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <set>

#include "demcal/dem/generate.hpp"
#include "demcal/dem/system.hpp"
#include "demcal/dem/thread_schedule.hpp"
#include "helpers.hpp"

namespace demcal::dem {
namespace {

// The distinct partners in [lo, hi) of the pairs that list l holds at particles below `before`,
// counted by brute force.
double partners_reached(const NeighborList& l, std::size_t before, std::size_t lo, std::size_t hi) {
  std::set<std::uint32_t> r;
  for (std::size_t q = 0; q < l.offsets()[before]; ++q)
    if (l.neighbors()[q] >= lo && l.neighbors()[q] < hi) r.insert(l.neighbors()[q]);
  return static_cast<double>(r.size());
}

// Particles at independent uniform random positions (overlaps allowed): a dense, disordered test
// bed for detection at any polydispersity. A tiny stiffness keeps forces negligible, so particles
// fly ballistically through each other and contacts open and close all the time.
System ghost_packing(std::size_t n, double nu, double w, std::uint64_t seed, double speed) {
  Random rng(seed);
  RadiusDistribution d;
  d.width_ratio = w;
  Particles p;
  double solid = 0.0;
  std::vector<double> r(n);
  for (double& ri : r) {
    ri = rng.uniform(d.r_min(), d.r_max());
    solid += sphere_volume(ri);
  }
  const double L = std::cbrt(solid / nu);
  for (double ri : r) p.add(rng.uniform() * L, rng.uniform() * L, rng.uniform() * L, ri, 2000.0);
  for (std::size_t i = 0; i < n; ++i) {
    p.vx[i] = speed * rng.uniform(-1, 1);
    p.vy[i] = speed * rng.uniform(-1, 1);
    p.vz[i] = speed * rng.uniform(-1, 1);
  }
  SystemOptions o;
  o.material.stiffness = 1e-6;
  o.material.damping = 0.0;
  o.material.background_damping = 0.0;
  o.dt = 1e-4;
  return System(std::move(p), PeriodicCell(Vec3::Constant(L)), o);
}

// A packing of 3000 ghost particles (nu = 0.5, radii in [1, 2]) in the engine's spatial order,
// with a neighbour list of the system's skin to build on it.
struct SortedPacking {
  explicit SortedPacking(std::uint64_t seed)
      : s(ghost_packing(3000, 0.5, 2.0, seed, 0.0)),
        p(s.particles()),
        nl(s.neighbor_list().skin()) {
    p.permute(nl.spatial_order(p, s.cell()));
  }
  // The list built with this many threads, and its schedule for them.
  const ThreadSchedule& build(int threads) {
    nl.build(p, s.cell(), threads, schedule.bounds());
    schedule.build(nl, static_cast<std::size_t>(threads));
    return schedule;
  }
  System s;
  Particles p;
  NeighborList nl;
  ThreadSchedule schedule;
};

TEST(NeighborList, AgreesWithBruteForceOnDenseRandomPackings) {
  for (double w : {1.0, 3.0, 5.0}) {
    for (double nu : {0.3, 0.6}) {
      const System s = ghost_packing(800, nu, w, 17, 0.0);
      const auto brute = testing::brute_force_contacts(s.particles(), s.cell());
      ASSERT_GT(brute.size(), 100u);
      EXPECT_EQ(testing::engine_contacts(s), brute) << "w = " << w << ", nu = " << nu;
    }
  }
}

// The list itself, not only the contacts: for every i exactly the j > i with minimum-image
// distance below r_i + r_j + skin, in increasing order. One sphere of radius 1 among 3000 of
// radius 0.05 has about 700 partners, more than the build's 256-entry staging buffer holds.
TEST(NeighborList, ListsEveryPairWithinReachInOrderAlsoForVeryManyPartners) {
  Random rng(23);
  const double L = 6.0;
  Particles p;
  p.add(0.5 * L, 0.5 * L, 0.5 * L, 1.0, 1.0);
  for (int k = 0; k < 3000; ++k) {
    // Half of the small ones crowd around the big one, half fill the box.
    const double c = k % 2 == 0 ? 1.4 : 0.5 * L;
    p.add(0.5 * L + rng.uniform(-c, c), 0.5 * L + rng.uniform(-c, c), 0.5 * L + rng.uniform(-c, c),
          0.05, 1.0);
  }
  const PeriodicCell cell(Vec3::Constant(L));
  const double skin = 0.02;
  NeighborList nl(skin);
  nl.build(p, cell);
  const std::size_t n = p.size();
  std::size_t most = 0;
  for (std::size_t i = 0; i < n; ++i) {
    std::vector<std::uint32_t> expected;
    for (std::size_t j = i + 1; j < n; ++j) {
      const Vec3 d = cell.minimum_image(Vec3(p.x[i] - p.x[j], p.y[i] - p.y[j], p.z[i] - p.z[j]));
      const double reach = p.radius[i] + p.radius[j] + skin;
      if (d.squaredNorm() < reach * reach) expected.push_back(static_cast<std::uint32_t>(j));
    }
    const std::vector<std::uint32_t> listed(nl.neighbors().begin() + nl.offsets()[i],
                                            nl.neighbors().begin() + nl.offsets()[i + 1]);
    ASSERT_EQ(listed, expected) << "particle " << i;
    most = std::max(most, expected.size());
  }
  EXPECT_GT(most, 256u);
}

// A build on T threads gives the serial list, and its schedule for each of the thread ranges the
// distinct partners beyond it, which the engine's halo exchange visits: taken here from the
// serial list by their definition.
TEST(ThreadSchedule, ParallelBuildGivesTheSerialListAndEachRangesPartnersBeyondIt) {
  const System s = ghost_packing(1500, 0.5, 3.0, 29, 0.0);
  NeighborList serial(s.neighbor_list().skin()), parallel(s.neighbor_list().skin());
  serial.build(s.particles(), s.cell());
  const std::size_t n = s.particles().size();
  EXPECT_EQ(ThreadSchedule(serial, 1).bounds(), (std::vector<std::size_t>{0, n}));
  ThreadSchedule schedule;
  // Each thread count twice: the second build searches the ranges the first one balanced (and
  // the third searches those balanced for another thread count, which it must ignore).
  for (int threads : {2, 2, 3, 3, 7, 7}) {
    parallel.build(s.particles(), s.cell(), threads, schedule.bounds());
    schedule.build(parallel, static_cast<std::size_t>(threads));
    ASSERT_EQ(parallel.offsets(), serial.offsets());
    ASSERT_EQ(parallel.neighbors(), serial.neighbors());
    ASSERT_EQ(parallel.firsts(), serial.firsts());
    ASSERT_EQ(parallel.contact_distances(), serial.contact_distances());
    const auto nt = static_cast<std::size_t>(threads);
    const std::vector<std::size_t>& bounds = schedule.bounds();
    ASSERT_EQ(bounds.size(), nt + 1);
    EXPECT_EQ(bounds.front(), 0u);
    EXPECT_EQ(bounds.back(), n);
    EXPECT_TRUE(std::is_sorted(bounds.begin(), bounds.end()));
    std::size_t handed = 0;
    for (std::size_t t = 0; t < nt; ++t) {
      const std::size_t lo = bounds[t], hi = bounds[t + 1];
      std::set<std::uint32_t> beyond;
      for (std::size_t q = serial.offsets()[lo]; q < serial.offsets()[hi]; ++q)
        if (serial.neighbors()[q] >= hi) beyond.insert(serial.neighbors()[q]);
      const std::vector<std::uint32_t> expected(beyond.begin(), beyond.end());
      EXPECT_EQ(schedule.halo_partners(t), expected) << "T = " << threads << ", range " << t;
      handed += expected.size();
    }
    EXPECT_GT(handed, 0u) << "T = " << threads;
    // The boundary runs of range t: ascending, disjoint runs inside the range, separated by at
    // least kBoundaryGap, each beginning and ending at a particle that some pair of an earlier
    // range reaches, and together holding every such particle.
    EXPECT_TRUE(schedule.boundary_runs(0).empty());
    for (std::size_t t = 1; t < nt; ++t) {
      const std::size_t lo = bounds[t], hi = bounds[t + 1];
      std::set<std::uint32_t> read;
      for (std::size_t q = 0; q < serial.offsets()[lo]; ++q) {
        const std::uint32_t j = serial.neighbors()[q];
        if (j >= lo && j < hi) read.insert(j);
      }
      const auto& runs = schedule.boundary_runs(t);
      std::size_t covered = 0, end = 0;
      for (std::size_t r = 0; r < runs.size(); ++r) {
        const auto [a, b] = runs[r];
        ASSERT_TRUE(lo <= a && a < b && b <= hi) << "T = " << threads << ", range " << t;
        if (r > 0) {
          EXPECT_GE(a, end + ThreadSchedule::kBoundaryGap);
        }
        EXPECT_EQ(read.count(static_cast<std::uint32_t>(a)), 1u);
        EXPECT_EQ(read.count(static_cast<std::uint32_t>(b - 1)), 1u);
        for (std::uint32_t j : read) covered += j >= a && j < b;
        end = b;
      }
      EXPECT_EQ(covered, read.size()) << "T = " << threads << ", range " << t;
      EXPECT_FALSE(runs.empty()) << "T = " << threads << ", range " << t;
    }
  }
}

// The thread ranges balance their work over a step: range t costs its pairs, kRangeParticleCost
// per particle, kRangeCrossCost per pair reaching beyond it and kRangeHaloCost per partner that
// the pairs of earlier ranges reach in it (each counted here from the list by brute force), and
// ends where that first reaches the average cost of the ranges after it (their cross pairs left
// out, every partner beyond them of the pairs before them counted as their halo). In the
// engine's spatial order the pairs that wrap across the periodic boundary between the first and
// the last slab are listed at the first slab, so of two ranges the first must hold fewer
// particles than the second.
TEST(ThreadSchedule, ThreadRangesBalanceTheirPairsParticlesAndPairsReachingBeyond) {
  SortedPacking sp(41);
  const std::size_t n = sp.p.size();
  for (int threads : {2, 3, 5}) {
    const ThreadSchedule& ts = sp.build(threads);
    const NeighborList& nl = sp.nl;
    const std::vector<std::uint32_t>& off = nl.offsets();
    const std::vector<std::uint32_t>& nb = nl.neighbors();
    auto cost = [&](std::size_t a, std::size_t b) {
      return static_cast<double>(off[b] - off[a]) +
             ThreadSchedule::kRangeParticleCost * static_cast<double>(b - a);
    };
    auto cross = [&](std::size_t a, std::size_t b) {
      double c = 0.0;
      for (std::size_t q = off[a]; q < off[b]; ++q) c += nb[q] >= b ? 1.0 : 0.0;
      return c;
    };
    const std::vector<std::size_t>& bounds = ts.bounds();
    const auto nt = static_cast<std::size_t>(threads);
    for (std::size_t t = 0; t + 1 < nt; ++t) {
      const std::size_t a = bounds[t], b = bounds[t + 1];
      const auto later = static_cast<double>(nt - t - 1);
      auto mine = [&](std::size_t e) {
        return cost(a, e) + ThreadSchedule::kRangeCrossCost * cross(a, e) +
               ThreadSchedule::kRangeHaloCost * partners_reached(nl, a, a, e);
      };
      auto rest = [&](std::size_t e) {
        return (cost(e, n) + ThreadSchedule::kRangeHaloCost * partners_reached(nl, e, e, n)) /
               later;
      };
      ASSERT_GT(b, a) << "T = " << threads << ", range " << t;
      EXPECT_GE(mine(b), rest(b)) << "T = " << threads << ", range " << t;
      EXPECT_LT(mine(b - 1), rest(b - 1)) << "T = " << threads << ", range " << t;
    }
    if (threads == 2) {
      EXPECT_LT(bounds[1], n / 2);
    }
  }
}

// The halo-free runs of range t < T - 1 (pairs the engine adds without testing each partner
// against the range): exactly the maximal runs of at least kHaloFreeRun particles whose partners
// all lie inside the range, taken here from the list by their definition; none for the last range
// and after a serial build.
TEST(ThreadSchedule, HaloFreeRunsAreTheLongRunsOfParticlesWithAllPartnersInsideTheirRange) {
  SortedPacking sp(47);
  EXPECT_TRUE(sp.build(1).halo_free_runs(0).empty());
  for (int threads : {2, 3, 5}) {
    const ThreadSchedule& ts = sp.build(threads);
    const NeighborList& nl = sp.nl;
    // Whether every partner of particle i lies below hi.
    auto inside = [&nl](std::size_t i, std::size_t hi) {
      for (std::size_t q = nl.offsets()[i]; q < nl.offsets()[i + 1]; ++q)
        if (nl.neighbors()[q] >= hi) return false;
      return true;
    };
    const std::size_t last = ts.bounds().size() - 2;
    std::size_t covered = 0;
    for (std::size_t t = 0; t <= last; ++t) {
      SCOPED_TRACE("T = " + std::to_string(threads) + ", range " + std::to_string(t));
      const std::size_t lo = ts.bounds()[t], hi = ts.bounds()[t + 1];
      std::vector<std::pair<std::size_t, std::size_t>> expected;
      for (std::size_t i = lo, start = lo; t < last && i <= hi; ++i) {
        if (i < hi && inside(i, hi)) continue;
        if (i - start >= ThreadSchedule::kHaloFreeRun) expected.emplace_back(start, i);
        start = i + 1;
      }
      EXPECT_EQ(ts.halo_free_runs(t), expected);
      for (const auto& [a, b] : expected) covered += nl.offsets()[b] - nl.offsets()[a];
    }
    // The runs hold a good part of the pairs (the middle of each slab but the last).
    EXPECT_GT(covered, nl.offsets()[ts.bounds()[last]] / 4) << "T = " << threads;
  }
}

// The early ranges (contact forces a thread adds before it waits for the others' moved
// particles): inside their thread range, of particles whose partners all lie in that range (so
// that they read nothing another thread moves), and as long as the criterion says: work (pairs
// and kRangeParticleCost - kKickDriftCost per particle) just up to the difference between the
// range's work before that wait (kKickDriftCost per particle, kRangeHaloCost per partner handed to
// it by an earlier range) and the most of any range, unless the run of such particles ends first.
TEST(ThreadSchedule, EarlyRangesHoldOnlyPairsInsideTheirRangeAndMakeUpTheWorkBeforeTheWait) {
  SortedPacking sp(43);
  EXPECT_EQ(sp.build(1).early_range(0), (std::pair<std::size_t, std::size_t>{0, 0}));
  for (int threads : {2, 3, 5}) {
    const ThreadSchedule& ts = sp.build(threads);
    const NeighborList& nl = sp.nl;
    const std::vector<std::uint32_t>& off = nl.offsets();
    const std::vector<std::uint32_t>& nb = nl.neighbors();
    const std::vector<std::size_t>& bounds = ts.bounds();
    const auto nt = static_cast<std::size_t>(threads);
    std::vector<double> before(nt);
    for (std::size_t t = 0; t < nt; ++t) {
      before[t] = ThreadSchedule::kKickDriftCost * static_cast<double>(bounds[t + 1] - bounds[t]) +
                  ThreadSchedule::kRangeHaloCost *
                      partners_reached(nl, bounds[t], bounds[t], bounds[t + 1]);
    }
    const double most = *std::max_element(before.begin(), before.end());
    std::size_t nonempty = 0;
    for (std::size_t t = 0; t < nt; ++t) {
      SCOPED_TRACE("T = " + std::to_string(threads) + ", range " + std::to_string(t));
      const auto [e0, e1] = ts.early_range(t);
      const std::size_t lo = bounds[t], hi = bounds[t + 1];
      ASSERT_LE(lo, e0);
      ASSERT_LE(e0, e1);
      ASSERT_LE(e1, hi);
      for (std::size_t q = off[e0]; q < off[e1]; ++q) EXPECT_LT(nb[q], hi);
      auto work = [&](std::size_t e) {
        return static_cast<double>(off[e] - off[e0]) +
               (ThreadSchedule::kRangeParticleCost - ThreadSchedule::kKickDriftCost) *
                   static_cast<double>(e - e0);
      };
      if (before[t] == most) {
        EXPECT_EQ(e0, e1);
      }
      if (e1 > e0) {
        ++nonempty;
        EXPECT_LT(work(e1 - 1), most - before[t]);
        // Stopped by the criterion, or by a particle with a partner beyond the range.
        const bool ends_run = e1 == hi || (off[e1 + 1] > off[e1] && nb[off[e1 + 1] - 1] >= hi);
        EXPECT_TRUE(work(e1) >= most - before[t] || ends_run);
      }
    }
    EXPECT_GT(nonempty, 0u);
  }
}

// The sort's order is a stack of cell layers across the longest box axis (here y), rows along
// the middle one (z) within a layer: the layer, then the row, never decrease along the order.
TEST(NeighborList, SpatialOrderStacksCellLayersAcrossTheLongestAxis) {
  Random rng(31);
  const Vec3 L(4.0, 9.0, 6.0);
  Particles p;
  for (int k = 0; k < 4000; ++k)
    p.add(rng.uniform() * L.x(), rng.uniform() * L.y(), rng.uniform() * L.z(),
          rng.uniform(0.05, 0.1), 1.0);
  const PeriodicCell cell(L);
  const double skin = 0.04;
  NeighborList nl(skin);
  const std::vector<std::size_t> order = nl.spatial_order(p, cell);
  ASSERT_EQ(order.size(), p.size());
  EXPECT_EQ(std::set<std::size_t>(order.begin(), order.end()).size(), p.size());
  double r_max = 0.0;
  for (double r : p.radius) r_max = std::max(r_max, r);
  // The cells of the list: as many per axis as fit, at least 2 r_max + skin wide.
  auto cell_of = [&](double x, double l) {
    const int nc = static_cast<int>(l / (2.0 * r_max + skin));
    return std::min(nc - 1, static_cast<int>(x / l * nc));
  };
  for (std::size_t k = 1; k < order.size(); ++k) {
    const std::size_t a = order[k - 1], b = order[k];
    const std::pair<int, int> before{cell_of(p.y[a], L.y()), cell_of(p.z[a], L.z())};
    const std::pair<int, int> after{cell_of(p.y[b], L.y()), cell_of(p.z[b], L.z())};
    ASSERT_LE(before, after) << "at position " << k << " of the order";
  }
}

TEST(NeighborList, StaysCorrectWhileParticlesMoveAndTheBoxDeformsByAFactorTwo) {
  for (double w : {1.0, 3.0, 5.0}) {
    // Each particle moves ~0.01 <r> per step; the box doubles along x and halves along z in 600
    // steps, so both parts of the rebuild criterion are exercised.
    System s = ghost_packing(600, 0.25, w, 23, 1e-3 * 0.01 / 1e-4);
    const double steps = 600;
    s.mutable_cell().set_strain_rates(Vec3(std::log(2.0), 0.0, -std::log(2.0)) / (steps * s.dt()));
    const Vec3 L0 = s.cell().lengths();
    for (int k = 0; k < steps; ++k) {
      s.step();
      if (k % 5 == 0) {
        ASSERT_EQ(testing::engine_contacts(s),
                  testing::brute_force_contacts(s.particles(), s.cell()))
            << "w = " << w << ", step " << k;
      }
    }
    EXPECT_NEAR(s.cell().lengths().x() / L0.x(), 2.0, 1e-9);
    EXPECT_NEAR(s.cell().lengths().z() / L0.z(), 0.5, 1e-9);
    // The criterion triggers rebuilds but not on every step.
    EXPECT_GT(s.neighbor_list().builds(), 5u);
    EXPECT_LT(s.neighbor_list().builds(), 300u);
  }
}

// Extra skins: a few small particles (like rattlers) ten times faster than the rest, in a deforming
// box. Every contact
// must be found at every step (the rebuild criterion with each particle's own skin), a rebuilt
// list must hold exactly the pairs within (r_i + e_i) + (r_j + e_j) + skin, the extra skins must
// respect their caps, and they must save builds: the fast few no longer set the interval. Equal
// spheres get none (e_i <= r_max - r_i = 0: the cells leave no room).
TEST(NeighborList, ExtraSkinsOfFastParticlesKeepEveryContactAndSaveBuilds) {
  for (double w : {1.0, 3.0, 5.0}) {
    System base = ghost_packing(500, 0.3, w, 29, 0.02);
    Particles& q = base.mutable_particles();
    std::vector<double> sorted = q.radius;
    std::sort(sorted.begin(), sorted.end());
    for (std::size_t i = 0; i < q.size(); ++i) {
      if (q.radius[i] > sorted[q.size() / 20]) continue;  // the smallest 5 %: fast
      q.vx[i] *= 10.0;
      q.vy[i] *= 10.0;
      q.vz[i] *= 10.0;
    }
    base.mutable_cell().set_strain_rates(Vec3(0.2, 0.0, -0.2));
    SystemOptions one_skin = base.options();
    one_skin.skin_growth = 0.0;
    System grown = base;
    System plain = System::restore(base.particles(), base.cell(), one_skin, 0.0, 0);
    plain.mutable_cell().set_strain_rates(base.cell().strain_rates());
    ASSERT_GT(grown.options().skin_growth, 0.0);
    for (int k = 0; k < 400; ++k) {
      grown.step();
      plain.step();
      ASSERT_EQ(testing::engine_contacts(grown),
                testing::brute_force_contacts(grown.particles(), grown.cell()))
          << "w = " << w << ", step " << k;
    }
    SCOPED_TRACE(w);
    EXPECT_GT(plain.neighbor_list().builds(), 20u);
    if (w == 1.0) {
      EXPECT_EQ(grown.neighbor_list().builds(), plain.neighbor_list().builds());
      for (float e : grown.neighbor_list().extra_skins()) ASSERT_EQ(e, 0.0f);
      continue;
    }
    EXPECT_LT(static_cast<double>(grown.neighbor_list().builds()),
              0.5 * static_cast<double>(plain.neighbor_list().builds()));

    // A build from here: its list against the brute-force one, with the extra skins it set.
    NeighborList nl = grown.neighbor_list();
    const Particles& p = grown.particles();
    nl.build(p, grown.cell());
    const std::vector<float>& e = nl.extra_skins();
    ASSERT_EQ(e.size(), p.size());
    const double r_max = *std::max_element(p.radius.begin(), p.radius.end());
    const double skin = nl.skin();
    std::size_t extra = 0;
    for (std::size_t i = 0; i < p.size(); ++i) {
      EXPECT_GE(e[i], 0.0f);
      EXPECT_LE(p.radius[i] + e[i], r_max) << i;
      EXPECT_LE(e[i], (NeighborList::kMaxHalfSkin - 1.0) * 0.5 * skin) << i;
      extra += e[i] > 0.0f;
    }
    EXPECT_GT(extra, 0u);
    for (std::size_t i = 0; i < p.size(); ++i) {
      std::vector<std::uint32_t> expected;
      for (std::size_t j = i + 1; j < p.size(); ++j) {
        const Vec3 d =
            grown.cell().minimum_image(Vec3(p.x[i] - p.x[j], p.y[i] - p.y[j], p.z[i] - p.z[j]));
        const double reach = (p.radius[i] + e[i]) + (p.radius[j] + e[j]) + skin;
        if (d.squaredNorm() < reach * reach) expected.push_back(static_cast<std::uint32_t>(j));
      }
      const std::vector<std::uint32_t> listed(nl.neighbors().begin() + nl.offsets()[i],
                                              nl.neighbors().begin() + nl.offsets()[i + 1]);
      ASSERT_EQ(listed, expected) << "particle " << i;
    }
  }
}

TEST(NeighborList, DetectsContactsThroughEveryFaceAndCornerBeforeAndAfterDeformation) {
  const Vec3 L(20.0, 24.0, 28.0);
  for (int a = -1; a <= 1; ++a)
    for (int b = -1; b <= 1; ++b)
      for (int c = -1; c <= 1; ++c) {
        const Vec3 dir(a, b, c);
        if (dir.isZero()) continue;
        // Particle 0 close to the face / edge / corner that dir points at, particle 1 just across
        // it: a separation of 1.8 for two unit spheres (overlap 0.2).
        const Vec3 x0 = 0.5 * L + dir.cwiseProduct(0.5 * L - Vec3::Constant(0.3));
        const Vec3 sep = 1.8 * dir.normalized();
        PeriodicCell cell(L);
        Vec3 x1 = x0 + sep;
        for (int k = 0; k < 3; ++k) x1[k] = cell.wrap(x1[k], k);
        Particles p;
        p.add(x0.x(), x0.y(), x0.z(), 1.0, 1.0);
        p.add(x1.x(), x1.y(), x1.z(), 1.0, 1.0);
        SystemOptions o;
        o.material.stiffness = 1e-9;  // no motion from forces
        o.material.damping = 0.0;
        o.material.background_damping = 0.0;
        o.dt = 1e-3;
        o.sort_every = 0;  // the normal's sign is checked for particle 0 against particle 1
        System s(std::move(p), cell, o);
        double seen = -1.0;
        auto check = [&](const Vec3& expected_sep) {
          int n = 0;
          for_each_contact(s.particles(), s.cell(), s.neighbor_list(), [&](const Contact& ct) {
            ++n;
            seen = ct.distance;
            // n points from j = 1 to i = 0, i.e. against sep.
            EXPECT_NEAR(
                ct.nx * expected_sep.x() + ct.ny * expected_sep.y() + ct.nz * expected_sep.z(),
                -expected_sep.norm(), 1e-9);
          });
          EXPECT_EQ(n, 1) << dir.transpose();
          EXPECT_NEAR(seen, expected_sep.norm(), 1e-9) << dir.transpose();
        };
        check(sep);
        // Deform: x stretched by 1.05, y unchanged, z compressed by 0.5. The pair moves affinely;
        // shrink it back into contact range by scaling only the separation we expect.
        const Vec3 stretch(1.05, 1.0, 0.5);
        s.mutable_cell().set_strain_rates(stretch.array().log().matrix() / (1000 * s.dt()));
        s.run(1000);
        const Vec3 sep_after = sep.cwiseProduct(stretch);
        if (sep_after.norm() < 2.0) {
          check(sep_after);
        } else {
          EXPECT_TRUE(testing::engine_contacts(s).empty());
        }
      }
}

TEST(NeighborList, RefusesBoxesTooSmallForMinimumImage) {
  Particles p;
  p.add(0.5, 0.5, 0.5, 1.0, 1.0);
  p.add(2.5, 2.5, 2.5, 1.0, 1.0);
  SystemOptions o;
  o.dt = 1e-3;
  o.material.background_damping = 0.0;
  EXPECT_THROW(System(std::move(p), PeriodicCell(Vec3::Constant(4.0)), o), std::runtime_error);
}

}  // namespace
}  // namespace demcal::dem
