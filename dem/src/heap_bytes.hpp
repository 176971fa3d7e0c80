#pragma once
// Heap bytes held by a vector (its capacity), for the engine's memory accounting.
#include <cstddef>
#include <vector>

namespace demcal::dem::detail {

template <class T>
[[nodiscard]] std::size_t heap_bytes(const std::vector<T>& v) {
  return v.capacity() * sizeof(T);
}

}  // namespace demcal::dem::detail
