// Engine ratios that this kind of machine's speed drift cannot fake. A shared VM changes the speed
// of the same binary by up to 1.7x within minutes, so two figures taken one after the other
// compare the moments as much as the code. Here the engines to compare run in turn, in blocks of
// about 0.1 s, in one process, for many rounds; a ratio is taken within each round and the median
// over the rounds is reported (with the range), along with each engine's median throughput.
//
//   bench_interleaved threads [T] [rounds]   jammed N = 9261: T threads (default 2) against one;
//                                            for T = 2 also two independent half-size systems
//                                            at once, one per core: the ceiling without sharing,
//                                            and two full-size ones: what two busy cores give
//                                            at the same working set per core
//   bench_interleaved scaling [rounds]       the tiled N = 1e3 .. 1e6 (as BM_StepTiled): cost per
//                                            particle-step against that of N = 1e3, in blocks of
//                                            at least 300 steps (12 s at N = 1e6)
//
// Throughput is particle-steps per second of wall time, list builds and sorts included.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <omp.h>

#include "packings.hpp"
#include "rounds.hpp"

namespace {

using demcal::bench::median;
using demcal::dem::System;
using demcal::dem::SystemOptions;

// Steps per block: about 0.1 s at 3e7 particle-steps/s, and at least min_steps.
int block_steps(const System& s, int min_steps = 1) {
  return std::max(min_steps, static_cast<int>(3e6 / static_cast<double>(s.particles().size())));
}

// Particle-steps per second of one block of steps of s (at least min_steps of them).
double block(System& s, int min_steps = 1) {
  const int steps = block_steps(s, min_steps);
  const auto t0 = std::chrono::steady_clock::now();
  s.run(steps);
  const std::chrono::duration<double> dt = std::chrono::steady_clock::now() - t0;
  return static_cast<double>(s.particles().size()) * steps / dt.count();
}

// Particle-steps per second of one block of each of a and b at once, one per core (two
// independent serial engines: what two cores give without any data shared between them).
double side_by_side(System& a, System& b) {
  const int steps = block_steps(a);
  const auto t0 = std::chrono::steady_clock::now();
#pragma omp parallel num_threads(2)
  {
    System& s = omp_get_thread_num() == 0 ? a : b;
    s.run(steps);
  }
  const std::chrono::duration<double> dt = std::chrono::steady_clock::now() - t0;
  return static_cast<double>(a.particles().size() + b.particles().size()) * steps / dt.count();
}

// Runs the blocks in turn for `rounds` rounds; prints each one's median throughput and the median
// (min-max) over rounds of its ratio to the first block's throughput (speed), or of the first's
// to its (cost).
void compare(const std::vector<std::function<double()>>& blocks,
             const std::vector<std::string>& names, int rounds, bool cost_ratio) {
  const std::size_t m = blocks.size();
  std::vector<std::vector<double>> rate(m), ratio(m);
  for (int r = 0; r < rounds; ++r) {
    std::vector<double> here(m);
    for (std::size_t e = 0; e < m; ++e) here[e] = blocks[e]();
    for (std::size_t e = 0; e < m; ++e) {
      rate[e].push_back(here[e]);
      ratio[e].push_back(cost_ratio ? here[0] / here[e] : here[e] / here[0]);
    }
    std::fprintf(stderr, "\rround %d of %d", r + 1, rounds);
  }
  std::fprintf(stderr, "\n");
  std::printf("%-40s %16s %14s %s\n", "engine", "particle_steps/s",
              cost_ratio ? "cost / first" : "speed / first", "(range over rounds)");
  for (std::size_t e = 0; e < m; ++e) {
    const auto [lo, hi] = std::minmax_element(ratio[e].begin(), ratio[e].end());
    std::printf("%-40s %16.3g %14.2f (%.2f-%.2f)\n", names[e].c_str(), median(rate[e]),
                median(ratio[e]), *lo, *hi);
  }
}

// The fewest steps per block of the scaling comparison: more than the interval between two list
// builds on these packings (about 250 steps) and a third of that between two sorts (1000), so
// that a block at every N pays the builds, the sorts and the one final half kick per call in
// about the proportion of a long run. With 3e6 / N steps alone a block at N = 1e6 was three
// steps: no build, and a final kick for every third step.
constexpr int kScalingMinSteps = 300;

int usage() {
  std::fprintf(stderr,
               "usage: bench_interleaved threads [T >= 2] [rounds >= 1]\n"
               "       bench_interleaved scaling [rounds >= 1]\n");
  return 2;
}

// The positive integer argv[k], or fallback when absent; 0 when it is not a positive integer.
int positive(int argc, char** argv, int k, int fallback) {
  if (k >= argc) return fallback;
  char* end = nullptr;
  const long v = std::strtol(argv[k], &end, 10);
  return (*end == '\0' && v > 0 && v < 100000) ? static_cast<int>(v) : 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) return usage();
  const std::string mode = argv[1];
  std::vector<std::unique_ptr<System>> engines;
  std::vector<std::function<double()>> blocks;
  std::vector<std::string> names;
  if (mode == "threads") {
    const int threads = positive(argc, argv, 2, 2);
    const int rounds = positive(argc, argv, 3, 40);
    if (threads < 2 || rounds < 1 || argc > 4) return usage();
    const auto jammed = demcal::bench::make_jammed(9261);
    for (int t : {1, threads}) {
      SystemOptions o;
      o.threads = t;
      engines.push_back(std::make_unique<System>(System::restore(
          jammed->particles(), jammed->cell(), o, jammed->time(), jammed->steps())));
      blocks.emplace_back([&s = *engines.back()] { return block(s); });
      names.push_back("jammed 9261, " + std::to_string(t) + (t == 1 ? " thread" : " threads"));
    }
    if (threads == 2) {
      // The ceiling: two jammed systems of half the size, each on its own core.
      const auto half = demcal::bench::make_jammed(4631);
      for (int k = 0; k < 2; ++k)
        engines.push_back(std::make_unique<System>(System::restore(
            half->particles(), half->cell(), SystemOptions{}, half->time(), half->steps())));
      blocks.emplace_back([&a = *engines[2], &b = *engines[3]] { return side_by_side(a, b); });
      names.push_back("two jammed 4631 at once, 1 thread each");
      // Two copies of the full system, each on its own core: the halves above gain from their
      // smaller working set as well; these show what running both cores costs by itself.
      for (int k = 0; k < 2; ++k)
        engines.push_back(std::make_unique<System>(
            System::restore(jammed->particles(), jammed->cell(), SystemOptions{}, jammed->time(),
                            jammed->steps())));
      blocks.emplace_back([&a = *engines[4], &b = *engines[5]] { return side_by_side(a, b); });
      names.push_back("two jammed 9261 at once, 1 thread each");
    }
    compare(blocks, names, rounds, false);
  } else if (mode == "scaling") {
    const int rounds = positive(argc, argv, 2, 12);
    if (rounds < 1 || argc > 3) return usage();
    const auto jammed = demcal::bench::make_jammed(1000);
    for (int k : {1, 2, 3, 5, 10}) {
      engines.push_back(std::make_unique<System>(demcal::bench::tile(*jammed, k, SystemOptions{})));
      blocks.emplace_back([&s = *engines.back()] { return block(s, kScalingMinSteps); });
      names.push_back("tiled N = " + std::to_string(engines.back()->particles().size()));
    }
    compare(blocks, names, rounds, true);
  } else {
    return usage();
  }
  return 0;
}
