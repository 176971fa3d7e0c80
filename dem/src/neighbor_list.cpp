#include "demcal/dem/neighbor_list.hpp"
#include "heap_bytes.hpp"

#include "huge_pages.hpp"
#include "kernels.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace demcal::dem {

namespace {

// Distinct cell offsets along one axis with nc cells: {-1, 0, 1} folded periodically.
int stencil(int nc, std::array<int, 3>& out) {
  if (nc == 1) {
    out = {0, 0, 0};
    return 1;
  }
  if (nc == 2) {
    out = {0, 1, 0};
    return 2;
  }
  out = {-1, 0, 1};
  return 3;
}

// The cell, of nc along an axis, of fractional coordinate s in [0, 1).
int cell_coordinate(double s, int nc) {
  return std::min(nc - 1, static_cast<int>(s * nc));
}

// Resizes v to n, growing its capacity by an eighth more than needed rather than doubling it:
// the pair count changes by a little from build to build.
template <class T>
void resize_with_slack(std::vector<T>& v, std::size_t n) {
  if (v.capacity() < n) {
    v.reserve(n + n / 8);
  }
  v.resize(n);
}

double fractional(double x, double inv_l) {
  double s = x * inv_l;
  s -= std::floor(s);
  return s >= 1.0 ? 0.0 : s;
}

// e rounded to a float no larger than e (e >= 0).
float float_at_most(double e) {
  float f = static_cast<float>(e);
  if (static_cast<double>(f) > e) {
    f = std::nextafter(f, 0.0f);
  }
  return f;
}

}  // namespace

void NeighborList::grow_skins(const Particles& p, const PeriodicCell& cell) {
  const std::size_t n = p.size();
  if (!(growth_ > 0.0) || builds_ == 0 || sx0_.size() != n || extra_.size() != n) {
    extra_.assign(n, 0.0f);
    return;
  }
  const Vec3& L = cell.lengths();
  const Vec3 inv_l(1.0 / L.x(), 1.0 / L.y(), 1.0 / L.z());
  const double half = 0.5 * skin_;
  const double from = kSkinGrowthFrom * half, most = (kMaxHalfSkin - 1.0) * half;
  for (std::size_t i = 0; i < n; ++i) {
    const double u =
        std::sqrt(detail::displacement2(p.x[i], p.y[i], p.z[i], sx0_[i], sy0_[i], sz0_[i],
                                        inv_l.x(), inv_l.y(), inv_l.z(), L.x(), L.y(), L.z()));
    // Half of the last extra skin at least, so that a short interval (a sort) does not take the
    // extra skin of a fast particle away at once. The cap e_i <= r_max - r_i is applied by
    // build(), with the radii it lists.
    const float grown = u > from ? float_at_most(std::clamp(growth_ * u - half, 0.0, most)) : 0.0f;
    extra_[i] = std::max(grown, 0.5f * extra_[i]);
  }
}

void NeighborList::bin(const Particles& p, const PeriodicCell& cell) {
  const std::size_t n = p.size();
  const Vec3& L = cell.lengths();
  r_max_ = n ? *std::max_element(p.radius.begin(), p.radius.end()) : 0.0;
  const double cutoff = 2.0 * r_max_ + skin_;
  for (int k = 0; k < 3; ++k) {
    if (!(cutoff < 0.5 * L[k])) {
      std::ostringstream os;
      os << "neighbour list: the box is too small for the minimum-image convention: axis "
         << "xyz"[k] << " has L = " << L[k] << " but 2 r_max + skin = " << cutoff
         << " must stay below L / 2; use more particles or a less elongated box";
      throw std::runtime_error(os.str());
    }
  }

  std::array<int, 3>& nc = nc_;
  for (int k = 0; k < 3; ++k) {
    nc[static_cast<std::size_t>(k)] = static_cast<int>(L[k] / cutoff);
  }
  const std::size_t ncell = static_cast<std::size_t>(nc[0]) * nc[1] * nc[2];
  const Vec3 inv_l(1.0 / L.x(), 1.0 / L.y(), 1.0 / L.z());

  sx0_.resize(n);
  sy0_.resize(n);
  sz0_.resize(n);
  particle_cell_.resize(n);
  cell_start_.assign(ncell + 1, 0);
  for (std::size_t i = 0; i < n; ++i) {
    sx0_[i] = fractional(p.x[i], inv_l.x());
    sy0_[i] = fractional(p.y[i], inv_l.y());
    sz0_[i] = fractional(p.z[i], inv_l.z());
    const int cx = cell_coordinate(sx0_[i], nc[0]);
    const int cy = cell_coordinate(sy0_[i], nc[1]);
    const int cz = cell_coordinate(sz0_[i], nc[2]);
    const auto c = static_cast<std::uint32_t>((cz * nc[1] + cy) * nc[0] + cx);
    particle_cell_[i] = c;
    ++cell_start_[c + 1];
  }
  for (std::size_t c = 0; c < ncell; ++c) {
    cell_start_[c + 1] += cell_start_[c];
  }
  // The particles in cell order, padded like the search's binned positions (build()).
  binned_index_.assign(n + detail::kSearchGroup, 0);
  std::vector<std::uint32_t> fill(cell_start_.begin(), cell_start_.end() - 1);
  for (std::size_t i = 0; i < n; ++i) {
    binned_index_[fill[particle_cell_[i]]++] = static_cast<std::uint32_t>(i);
  }
}

std::vector<std::size_t> NeighborList::spatial_order(const Particles& p, const PeriodicCell& cell) {
  grow_skins(p, cell);
  bin(p, cell);
  // Cells in row order, the longest axis of the box varying slowest (then the middle one): the
  // order is a stack of cell layers across the longest axis. A particle's partners then lie in
  // its own and the next layer, a few streams that the hardware prefetches well at any N (a
  // Morton curve was measured slower at N = 1e6 and N = 1e3 alike), and the contiguous index
  // ranges of an engine with T threads are slabs whose only neighbours in the other ranges sit
  // in one or two boundary layers, contiguous in memory (a Morton curve scatters them: two
  // threads were slower than one with it).
  const Vec3& L = cell.lengths();
  std::array<int, 3> axis{0, 1, 2};  // fastest to slowest; ties keep x faster than y than z
  std::stable_sort(axis.begin(), axis.end(), [&L](int a, int b) { return L[a] < L[b]; });
  std::array<std::size_t, 3> stride{};  // of each axis's cell coordinate in the row index
  std::size_t s = 1;
  for (int a : axis) {
    stride[static_cast<std::size_t>(a)] = s;
    s *= static_cast<std::size_t>(nc_[static_cast<std::size_t>(a)]);
  }
  const std::size_t ncell = cell_start_.size() - 1;
  const auto nx = static_cast<std::size_t>(nc_[0]), ny = static_cast<std::size_t>(nc_[1]);
  std::vector<std::uint32_t> cell_of_row(ncell);
  for (std::size_t c = 0; c < ncell; ++c) {
    const std::size_t cx = c % nx, cy = (c / nx) % ny, cz = c / (nx * ny);
    cell_of_row[cx * stride[0] + cy * stride[1] + cz * stride[2]] = static_cast<std::uint32_t>(c);
  }
  std::vector<std::size_t> order;
  order.reserve(p.size());
  for (const std::uint32_t c : cell_of_row) {
    for (std::uint32_t q = cell_start_[c]; q < cell_start_[c + 1]; ++q) {
      order.push_back(binned_index_[q]);
    }
  }
  // In the new order, for the build that follows the permutation.
  std::vector<float> extra(order.size());
  for (std::size_t k = 0; k < order.size(); ++k) {
    extra[k] = extra_[order[k]];
  }
  extra_.swap(extra);
  extra_set_ = true;
  return order;
}

void NeighborList::build(const Particles& p, const PeriodicCell& cell, int threads,
                         std::span<const std::size_t> search_ranges) {
  if (!extra_set_ || extra_.size() != p.size()) {
    grow_skins(p, cell);
  }
  extra_set_ = false;
  bin(p, cell);
  const std::size_t n = p.size();
  // Capped with these radii, just below r_max - r_i, so that r_i + e_i <= r_max whatever order
  // the extra skins came in.
  for (std::size_t i = 0; i < n; ++i) {
    extra_[i] = std::min(extra_[i], float_at_most((r_max_ - p.radius[i]) * (1.0 - 0x1p-20)));
  }
  const std::array<int, 3> noff = fold_stencil();
  const Vec3& L = cell.lengths();
  pad_binned(n);
  const detail::PartnerSearch search{binned_x_.data(),
                                     binned_y_.data(),
                                     binned_z_.data(),
                                     binned_r_.data(),
                                     binned_index_.data(),
                                     cell_start_.data(),
                                     particle_cell_.data(),
                                     p.x.data(),
                                     p.y.data(),
                                     p.z.data(),
                                     p.radius.data(),
                                     extra_.data(),
                                     {wrapped_[0].data(), wrapped_[1].data(), wrapped_[2].data()},
                                     {nc_[0], nc_[1], nc_[2]},
                                     {noff[0], noff[1], noff[2]},
                                     L.x(),
                                     L.y(),
                                     L.z(),
                                     skin_};
  offsets_.assign(n + 1, 0);
  const auto nt = static_cast<std::size_t>(std::max(1, threads));
  if (nt == 1) {
    copy_binned(p, 0, n);
    neighbors_.clear();
    detail::find_partners(search, 0, n, neighbors_, offsets_.data() + 1);
    size_list();
    fill_pairs(p, 0, n);
  } else {
    search_in_parallel(p, search, nt, search_ranges);
  }
  build_lengths_ = L;
  ++builds_;
  // The arrays the steps read (a no-op below a few MB each, N below about 5e5).
  detail::advise_huge_pages(offsets_);
  detail::advise_huge_pages(neighbors_);
  detail::advise_huge_pages(firsts_);
  detail::advise_huge_pages(contact_);
  for (const auto* s0 : {&sx0_, &sy0_, &sz0_}) {
    detail::advise_huge_pages(*s0);
  }
  detail::advise_huge_pages(extra_);
}

std::array<int, 3> NeighborList::fold_stencil() {
  std::array<std::array<int, 3>, 3> off{};
  std::array<int, 3> noff{};
  for (std::size_t k = 0; k < 3; ++k) {
    noff[k] = stencil(nc_[k], off[k]);
  }
  // wrapped_[k][3 c + a]: the a-th stencil neighbour of cell coordinate c along axis k, folded
  // periodically (a table, so the search makes no integer divisions).
  for (std::size_t k = 0; k < 3; ++k) {
    const int nc = nc_[k];
    wrapped_[k].resize(3 * static_cast<std::size_t>(nc));
    for (int c = 0; c < nc; ++c) {
      for (int a = 0; a < 3; ++a) {
        wrapped_[k][3 * static_cast<std::size_t>(c) + static_cast<std::size_t>(a)] =
            (c + off[k][static_cast<std::size_t>(a)] + nc) % nc;
      }
    }
  }
  return noff;
}

void NeighborList::pad_binned(std::size_t n) {
  // The copies of the positions and radii in cell order that the search streams through (only
  // a build needs them, not spatial_order()), padded for its last group of candidates with
  // particles out of everybody's reach.
  const std::size_t padded = n + detail::kSearchGroup;
  const double far = std::numeric_limits<double>::infinity();
  binned_x_.resize(padded);
  binned_y_.resize(padded);
  binned_z_.resize(padded);
  binned_r_.resize(padded);
  for (std::size_t q = n; q < padded; ++q) {
    binned_x_[q] = binned_y_[q] = binned_z_[q] = far;
    binned_r_[q] = 0.0;
  }
}

void NeighborList::copy_binned(const Particles& p, std::size_t lo, std::size_t hi) {
  for (std::size_t q = lo; q < hi; ++q) {
    const std::uint32_t i = binned_index_[q];
    binned_x_[q] = p.x[i];
    binned_y_[q] = p.y[i];
    binned_z_[q] = p.z[i];
    binned_r_[q] = p.radius[i] + static_cast<double>(extra_[i]);
  }
}

void NeighborList::size_list() {
  const std::size_t n = offsets_.size() - 1;
  for (std::size_t i = 0; i < n; ++i) {
    offsets_[i + 1] += offsets_[i];
  }
  resize_with_slack(neighbors_, offsets_[n]);
  resize_with_slack(firsts_, offsets_[n]);
  resize_with_slack(contact_, offsets_[n]);
}

void NeighborList::fill_pairs(const Particles& p, std::size_t lo, std::size_t hi) {
  for (std::size_t i = lo; i < hi; ++i) {
    const double ri = p.radius[i];
    for (std::size_t q = offsets_[i]; q < offsets_[i + 1]; ++q) {
      firsts_[q] = static_cast<std::uint32_t>(i);
      contact_[q] = ri + p.radius[neighbors_[q]];
    }
  }
}

void NeighborList::search_in_parallel(const Particles& p, const detail::PartnerSearch& search,
                                      std::size_t nt, std::span<const std::size_t> ranges) {
  const std::size_t n = p.size();
  part_.resize(nt);
  // The caller's ranges when they fit, else equal ones (the list does not depend on them).
  const bool given = ranges.size() == nt + 1 && ranges.front() == 0 && ranges.back() == n &&
                     std::is_sorted(ranges.begin(), ranges.end());
  auto lo_of = [ranges, n, nt, given](std::size_t t) { return given ? ranges[t] : n * t / nt; };
#pragma omp parallel num_threads(static_cast <int>(nt))
  {
#pragma omp for schedule(static)
    for (std::size_t t = 0; t < nt; ++t) {
      copy_binned(p, lo_of(t), lo_of(t + 1));
    }
#pragma omp for schedule(static)
    for (std::size_t t = 0; t < nt; ++t) {
      // Filled as a vector on this thread's stack and swapped back (keeping the capacity): the
      // vector objects in part_ share cache lines between the threads.
      std::vector<std::uint32_t> out;
      out.swap(part_[t]);
      out.clear();
      detail::find_partners(search, lo_of(t), lo_of(t + 1), out, offsets_.data() + 1);
      out.swap(part_[t]);
    }
#pragma omp single
    size_list();
#pragma omp for schedule(static)
    for (std::size_t t = 0; t < nt; ++t) {
      std::copy(part_[t].begin(), part_[t].end(),
                neighbors_.begin() + static_cast<std::ptrdiff_t>(offsets_[lo_of(t)]));
      fill_pairs(p, lo_of(t), lo_of(t + 1));
    }
  }
}

double NeighborList::displacement_allowance(const PeriodicCell& cell) const {
  const Vec3& L = cell.lengths();
  const double lambda_min = (L.array() / build_lengths_.array()).minCoeff();
  return 0.5 * skin_ - std::max(0.0, 1.0 - lambda_min) * (r_max_ + 0.5 * skin_);
}

double NeighborList::max_excess2(const Particles& p, const PeriodicCell& cell,
                                 std::span<const std::size_t> ranges) const {
  const Vec3& L = cell.lengths();
  const double l[3] = {L.x(), L.y(), L.z()};
  const double c = displacement_allowance(cell);
  const detail::BuildFractions s0{sx0_.data(), sy0_.data(), sz0_.data(), extra_.data()};
  // Fractional coordinates are in [0, 1), so their differences are below 1 in magnitude.
  const std::size_t serial[2] = {0, p.size()};
  const bool split = ranges.size() > 2 && ranges.front() == 0 && ranges.back() == p.size();
  return detail::max_over_ranges(split ? ranges : serial, [&](std::size_t lo, std::size_t hi) {
    return detail::max_excess2(p.x.data(), p.y.data(), p.z.data(), s0, lo, hi, l, c);
  });
}

std::size_t NeighborList::list_bytes() const {
  std::size_t b = detail::heap_bytes(offsets_) + detail::heap_bytes(neighbors_) +
                  detail::heap_bytes(firsts_) + detail::heap_bytes(contact_);
  for (const auto& v : part_) {
    b += detail::heap_bytes(v);
  }
  return b;
}

std::size_t NeighborList::other_bytes() const {
  std::size_t b = detail::heap_bytes(sx0_) + detail::heap_bytes(sy0_) + detail::heap_bytes(sz0_) +
                  detail::heap_bytes(extra_) + detail::heap_bytes(cell_start_) +
                  detail::heap_bytes(particle_cell_) + detail::heap_bytes(binned_x_) +
                  detail::heap_bytes(binned_y_) + detail::heap_bytes(binned_z_) +
                  detail::heap_bytes(binned_r_) + detail::heap_bytes(binned_index_);
  return b;
}

}  // namespace demcal::dem
