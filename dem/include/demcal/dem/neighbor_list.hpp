#pragma once
// Verlet neighbour list built from cell lists, with a skin.
//
// The list is a half list (each pair once, j > i) in compressed-row form: the neighbours of i are
// neighbors[offsets[i] .. offsets[i+1]), and firsts[k] is the i of pair k. Each particle carries
// half of the skin, h_i = skin/2 + e_i, with an extra e_i >= 0 for the fast ones (below): a pair
// is listed when its minimum-image distance is below (r_i + e_i) + (r_j + e_j) + skin at build
// time. Which non-touching pairs are listed never changes the forces of a serial engine (they add
// exact zeros); with threads, the thread ranges balanced on the list set the order of some
// additions (ThreadSchedule, thread_schedule.hpp, built from the finished list).
//
// Rebuild criterion (exact bound, also under box deformation): let s be fractional coordinates,
// u_i = (s_i - s_i,build) * L the non-affine displacement since the build expressed in the current
// box, and lambda_min = min_k L_k / L_k,build the smallest stretch of the box since the build. For
// a pair not in the list, |d0| >= r_i + r_j + h_i + h_j at build; now |d| >= lambda_min |d0| -
// |u_i| - |u_j|. It cannot be in contact while each of its particles has
//     |u_i| < h_i - max(0, 1 - lambda_min) (r_i + h_i),
// which holds for every particle while
//     |u_i| < skin/2 - max(0, 1 - lambda_min) (r_max + skin/2) + e_i,
// since r_i + e_i <= r_max (the extra skins are capped so, which also keeps every listed pair
// within the cells of 2 r_max + skin). So the list is rebuilt as soon as that fails for some
// particle. Any polydispersity is handled, since the bound uses r_max. With every e_i = 0 this is
// 2 max|u| + max(0, 1 - lambda_min) (2 r_max + skin) < skin.
//
// Extra skins. In a dense packing a few particles (mostly small rattlers in their cages) move
// much further between builds than the rest, and with one skin for all they alone set the
// interval between builds: the largest displacement reaches the limit while most particles have
// moved a small fraction of it (docs/benchmarks.md, "Extra skins"). So each build gives a particle
// that moved more than kSkinGrowthFrom of skin/2 since the last build the half skin growth * u_i
// (capped: e_i <= r_max - r_i, and the half skin at kMaxHalfSkin skin/2), the others skin/2, and
// every particle keeps at least half its last extra skin (a short interval, such as one ended by a
// sort, does not take it away at once). The list grows by the few partners of the few fast
// particles.
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <utility>
#include <vector>

#include "demcal/dem/cell.hpp"
#include "demcal/dem/particles.hpp"

namespace demcal::dem {

namespace detail {
struct PartnerSearch;  // dem/src/kernels.hpp
}  // namespace detail

class NeighborList {
 public:
  // skin: extra distance added to the contact distance r_i + r_j (half of it per particle, plus
  // its extra skin).
  explicit NeighborList(double skin = 0.0) : skin_(skin) {}

  [[nodiscard]] double skin() const { return skin_; }
  void set_skin(double skin) { skin_ = skin; }
  // The factor of the extra skins (above): a fast particle's half skin is growth times its
  // displacement between the last two builds. 0 (the default of a bare list) gives every particle
  // skin/2; SystemOptions::skin_growth sets the engine's.
  [[nodiscard]] double skin_growth() const { return growth_; }
  void set_skin_growth(double growth) { growth_ = growth; }
  // Particles that moved by more than this fraction of skin/2 between two builds get extra skin.
  static constexpr double kSkinGrowthFrom = 0.3;
  static constexpr double kMaxHalfSkin = 16.0;

  // Builds the list for the current positions and box. Throws std::runtime_error when the box is
  // too small for the minimum-image convention (2 r_max + skin must stay below half of every box
  // length). threads > 1 searches index ranges in parallel (same list): search_ranges, the
  // threads + 1 bounds of a schedule balanced on the last build (ThreadSchedule::bounds()), when
  // it has that many and covers the particles, else equal ranges.
  void build(const Particles& p, const PeriodicCell& cell, int threads = 1,
             std::span<const std::size_t> search_ranges = {});

  // The particle indices in cell order (cells of the list's size in row order, the longest box
  // axis slowest; by index within a cell): a spatial ordering that keeps neighbours close in
  // memory and makes contiguous index ranges slabs across the longest axis. The particles are
  // to be permuted into this order before the next build: the extra skins, set here from the
  // displacements since the last build, are permuted with them.
  [[nodiscard]] std::vector<std::size_t> spatial_order(const Particles& p,
                                                       const PeriodicCell& cell);

  // The rebuild criterion above, in two parts, so that an integrator can measure the
  // displacements while it moves the particles: the allowance c = skin/2 - max(0, 1 -
  // lambda_min) (r_max + skin/2) in the current box (the list must be rebuilt once it is not
  // positive), and the largest excess |u_i|^2 - (c + e_i)^2 over the particles (scanned over the
  // index ranges `ranges`, bounds as ThreadSchedule::bounds(), in parallel when there are several;
  // same answer), which must stay negative. needs_rebuild() puts the two together.
  [[nodiscard]] double displacement_allowance(const PeriodicCell& cell) const;
  [[nodiscard]] double max_excess2(const Particles& p, const PeriodicCell& cell,
                                   std::span<const std::size_t> ranges = {}) const;
  [[nodiscard]] static bool needs_rebuild(double allowance, double max_excess2) {
    return !(allowance > 0.0 && max_excess2 < 0.0);
  }
  // The fractional positions s = x / L of the particles at the last build (N each).
  [[nodiscard]] const std::vector<double>& build_fractions(int axis) const {
    return axis == 0 ? sx0_ : axis == 1 ? sy0_ : sz0_;
  }
  // The extra skins e_i of the last build (N; all zero without skin growth).
  [[nodiscard]] const std::vector<float>& extra_skins() const { return extra_; }

  [[nodiscard]] const std::vector<std::uint32_t>& offsets() const { return offsets_; }
  [[nodiscard]] const std::vector<std::uint32_t>& neighbors() const { return neighbors_; }
  // The first particle i of every listed pair (firsts()[k] = i for k in [offsets[i],
  // offsets[i+1])): lets the force kernel stream over all pairs as one flat, vectorisable loop.
  [[nodiscard]] const std::vector<std::uint32_t>& firsts() const { return firsts_; }
  // The contact distance r_i + r_j of every listed pair, summed at the build: the force kernel
  // streams it instead of loading two radii per pair from scattered particles.
  [[nodiscard]] const std::vector<double>& contact_distances() const { return contact_; }
  [[nodiscard]] std::size_t pair_count() const { return neighbors_.size(); }
  [[nodiscard]] std::size_t builds() const { return builds_; }

  // Heap bytes held: the list itself (offsets, neighbours, firsts, contact distances, and the
  // per-thread parts a parallel build assembles it from) and the per-particle rest (cell bins
  // and the binned copies of the search, fractional positions and extra skins at the build).
  [[nodiscard]] std::size_t list_bytes() const;
  [[nodiscard]] std::size_t other_bytes() const;

 private:
  double skin_;
  double growth_ = 0.0;
  double r_max_ = 0.0;
  Vec3 build_lengths_{1.0, 1.0, 1.0};
  std::vector<double> sx0_, sy0_, sz0_;  // fractional positions at the build
  std::vector<float> extra_;             // extra skins (extra_skins())
  bool extra_set_ = false;               // spatial_order() has set extra_ for the next build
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
  std::array<std::vector<int>, 3> wrapped_;       // periodic stencil neighbours per axis
  std::size_t builds_ = 0;
  std::array<int, 3> nc_{};

  // Bins the particles into cells (fills sx0_.., particle_cell_, cell_start_, binned_index_).
  void bin(const Particles& p, const PeriodicCell& cell);
  // Sets extra_ from the displacements since the last build (before bin() overwrites sx0_..):
  // all zero without growth, at the first build, or when the particle count changed.
  void grow_skins(const Particles& p, const PeriodicCell& cell);
  // Fills wrapped_ for the cells of bin(); returns the distinct stencil offsets per axis.
  std::array<int, 3> fold_stencil();
  // Sizes the binned copies for n particles and fills their padding.
  void pad_binned(std::size_t n);
  // The binned copies [lo, hi) of the positions and reach radii r + e.
  void copy_binned(const Particles& p, std::size_t lo, std::size_t hi);
  // offsets_ from the partner counts the search left in offsets_[i + 1]; the per-pair arrays
  // sized to the list.
  void size_list();
  // The first particle and the contact distance of each pair of particles [lo, hi).
  void fill_pairs(const Particles& p, std::size_t lo, std::size_t hi);
  // The search over nt index ranges (those of `ranges` when it has nt + 1 bounds over the
  // particles), one thread each, each into its own buffer; the buffers concatenated in order
  // give exactly the serial list.
  void search_in_parallel(const Particles& p, const detail::PartnerSearch& search, std::size_t nt,
                          std::span<const std::size_t> ranges);
};

}  // namespace demcal::dem
