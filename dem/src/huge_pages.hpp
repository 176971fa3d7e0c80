#pragma once
// 2 MB pages for the engine's large arrays. At N = 1e6 the arrays a step streams through (the
// particles' positions, velocities and forces, the neighbour list, the build fractions) take
// about 200 MB in some twenty arrays, and the contact loop works in each at several places at
// once (the particle, its partners in the same and in the next cell layer): with 4 KB pages
// that is a few hundred pages in use at a time, with 2 MB pages a few dozen (the gain is measured
// in docs/benchmarks.md, "2 MB pages"). Linux with transparent huge pages in "madvise" mode, as
// Debian ships it, gives a mapping 2 MB pages only where the process asks for them:
// advise_huge_pages() asks (MADV_HUGEPAGE) and has the part already in memory collapsed into 2 MB
// pages at once (MADV_COLLAPSE, Linux 6.1 and later). A hint only: the data do not change, and
// where the kernel refuses, or on another system, nothing happens.
#include <cstddef>
#include <vector>

namespace demcal::dem::detail {

// Arrays smaller than this are left alone: they hold at most one aligned 2 MB page.
inline constexpr std::size_t kHugePageMinBytes = std::size_t{4} << 20;

// Asks for 2 MB pages for the 2 MB-aligned part of [data, data + bytes) when bytes is at least
// kHugePageMinBytes. Returns the bytes of that part the kernel collapsed into 2 MB pages (0 when
// the range is smaller, or the kernel does not support or refused it).
std::size_t advise_huge_pages(const void* data, std::size_t bytes);

template <class T>
std::size_t advise_huge_pages(const std::vector<T>& v) {
  return advise_huge_pages(v.data(), v.size() * sizeof(T));
}

}  // namespace demcal::dem::detail
