#pragma once
// Per-contact history (docs/theory.md, "Contact laws", history): width doubles per listed pair,
// aligned with the neighbour list's half list in compressed-row form (the pairs of i are
// neighbors[offsets[i] .. offsets[i+1]), partners j > i ascending), so that pair k of the list
// reads values()[k * width ..]. The history follows its pair
//   (a) across a rebuild of the list over the same particle indices (rebuild()), and
//   (b) across a permutation of the particles followed by a rebuild (permute_rebuild(): new index
//       k holds old order[k], as Particles::permute); a pair whose order i < j swaps gets its
//       history times the law's swap signs (FrictionalContactLaw::kSwapSigns).
// A pair that left the list forgets its history; a new pair starts at zero. Only pairs with some
// non-zero value are carried (the pairs in contact), in time linear in the pairs and particles:
// a counting sort of the carried pairs by their new first index, then one pass per new row that
// looks the partners up in a per-particle slot table. No hash maps.
//
// Memory: 8 width + 4 bytes per listed pair (the values and the copy of the neighbours that the
// next transfer needs) and 4 bytes per particle (the offsets); the scratch of a transfer, kept
// for the next one, adds the old values (8 width per pair), 32 bytes per carried pair and 12 per
// particle.
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "demcal/dem/neighbor_list.hpp"

namespace demcal::dem {

// The histories of the pairs that hold some (the pairs in contact), keyed by their particles, as
// a checkpoint stores them: pair q is (i[q], j[q]), i < j, in list order (i ascending, then j),
// with values[q * width ..] its width doubles.
struct SavedContactHistory {
  std::size_t width = 0;
  std::vector<std::uint32_t> i, j;
  std::vector<double> values;
};

class ContactHistory {
 public:
  // width doubles per pair; swap_signs (width entries, each +1 or -1) the factors of each slot
  // when a pair's i and j are exchanged (empty: all +1).
  explicit ContactHistory(std::size_t width = 0, std::vector<double> swap_signs = {});

  [[nodiscard]] std::size_t width() const { return width_; }
  [[nodiscard]] std::size_t pair_count() const { return neighbors_.size(); }
  [[nodiscard]] std::size_t particle_count() const {
    return offsets_.empty() ? 0 : offsets_.size() - 1;
  }

  // Aligns with the list, every history zero.
  void reset(std::span<const std::uint32_t> offsets, std::span<const std::uint32_t> neighbors);
  void reset(const NeighborList& list) { reset(list.offsets(), list.neighbors()); }

  // (a) The list was rebuilt over the same particles: carries every history whose pair is still
  // listed.
  void rebuild(std::span<const std::uint32_t> offsets, std::span<const std::uint32_t> neighbors);
  void rebuild(const NeighborList& list) { rebuild(list.offsets(), list.neighbors()); }

  // (b) The particles were permuted (new index k holds old order[k]) and the list rebuilt in the
  // new indices.
  void permute_rebuild(std::span<const std::size_t> order, std::span<const std::uint32_t> offsets,
                       std::span<const std::uint32_t> neighbors);
  void permute_rebuild(std::span<const std::size_t> order, const NeighborList& list) {
    permute_rebuild(order, list.offsets(), list.neighbors());
  }

  // The pairs with some non-zero history, keyed by their particles.
  [[nodiscard]] SavedContactHistory saved() const;
  // Aligns with the list, the saved pairs that are listed getting their history and the rest
  // zero. Throws std::invalid_argument when the width differs, the arrays disagree in size, or
  // the pairs are not in list order with i < j < the particle count of the list.
  void restore(const SavedContactHistory& saved, std::span<const std::uint32_t> offsets,
               std::span<const std::uint32_t> neighbors);
  void restore(const SavedContactHistory& saved, const NeighborList& list) {
    restore(saved, list.offsets(), list.neighbors());
  }

  // The history of pair k of the aligned list (width doubles).
  [[nodiscard]] double* pair(std::size_t k) { return values_.data() + k * width_; }
  [[nodiscard]] const double* pair(std::size_t k) const { return values_.data() + k * width_; }
  // Zeroes the history of pair k (its contact opened).
  void clear(std::size_t k);
  [[nodiscard]] std::span<double> values() { return values_; }
  [[nodiscard]] std::span<const double> values() const { return values_; }
  [[nodiscard]] std::span<const std::uint32_t> offsets() const { return offsets_; }
  [[nodiscard]] std::span<const std::uint32_t> neighbors() const { return neighbors_; }

  // Heap bytes held (values, the list copy and the transfer scratch).
  [[nodiscard]] std::size_t bytes() const;
  // Bytes per listed pair outside the scratch: 8 width + 4.
  [[nodiscard]] std::size_t bytes_per_pair() const {
    return width_ * sizeof(double) + sizeof(std::uint32_t);
  }

 private:
  struct Carried {
    std::uint32_t i, j;  // the pair in the new indices, i < j
    std::uint32_t k;     // its slot in the old list
    bool swapped;        // i and j exchanged relative to the old pair
  };

  std::size_t width_;
  std::vector<double> signs_;  // swap factors, width_
  std::vector<std::uint32_t> offsets_, neighbors_;
  std::vector<double> values_;
  // Transfer scratch.
  std::vector<Carried> carried_, sorted_;
  std::vector<std::uint32_t> bucket_, slot_, inverse_;
  std::vector<double> old_values_;

  // Carries the histories of the aligned list to the new one; inverse maps old indices to new
  // ones (empty: the identity).
  void transfer(std::span<const std::uint32_t> inverse, std::span<const std::uint32_t> offsets,
                std::span<const std::uint32_t> neighbors);
};

}  // namespace demcal::dem
