#pragma once
// Summaries of per-round figures for the benchmarks that run codes in turn (bench_interleaved,
// bench_lammps_state).
#include <algorithm>
#include <vector>

namespace demcal::bench {

// The median of the rounds' values (the upper one of the middle two for an even count).
inline double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace demcal::bench
