#include "huge_pages.hpp"

#include <cstdint>

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace demcal::dem::detail {

std::size_t advise_huge_pages(const void* data, std::size_t bytes) {
#if defined(__linux__) && defined(MADV_HUGEPAGE)
#ifndef MADV_COLLAPSE
  constexpr int MADV_COLLAPSE = 25;  // Linux 6.1 (<asm-generic/mman-common.h>; glibc 2.36 lacks it)
#endif
  if (data == nullptr || bytes < kHugePageMinBytes) {
    return 0;
  }
  constexpr std::uintptr_t kPage = std::uintptr_t{1} << 21;
  const auto begin = reinterpret_cast<std::uintptr_t>(data);
  const std::uintptr_t lo = (begin + kPage - 1) & ~(kPage - 1);
  const std::uintptr_t hi = (begin + bytes) & ~(kPage - 1);
  if (hi <= lo) {
    return 0;
  }
  // The page-aligned start inside the array: an address computed as an integer on purpose.
  void* const p = reinterpret_cast<void*>(lo);  // NOLINT(performance-no-int-to-ptr)
  const std::size_t n = hi - lo;
  // MADV_HUGEPAGE also lets later faults and khugepaged use 2 MB pages here; MADV_COLLAPSE
  // fails harmlessly (EINVAL) on kernels before 6.1.
  if (madvise(p, n, MADV_HUGEPAGE) != 0) {
    return 0;
  }
  return madvise(p, n, MADV_COLLAPSE) == 0 ? n : 0;
#else
  (void)data;
  (void)bytes;
  return 0;
#endif
}

}  // namespace demcal::dem::detail
