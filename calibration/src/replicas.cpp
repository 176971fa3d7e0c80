// Replicas: each seed's tests fitted alone, and the spread of the values (docs/calibration.md).
#include <algorithm>
#include <cmath>
#include <limits>

#include "fit_blocks.hpp"

namespace demcal::calibration::detail {

namespace dc = demcal::constitutive;

std::map<std::uint64_t, std::vector<std::size_t>> Replicas(const records::RunRecord& run) {
  std::map<std::uint64_t, std::vector<std::size_t>> out;
  for (std::size_t i = 0; i < run.tests.size(); ++i) {
    const auto it = run.tests[i].numbers.find("seed");
    // A seed is an unsigned 64-bit integer; any other number belongs to no replica.
    if (it != run.tests[i].numbers.end() && it->second >= 0.0 && it->second < 0x1p64 &&
        std::floor(it->second) == it->second) {
      out[static_cast<std::uint64_t>(it->second)].push_back(i);
    }
  }
  return out;
}

ReplicaSpread FitReplicas(const records::RunRecord& run,
                          const std::map<std::uint64_t, std::vector<std::size_t>>& replicas,
                          const CalibrationOptions& options, const dc::ModelParameters& initial,
                          const dc::ModelParameters& pooled) {
  ReplicaSpread spread;
  std::vector<dc::ModelParameters> fits;
  for (const auto& [seed, tests] : replicas) {
    // The run's header without its tests and checkpoint (copying the run would copy every
    // snapshot for each replica).
    records::RunRecord one;
    static_cast<records::RunHeader&>(one) = run;
    for (const std::size_t i : tests) {
      one.tests.push_back(run.tests[i]);
    }
    try {
      fits.push_back(CalibrateOnce(one, options, initial).parameters);
      spread.seeds.push_back(seed);
    } catch (const std::exception& e) {
      spread.failed.push_back("seed " + std::to_string(seed) + ": " + e.what());
    }
  }
  for (const auto& p : pooled.parameters()) {
    const bool everywhere = !p.fixed && std::all_of(fits.begin(), fits.end(), [&](const auto& f) {
      const int k = f.Index(p.name);
      return k >= 0 && !f.parameters()[static_cast<std::size_t>(k)].fixed;
    });
    if (everywhere) {
      spread.parameters.push_back(p.name);
    }
  }
  for (const auto& f : fits) {
    std::vector<double> v;
    for (const auto& name : spread.parameters) {
      v.push_back(f.value(name));
    }
    spread.values.push_back(std::move(v));
  }
  const std::size_t n = fits.size();
  for (std::size_t j = 0; j < spread.parameters.size(); ++j) {
    double sum = 0.0;
    for (const auto& v : spread.values) {
      sum += v[j];
    }
    const double mean = n > 0 ? sum / static_cast<double>(n) : 0.0;
    double ss = 0.0;
    for (const auto& v : spread.values) {
      ss += (v[j] - mean) * (v[j] - mean);
    }
    spread.mean.push_back(mean);
    spread.std_dev.push_back(n > 1 ? std::sqrt(ss / static_cast<double>(n - 1))
                                   : std::numeric_limits<double>::quiet_NaN());
  }
  return spread;
}

}  // namespace demcal::calibration::detail
