#include "memory_estimate.hpp"

#include <algorithm>
#include <iostream>
#include <variant>

#include "demcal/common/memory.hpp"
#include "errors.hpp"

namespace demcal::cli {

namespace {

// The engine's state and neighbour list take 165-195 B per particle (docs/benchmarks.md); with the
// gas it starts from, the sample buffers and the measurement scratch, 400 B bounds it.
constexpr std::uint64_t kEngineBytesPerParticle = 400;
// A snapshot: ten doubles per particle (position, velocity, force, radius).
constexpr std::uint64_t kSnapshotBytesPerParticle = 80;
// The executable, its libraries and the series columns, independent of N.
constexpr std::uint64_t kBaseBytes = std::uint64_t{64} << 20;

std::size_t snapshots_kept(const std::vector<dem::TestPlan>& plans) {
  std::size_t n = 0;
  for (const dem::TestPlan& p : plans)
    for (const dem::Stage& st : p.stages) {
      if (std::holds_alternative<dem::SnapshotStage>(st)) ++n;
      if (const auto* s = std::get_if<dem::StrainStage>(&st)) n += s->snapshot_at_nu.size();
    }
  return n;
}

}  // namespace

MemoryEstimate estimate_simulation_memory(const SimulationConfig& config,
                                          const std::vector<dem::TestPlan>& plans, int slots) {
  const auto n = static_cast<std::uint64_t>(config.gas.count);
  const auto engines = static_cast<std::uint64_t>(
      std::clamp<std::size_t>(static_cast<std::size_t>(std::max(slots, 1)), 1, plans.size()));
  const auto kept = static_cast<std::uint64_t>(snapshots_kept(plans));
  const std::uint64_t per_particle =
      engines * (kEngineBytesPerParticle + 2 * kSnapshotBytesPerParticle) +
      kept * 2 * kSnapshotBytesPerParticle;
  MemoryEstimate e;
  e.bytes = kBaseBytes + n * per_particle;
  e.breakdown = "particles.count = " + std::to_string(n) + ": " + std::to_string(engines) +
                (engines == 1 ? " engine" : " engines at once") + ", " + std::to_string(kept) +
                " snapshots kept";
  return e;
}

void check_simulation_memory(const MemoryEstimate& estimate, const std::string& source,
                             bool force) {
  const auto available = common::available_memory();
  if (!available || estimate.bytes <= *available) return;
  const std::string what =
      source + ": the run needs about " + common::format_bytes(estimate.bytes) + " of memory (" +
      estimate.breakdown + "), more than the " + common::format_bytes(*available) + " available";
  if (force) {
    std::cerr << "demcal: warning: " << what << "; going on (--force)\n";
    return;
  }
  throw ConfigError(what + "; use fewer particles or fewer --threads, or --force to try anyway");
}

}  // namespace demcal::cli
