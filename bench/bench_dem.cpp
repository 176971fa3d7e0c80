// DEM engine throughput in particle-steps per second for the paper's system (docs/theory.md,
// "Contact law and integration", SI values, dt = t_c/50 of the smallest pair):
//   BM_StepJammed/N/threads: a packing compressed to nu = 0.70 (about 7.2 contacts per particle),
//                            on `threads` OpenMP threads (SystemOptions::threads);
//   BM_StepJammedFriction/N/rolling: the same packing with the serial frictional path, Coulomb
//                            friction mu = 0.5 (k_t = 2/7 k), and with rolling:1 also rolling
//                            resistance (sds), at the frictionless run's dt;
//   BM_StepGas/N:            the random gas at nu = 0.3;
//   BM_StepTiled/N:          the jammed 1000-particle packing tiled k^3 times (N = 1e3 .. 1e6),
//                            for the cost per particle-step against N.
// Run: build/release/bench/bench_dem --benchmark_counters_tabular=true
// The counter "particle_steps/s" is the figure to report; "B/N" is the engine's heap memory per
// particle without the neighbour list, "list_B/N" that of the neighbour list. Each iteration is
// one System::run() of kSteps steps, as the protocols take the steps between two samples (the
// time column is per iteration).
#include <benchmark/benchmark.h>

#include <cstdint>
#include <map>
#include <memory>

#include "packings.hpp"

namespace {

using demcal::dem::System;

constexpr std::int64_t kSteps = 10;

// The jammed packing of n particles, built once per n and shared by the benchmarks.
const System& jammed(std::size_t n) {
  static std::map<std::size_t, std::unique_ptr<System>> cache;
  auto& s = cache[n];
  if (!s) s = demcal::bench::make_jammed(n);
  return *s;
}

void report(benchmark::State& state, const System& s) {
  const auto n = static_cast<double>(s.particles().size());
  const double ps = static_cast<double>(state.iterations() * kSteps) * n;
  state.counters["particle_steps/s"] = benchmark::Counter(ps, benchmark::Counter::kIsRate);
  const auto m = demcal::dem::measure(s);
  state.counters["nu"] = m.nu;
  state.counters["M/N"] = m.coordination;
  state.counters["pairs/N"] = static_cast<double>(s.neighbor_list().pair_count()) / n;
  state.counters["builds"] = static_cast<double>(s.neighbor_list().builds());
  state.counters["B/N"] = static_cast<double>(s.state_bytes()) / n;
  state.counters["list_B/N"] = static_cast<double>(s.list_bytes()) / n;
}

void BM_StepJammed(benchmark::State& state) {
  demcal::dem::SystemOptions o;
  o.threads = static_cast<int>(state.range(1));
  const System& j = jammed(static_cast<std::size_t>(state.range(0)));
  System s = System::restore(j.particles(), j.cell(), o, j.time(), j.steps());
  for (auto _ : state) s.run(kSteps);
  report(state, s);
}

void BM_StepJammedFriction(benchmark::State& state) {
  demcal::dem::SystemOptions o;
  o.contact.tangential = demcal::dem::TangentialLaw::kLinearHistory;
  o.contact.friction = 0.5;
  if (state.range(1) != 0) {
    o.contact.rolling = demcal::dem::RollingLaw::kSds;
    o.contact.rolling_stiffness = 0.2 * o.material.stiffness;
    o.contact.rolling_damping = 0.1 * o.material.damping;
    o.contact.rolling_friction = 0.05;
  }
  const System& j = jammed(static_cast<std::size_t>(state.range(0)));
  o.dt = j.dt();
  System s(j.particles(), j.cell(), o);
  s.set_time(j.time(), j.steps());
  s.run(100);  // the springs loaded
  for (auto _ : state) s.run(kSteps);
  report(state, s);
  state.counters["sliding"] = demcal::dem::measure(s).sliding_fraction;
}

void BM_StepGas(benchmark::State& state) {
  auto s = demcal::bench::make_gas(static_cast<std::size_t>(state.range(0)));
  // A gas at rest never moves; give it thermal motion of about 1 % of <r> per 100 steps.
  auto& p = s->mutable_particles();
  demcal::dem::Random rng(3);
  const double v = 1e-5 / s->dt();
  for (std::size_t i = 0; i < p.size(); ++i) {
    p.vx[i] = v * rng.uniform(-1, 1);
    p.vy[i] = v * rng.uniform(-1, 1);
    p.vz[i] = v * rng.uniform(-1, 1);
  }
  s->refresh();
  for (auto _ : state) s->run(kSteps);
  report(state, *s);
}

void BM_StepTiled(benchmark::State& state) {
  const auto k = static_cast<int>(state.range(0));
  System s = demcal::bench::tile(jammed(1000), k, demcal::dem::SystemOptions{});
  for (auto _ : state) s.run(kSteps);
  report(state, s);
}

BENCHMARK(BM_StepJammed)
    ->ArgNames({"N", "threads"})
    ->Args({9261, 1})
    ->Args({9261, 2})
    ->Unit(benchmark::kMicrosecond)
    ->MinTime(2.0)
    ->UseRealTime();
BENCHMARK(BM_StepJammedFriction)
    ->ArgNames({"N", "rolling"})
    ->Args({9261, 0})
    ->Args({9261, 1})
    ->Unit(benchmark::kMicrosecond)
    ->MinTime(2.0)
    ->UseRealTime();
BENCHMARK(BM_StepGas)->Arg(9261)->Unit(benchmark::kMicrosecond)->MinTime(2.0);
// k = 1, 2, 3, 5, 10: N = 1000, 8000, 27000, 125000, 1000000.
BENCHMARK(BM_StepTiled)
    ->ArgName("k")
    ->Arg(1)
    ->Arg(2)
    ->Arg(3)
    ->Arg(5)
    ->Arg(10)
    ->Unit(benchmark::kMillisecond)
    ->MinTime(2.0)
    ->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
