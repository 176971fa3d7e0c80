// DEM engine throughput in particle-steps per second, single thread, for the paper's system
// (physics-spec section 1, SI values, dt = t_c/50 of the smallest pair):
//   BM_StepJammed/N: a packing compressed to nu = 0.70 (about 7 contacts per particle);
//   BM_StepGas/N:    the random gas at nu = 0.3.
// Run: build/release/bench/bench_dem --benchmark_counters_tabular=true
// BM_StepJammed/N/threads runs the engine with `threads` OpenMP threads (SystemOptions::threads).
// The counter "particle_steps/s" is the figure to report.
#include <benchmark/benchmark.h>

#include <map>
#include <memory>

#include "demcal/dem/generate.hpp"
#include "demcal/dem/measure.hpp"
#include "demcal/dem/system.hpp"

namespace {

using demcal::dem::System;

std::unique_ptr<System> make_gas(std::size_t n) {
  demcal::dem::GasOptions g;
  g.count = n;
  g.seed = 1;
  demcal::dem::Gas gas = demcal::dem::random_gas(g);
  return std::make_unique<System>(std::move(gas.particles), gas.cell, demcal::dem::SystemOptions{});
}

// Compresses a gas to nu = 0.70 quickly, then relaxes briefly at fixed volume. Cached per N so
// the repetitions of a benchmark share the set-up.
const System& jammed(std::size_t n) {
  static std::map<std::size_t, std::unique_ptr<System>> cache;
  auto& s = cache[n];
  if (!s) {
    s = make_gas(n);
    const double tc =
        demcal::dem::time_step_limits(s->material(), s->r_min()).contact_time_smallest;
    s->mutable_cell().set_strain_rates(demcal::dem::Vec3::Constant(-2e-3 / tc / 3.0));
    while (demcal::dem::volume_fraction(s->particles(), s->cell()) < 0.70) s->run(10);
    s->mutable_cell().set_strain_rates(demcal::dem::Vec3::Zero());
    s->run(5000);
  }
  return *s;
}

void report(benchmark::State& state, const System& s) {
  const double ps =
      static_cast<double>(state.iterations()) * static_cast<double>(s.particles().size());
  state.counters["particle_steps/s"] = benchmark::Counter(ps, benchmark::Counter::kIsRate);
  const auto m = demcal::dem::measure(s);
  state.counters["nu"] = m.nu;
  state.counters["M/N"] = m.coordination;
  state.counters["pairs/N"] = static_cast<double>(s.neighbor_list().pair_count()) /
                              static_cast<double>(s.particles().size());
  state.counters["builds"] = static_cast<double>(s.neighbor_list().builds());
}

void BM_StepJammed(benchmark::State& state) {
  demcal::dem::SystemOptions o;
  o.threads = static_cast<int>(state.range(1));
  const System& j = jammed(static_cast<std::size_t>(state.range(0)));
  System s = System::restore(j.particles(), j.cell(), o, j.time(), j.steps());
  for (auto _ : state) s.step();
  report(state, s);
}

void BM_StepGas(benchmark::State& state) {
  auto s = make_gas(static_cast<std::size_t>(state.range(0)));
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
  for (auto _ : state) s->step();
  report(state, *s);
}

BENCHMARK(BM_StepJammed)
    ->ArgNames({"N", "threads"})
    ->Args({9261, 1})
    ->Args({9261, 2})
    ->Unit(benchmark::kMicrosecond)
    ->MinTime(2.0)
    ->UseRealTime();
BENCHMARK(BM_StepGas)->Arg(9261)->Unit(benchmark::kMicrosecond)->MinTime(2.0);

}  // namespace

BENCHMARK_MAIN();
