#pragma once
// How T engine threads share the steps between two list builds: built from a finished neighbour
// list (a function of the list alone, so a deterministic run stays deterministic), read by the
// step phases (dem/src/step_phases.hpp).
//
// Thread t owns the contiguous index range t, [bounds[t], bounds[t + 1]), for every array: its
// kick-drift, its pairs' contact forces (the pairs listed at its particles, i in the range) and
// its halo sums. A reaction on a partner j beyond the range (j > i, so in a later range) goes to
// thread t's halo buffer, summed by the owner of j; the schedule lists, per range:
//   - halo_partners(t): the distinct partners beyond range t (what its halo holds);
//   - boundary_runs(t): the runs of range t that hold the earlier ranges' partners (what other
//     threads read, which its thread moves first);
//   - halo_free_runs(t): runs of particles whose partners all lie inside range t (their
//     reactions go in place, without a test per partner);
//   - early_range(t): a run of such particles whose contact forces its thread adds before it
//     waits for the later threads' boundary runs, sized to even out the work before that wait.
// The ranges are balanced by the costs below, in units of the force of one listed pair.
#include <cstddef>
#include <cstdint>
#include <span>
#include <utility>
#include <vector>

#include "demcal/dem/neighbor_list.hpp"

namespace demcal::dem {

class ThreadSchedule {
 public:
  // One range of no particles (nothing scheduled yet).
  ThreadSchedule() = default;
  ThreadSchedule(const NeighborList& list, std::size_t threads) { build(list, threads); }

  // The schedule of `threads` ranges (at least 1) for the list as it was last built.
  void build(const NeighborList& list, std::size_t threads);

  [[nodiscard]] std::size_t threads() const { return bounds_.size() - 1; }
  // The T + 1 bounds of the ranges (range t is [bounds[t], bounds[t + 1])), balanced: each range
  // costs about the same in a whole step, counting one per listed pair, kRangeParticleCost per
  // particle, kRangeCrossCost more per pair whose partner lies beyond the range and
  // kRangeHaloCost per partner that an earlier range hands to it. {0, n} for one thread.
  [[nodiscard]] const std::vector<std::size_t>& bounds() const { return bounds_; }
  [[nodiscard]] std::pair<std::size_t, std::size_t> range(std::size_t t) const {
    return {bounds_[t], bounds_[t + 1]};
  }
  // kKickDriftCost is the part of kRangeParticleCost that is the kick-drift.
  static constexpr double kRangeParticleCost = 1.5;
  static constexpr double kKickDriftCost = 0.5;
  static constexpr double kRangeCrossCost = 1.0;
  static constexpr double kRangeHaloCost = 1.25;

  // A sub-range [first, second) of range t whose particles have all their partners inside range
  // t: as many as make up, at the costs above, the difference between range t's kick-drift and
  // halo sums and the largest of any range (the most the later threads can take before their
  // boundary runs are moved). Empty for the range with the most such work and for one thread.
  [[nodiscard]] std::pair<std::size_t, std::size_t> early_range(std::size_t t) const {
    return {early_.at(2 * t), early_.at(2 * t + 1)};
  }
  // With T > 1: the distinct partners j beyond range t of its particles, ascending, for t < T.
  // None for one thread.
  [[nodiscard]] const std::vector<std::uint32_t>& halo_partners(std::size_t t) const {
    return halo_partners_.at(t);
  }
  // With T > 1: the runs [first, second) of range t, ascending, that hold the partners of the
  // earlier ranges' pairs (their halo partners, runs closer than kBoundaryGap merged), for
  // 0 < t < T. None for t = 0 and for one thread.
  [[nodiscard]] const std::vector<std::pair<std::size_t, std::size_t>>& boundary_runs(
      std::size_t t) const {
    return boundary_runs_.at(t);
  }
  static constexpr std::size_t kBoundaryGap = 64;
  // With T > 1: the runs [first, second) of range t, ascending, of at least kHaloFreeRun
  // particles whose partners all lie inside range t, for t < T - 1. None for one thread.
  [[nodiscard]] const std::vector<std::pair<std::size_t, std::size_t>>& halo_free_runs(
      std::size_t t) const {
    return halo_free_runs_.at(t);
  }
  static constexpr std::size_t kHaloFreeRun = 32;

  // Heap bytes held.
  [[nodiscard]] std::size_t bytes() const;

 private:
  std::vector<std::size_t> bounds_{0, 0};
  std::vector<std::size_t> early_{0, 0};  // two per range
  std::vector<std::vector<std::uint32_t>> halo_partners_;
  std::vector<std::vector<std::pair<std::size_t, std::size_t>>> boundary_runs_{{}};
  std::vector<std::vector<std::pair<std::size_t, std::size_t>>> halo_free_runs_{{}};
  std::vector<std::uint32_t> inbound_;  // scratch of balance()
  std::vector<std::uint8_t> reached_;   // scratch of balance()

  // The bounds and the halo partners of nt > 1 ranges.
  void balance(std::span<const std::uint32_t> offsets, std::span<const std::uint32_t> neighbors,
               std::size_t nt);
  void find_boundary_runs();
  // The early ranges and the halo-free runs.
  void find_inside_runs(std::span<const std::uint32_t> offsets,
                        std::span<const std::uint32_t> neighbors);
};

}  // namespace demcal::dem
