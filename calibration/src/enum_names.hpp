#pragma once
// One table of (value, name) pairs per option enum serves both directions: the name written to
// the parameter file and the parsing of command-line and file values.
#include <array>
#include <optional>
#include <string_view>
#include <utility>

namespace demcal::calibration::detail {

template <typename E, std::size_t N>
using EnumNames = std::array<std::pair<E, std::string_view>, N>;

// The name of `value` (the first entry's name if the table lacks it).
template <typename E, std::size_t N>
std::string_view name_of(const EnumNames<E, N>& table, E value) {
  for (const auto& [v, name] : table) {
    if (v == value) {
      return name;
    }
  }
  return table[0].second;
}

// The value named `name`, or nullopt.
template <typename E, std::size_t N>
std::optional<E> value_of(const EnumNames<E, N>& table, std::string_view name) {
  for (const auto& [v, n] : table) {
    if (n == name) {
      return v;
    }
  }
  return std::nullopt;
}

}  // namespace demcal::calibration::detail
