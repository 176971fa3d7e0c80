#pragma once
// Verlet neighbour list built from cell lists, with a skin.
//
// The list is a half list (each pair once, j > i) in compressed-row form: the neighbours of i are
// neighbors[offsets[i] .. offsets[i+1]), and firsts[k] is the i of pair k. A pair is listed when
// its minimum-image distance is below r_i + r_j + skin at build time.
//
// Rebuild criterion (exact bound, also under box deformation): let s be fractional coordinates,
// u_i = (s_i - s_i,build) * L the non-affine displacement since the build expressed in the current
// box, and lambda_min = min_k L_k / L_k,build the smallest stretch of the box since the build. For
// a pair not in the list, |d0| >= r_i + r_j + skin at build; now |d| >= lambda_min |d0| - |u_i| -
// |u_j|. It cannot be in contact while
//     2 max|u| + max(0, 1 - lambda_min) (2 r_max + skin) < skin,
// so the list is rebuilt as soon as that fails. Any polydispersity is handled, since the bound uses
// r_max.
#include <array>
#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

#include "demcal/dem/cell.hpp"
#include "demcal/dem/particles.hpp"

namespace demcal::dem {

class NeighborList {
 public:
  // skin: extra distance added to the contact distance r_i + r_j.
  explicit NeighborList(double skin = 0.0) : skin_(skin) {}

  [[nodiscard]] double skin() const { return skin_; }
  void set_skin(double skin) { skin_ = skin; }

  // Builds the list for the current positions and box. Throws std::runtime_error when the box is
  // too small for the minimum-image convention (2 r_max + skin must stay below half of every box
  // length). threads > 1 searches index ranges in parallel (same list).
  void build(const Particles& p, const PeriodicCell& cell, int threads = 1);

  // The particle indices in cell order (cells of the list's size in row order, the longest box
  // axis slowest; by index within a cell): a spatial ordering that keeps neighbours close in
  // memory and makes contiguous index ranges slabs across the longest axis.
  [[nodiscard]] std::vector<std::size_t> spatial_order(const Particles& p,
                                                       const PeriodicCell& cell);

  // The rebuild criterion above, in two halves, so that an integrator can measure the
  // displacements while it moves the particles: max|u|^2 over the particles (scanned over the
  // thread ranges of the last build, in parallel when it had several; same answer), and the bound
  // it must stay below in the current box (negative when the box alone has used up the skin). The
  // list must be rebuilt once !(max_displacement2 < displacement_limit2).
  [[nodiscard]] double max_displacement2(const Particles& p, const PeriodicCell& cell) const;
  [[nodiscard]] double displacement_limit2(const PeriodicCell& cell) const;
  // The fractional positions s = x / L of the particles at the last build (N each).
  [[nodiscard]] const std::vector<double>& build_fractions(int axis) const {
    return axis == 0 ? sx0_ : axis == 1 ? sy0_ : sz0_;
  }

  [[nodiscard]] const std::vector<std::uint32_t>& offsets() const { return offsets_; }
  [[nodiscard]] const std::vector<std::uint32_t>& neighbors() const { return neighbors_; }
  // The first particle i of every listed pair (firsts()[k] = i for k in [offsets[i],
  // offsets[i+1])): lets the force kernel stream over all pairs as one flat, vectorisable loop.
  [[nodiscard]] const std::vector<std::uint32_t>& firsts() const { return firsts_; }
  // The contact distance r_i + r_j of every listed pair, summed at the build: the force kernel
  // streams it instead of loading two radii per pair from scattered particles.
  [[nodiscard]] const std::vector<double>& contact_distances() const { return contact_; }
  [[nodiscard]] std::size_t pair_count() const { return neighbors_.size(); }
  // The T + 1 bounds of the contiguous index ranges that the T threads of the last build own
  // (range t is [bounds[t], bounds[t + 1])), balanced by the list: each range costs about the
  // same in a whole step, counting one per listed pair, kRangeParticleCost per particle,
  // kRangeCrossCost more per pair whose partner lies beyond the range and kRangeHaloCost per
  // partner that an earlier range hands to it (see balance_ranges()). {0, n} after a serial
  // build.
  [[nodiscard]] const std::vector<std::size_t>& thread_bounds() const { return bounds_; }
  // The costs balance_ranges() weighs the ranges with, in units of the force of one listed pair
  // (measured: docs/benchmarks.md, "Balanced thread ranges"). kKickDriftCost is the part of
  // kRangeParticleCost spent before a thread waits for the others' moved particles (kick-drift).
  static constexpr double kRangeParticleCost = 1.5;
  static constexpr double kKickDriftCost = 0.5;
  static constexpr double kRangeCrossCost = 1.0;
  static constexpr double kRangeHaloCost = 1.25;
  // A sub-range [first, second) of range t whose particles have all their partners inside range t,
  // so that the thread owning it can add their contact forces before the others have moved their
  // particles: as many as make up, at the costs above, the difference between range t's work
  // before it waits for the others' moved particles (kick-drift, halo sums) and the largest of any
  // range. Empty for the range with the most such work and after a serial build.
  [[nodiscard]] std::pair<std::size_t, std::size_t> early_range(std::size_t t) const {
    return {early_.at(2 * t), early_.at(2 * t + 1)};
  }
  // After a build with T > 1 threads: the distinct partners j beyond range t of its particles,
  // ascending (the particles whose forces an engine thread owning range t must hand to later
  // threads), for t < T. A serial build keeps none.
  [[nodiscard]] const std::vector<std::uint32_t>& halo_partners(std::size_t t) const {
    return halo_partners_.at(t);
  }
  [[nodiscard]] std::size_t builds() const { return builds_; }

  // Heap bytes held: the list itself (offsets, neighbours, firsts, contact distances, and the
  // per-thread parts a parallel build assembles it from) and the per-particle rest (cell bins
  // and the binned copies of the search, fractional positions at the build, the halo partners).
  [[nodiscard]] std::size_t list_bytes() const;
  [[nodiscard]] std::size_t other_bytes() const;

 private:
  double skin_;
  double r_max_ = 0.0;
  Vec3 build_lengths_{1.0, 1.0, 1.0};
  std::vector<double> sx0_, sy0_, sz0_;  // fractional positions at the build
  std::vector<std::uint32_t> offsets_, neighbors_, firsts_;
  std::vector<double> contact_;  // contact_distances()
  // Cell-list scratch, kept to avoid allocation on rebuilds.
  std::vector<std::uint32_t> cell_start_, particle_cell_;
  // The particles in cell order (those of cell c at [cell_start_[c], cell_start_[c + 1])) and
  // their positions and radii in that order, padded: what the vectorised search reads,
  // contiguously for adjacent cells.
  std::vector<std::uint32_t> binned_index_;
  std::vector<double> binned_x_, binned_y_, binned_z_, binned_r_;
  std::vector<std::vector<std::uint32_t>> part_;  // per-thread lists of a parallel build
  std::vector<std::vector<std::uint32_t>> halo_partners_;
  std::vector<std::size_t> bounds_{0, 0};    // thread ranges (thread_bounds())
  std::vector<std::size_t> early_{0, 0};     // early ranges (early_range()), two per thread
  std::vector<std::uint32_t> inbound_;       // scratch of balance_ranges()
  std::vector<std::uint8_t> reached_;        // scratch of balance_ranges()
  std::array<std::vector<int>, 3> wrapped_;  // periodic stencil neighbours per axis
  std::size_t builds_ = 0;
  std::array<int, 3> nc_{};

  // Bins the particles into cells (fills sx0_.., particle_cell_, cell_start_, binned_index_).
  void bin(const Particles& p, const PeriodicCell& cell);
  // Sets bounds_ for nt threads from the built list, then the halo partners of those ranges.
  void balance_ranges(std::size_t nt);
};

}  // namespace demcal::dem
