#include "memory_estimate.hpp"

#include <algorithm>
#include <iostream>
#include <variant>

#include "demcal/common/memory.hpp"
#include "demcal/run/config_error.hpp"

namespace demcal::cli {

namespace {

// Per particle: the engine (state, neighbour list, the gas it starts from, sample buffers and
// measurement scratch) and a snapshot (ten doubles: position, velocity, force, radius). A kept
// snapshot is held about three times over: in the run's store, in the copy the store writes, and
// in the running test's record and its checkpoint copy. Fitted to the peak resident size of the
// tiny programme at N = 250, 1e4 and 3e4 (docs/config.md, "Memory").
constexpr std::uint64_t kEngineBytesPerParticle = 600;
constexpr std::uint64_t kSnapshotBytesPerParticle = 80;
constexpr std::uint64_t kCopiesPerSnapshot = 3;
// The executable, its libraries and the series columns, independent of N.
constexpr std::uint64_t kBaseBytes = std::uint64_t{40} << 20;

// The snapshots a test's record keeps (cli's TestObserver): every snapshot stage and volume
// fraction crossing, the end of every other stage unless a snapshot stage follows it, the end.
std::size_t snapshots_kept(const dem::TestPlan& p) {
  std::size_t n = 1;
  for (std::size_t k = 0; k < p.stages.size(); ++k) {
    const dem::Stage& st = p.stages[k];
    if (std::holds_alternative<dem::SnapshotStage>(st)) {
      ++n;
      continue;
    }
    if (const auto* s = std::get_if<dem::StrainStage>(&st)) {
      n += s->snapshot_at_nu.size();
    }
    const bool snapshot_next =
        k + 1 < p.stages.size() && std::holds_alternative<dem::SnapshotStage>(p.stages[k + 1]);
    if (!snapshot_next) {
      ++n;
    }
  }
  return n;
}

}  // namespace

MemoryEstimate estimate_simulation_memory(const run::SimulationConfig& config,
                                          const std::vector<dem::TestPlan>& plans, int slots) {
  const auto n = static_cast<std::uint64_t>(config.gas.count);
  const auto engines = static_cast<std::uint64_t>(
      std::clamp<std::size_t>(static_cast<std::size_t>(std::max(slots, 1)), 1, plans.size()));
  std::uint64_t kept = 0;
  for (const dem::TestPlan& p : plans) {
    kept += snapshots_kept(p);
  }
  const std::uint64_t per_particle =
      engines * (kEngineBytesPerParticle + 2 * kSnapshotBytesPerParticle) +
      kept * kCopiesPerSnapshot * kSnapshotBytesPerParticle;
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
  if (!available || estimate.bytes <= *available) {
    return;
  }
  const std::string what =
      source + ": the run needs about " + common::format_bytes(estimate.bytes) + " of memory (" +
      estimate.breakdown + "), more than the " + common::format_bytes(*available) + " available";
  if (force) {
    std::cerr << "demcal: warning: " << what << "; going on (--force)\n";
    return;
  }
  throw run::ConfigError(what +
                         "; use fewer particles or fewer --threads, or --force to try anyway");
}

}  // namespace demcal::cli
