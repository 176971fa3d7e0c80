#include "demcal/dem/thread_schedule.hpp"
#include "heap_bytes.hpp"

#include <algorithm>

namespace demcal::dem {

void ThreadSchedule::build(const NeighborList& list, std::size_t threads) {
  const std::span<const std::uint32_t> off = list.offsets(), nb = list.neighbors();
  const std::size_t n = off.size() - 1;
  const std::size_t nt = std::max<std::size_t>(1, threads);
  bounds_.assign(nt + 1, n);
  bounds_[0] = 0;
  early_.assign(2 * nt, 0);
  halo_partners_.resize(nt > 1 ? nt : 0);
  boundary_runs_.assign(nt, {});
  halo_free_runs_.assign(nt, {});
  if (nt == 1) {
    return;
  }
  balance(off, nb, nt);
  find_boundary_runs();
  find_inside_runs(off, nb);
}

void ThreadSchedule::balance(std::span<const std::uint32_t> off, std::span<const std::uint32_t> nb,
                             std::size_t nt) {
  const std::size_t n = off.size() - 1;
  // Ranges of equal particle counts are not equal work in a half list: the pairs that wrap across
  // the periodic boundary between the first and the last slab are all listed at the first slab's
  // particles (their lower indices), so the first thread of two had more pairs, and its
  // pairs reaching into the other range cost it more again (remote lines, halo writes), while the
  // later range adds up the halo of those pairs. So each range in turn is grown until it costs as
  // much as the average of the ranges after it: pairs + kRangeParticleCost particles +
  // kRangeCrossCost pairs reaching beyond it + kRangeHaloCost partners handed to it by the
  // earlier ranges; theirs estimated without the cross pairs and with every partner beyond them
  // of the pairs before them as their halo. One pass over each range's pairs. The bounds depend on
  // the list alone, so a deterministic run stays deterministic.
  const auto cost = [off](std::size_t a, std::size_t b) {
    return static_cast<double>(off[b] - off[a]) + kRangeParticleCost * static_cast<double>(b - a);
  };
  // inbound_[j]: the pairs listed in the range being grown, [a, b), with partner j; reached_[j]:
  // 1 when j is a partner of a pair listed in an earlier range, 2 when only of one in [a, b).
  inbound_.assign(n, 0);
  reached_.assign(n, 0);
  for (std::size_t t = 0; t + 1 < nt; ++t) {
    const std::size_t a = bounds_[t];
    const auto later = static_cast<double>(nt - t - 1);
    std::size_t b = a;
    double cross = 0.0;    // pairs listed at [a, b) with partners from b on
    double halo_in = 0.0;  // partners in [a, b) of pairs listed before a
    auto rest_halo = static_cast<double>(std::count_if(
        reached_.begin() + static_cast<std::ptrdiff_t>(a), reached_.end(),
        [](std::uint8_t r) { return r != 0; }));  // partners from b on of pairs listed before b
    while (b < n && cost(a, b) + kRangeCrossCost * cross + kRangeHaloCost * halo_in <
                        (cost(b, n) + kRangeHaloCost * rest_halo) / later) {
      cross += static_cast<double>(off[b + 1] - off[b]) - inbound_[b];
      if (reached_[b] == 1) {
        halo_in += 1.0;
      }
      if (reached_[b] != 0) {
        rest_halo -= 1.0;
      }
      for (std::size_t q = off[b]; q < off[b + 1]; ++q) {
        const std::uint32_t j = nb[q];
        ++inbound_[j];
        if (reached_[j] == 0) {
          reached_[j] = 2;
          rest_halo += 1.0;
        }
      }
      ++b;
    }
    bounds_[t + 1] = b;
    // The distinct partners beyond the range, ascending; then the counts are cleared for the next
    // range (those below b are not read again).
    std::vector<std::uint32_t>& h = halo_partners_[t];
    h.clear();
    for (std::size_t j = b; j < n; ++j) {
      if (inbound_[j] != 0) {
        h.push_back(static_cast<std::uint32_t>(j));
      }
      inbound_[j] = 0;
    }
    for (std::size_t j = a; j < n; ++j) {
      reached_[j] = reached_[j] != 0 ? 1 : 0;
    }
  }
  halo_partners_[nt - 1].clear();
}

void ThreadSchedule::find_boundary_runs() {
  const std::size_t nt = threads();
  // Each range's boundary runs: its particles that the earlier ranges' pairs reach.
  for (std::size_t t = 1; t < nt; ++t) {
    const std::size_t lo = bounds_[t], hi = bounds_[t + 1];
    std::vector<std::uint32_t> read;
    for (std::size_t s = 0; s < t; ++s) {
      const std::vector<std::uint32_t>& h = halo_partners_[s];
      read.insert(read.end(), std::lower_bound(h.begin(), h.end(), lo),
                  std::lower_bound(h.begin(), h.end(), hi));
    }
    std::sort(read.begin(), read.end());
    auto& runs = boundary_runs_[t];
    for (const std::uint32_t j : read) {
      if (!runs.empty() && j < runs.back().second + kBoundaryGap) {
        runs.back().second = std::max<std::size_t>(runs.back().second, j + 1);
      } else {
        runs.emplace_back(j, j + 1);
      }
    }
  }
}

void ThreadSchedule::find_inside_runs(std::span<const std::uint32_t> off,
                                      std::span<const std::uint32_t> nb) {
  const std::size_t nt = threads();
  // The early ranges: each range's work before its boundary runs are moved is at most its
  // kick-drift and the halo sums of the partners the earlier ranges hand to it; a range with less
  // takes on the contact forces of particles whose partners all lie in the range (so it reads
  // nothing another thread moves), up to the difference.
  auto before = [this](std::size_t t) {
    const std::size_t lo = bounds_[t], hi = bounds_[t + 1];
    double received = 0.0;
    for (std::size_t s = 0; s < t; ++s) {
      const std::vector<std::uint32_t>& h = halo_partners_[s];
      received += static_cast<double>(std::lower_bound(h.begin(), h.end(), hi) -
                                      std::lower_bound(h.begin(), h.end(), lo));
    }
    return kKickDriftCost * static_cast<double>(hi - lo) + kRangeHaloCost * received;
  };
  double most = 0.0;
  for (std::size_t t = 0; t < nt; ++t) {
    most = std::max(most, before(t));
  }
  for (std::size_t t = 0; t < nt; ++t) {
    const std::size_t lo = bounds_[t], hi = bounds_[t + 1];
    auto inside = [&](std::size_t i) { return off[i + 1] == off[i] || nb[off[i + 1] - 1] < hi; };
    // From the start of the longest run of such particles (the middle of the slab: near its
    // faces they alternate with particles that have partners beyond). The runs of at least
    // kHaloFreeRun of them are the range's halo-free runs.
    std::size_t e0 = lo, run = 0;
    auto& free_runs = halo_free_runs_[t];
    for (std::size_t i = lo, start = lo; i <= hi; ++i) {
      if (i == hi || !inside(i)) {
        if (t + 1 < nt && i - start >= kHaloFreeRun) {
          free_runs.emplace_back(start, i);
        }
        start = i + 1;
      } else if (i + 1 - start > run) {
        run = i + 1 - start;
        e0 = start;
      }
    }
    const double budget = most - before(t);
    std::size_t e1 = e0;
    double work = 0.0;
    while (e1 < e0 + run && work < budget) {
      work += static_cast<double>(off[e1 + 1] - off[e1]) + kRangeParticleCost - kKickDriftCost;
      ++e1;
    }
    early_[2 * t] = e0;
    early_[2 * t + 1] = e1;
  }
}

std::size_t ThreadSchedule::bytes() const {
  std::size_t b = detail::heap_bytes(bounds_) + detail::heap_bytes(early_) +
                  detail::heap_bytes(inbound_) + detail::heap_bytes(reached_);
  for (const auto& v : halo_partners_) {
    b += detail::heap_bytes(v);
  }
  for (const auto& v : boundary_runs_) {
    b += detail::heap_bytes(v);
  }
  for (const auto& v : halo_free_runs_) {
    b += detail::heap_bytes(v);
  }
  return b;
}

}  // namespace demcal::dem
