#include "demcal/common/number_format.hpp"

#include <array>
#include <charconv>
#include <cmath>

#include <fmt/format.h>

namespace demcal::common {

std::string shortest_number(double v) {
  // The longest shortest form has 24 characters ("-2.2250738585072014e-308").
  std::array<char, 32> buf{};
  const auto res = std::to_chars(buf.data(), buf.data() + buf.size(), v);
  return std::string(buf.data(), res.ptr);
}

std::string shortest_number_plain_nan(double v) {
  return std::isnan(v) ? std::string("nan") : shortest_number(v);
}

std::string toml_float(double v) {
  std::string s = shortest_number_plain_nan(v);
  if (std::isfinite(v) && s.find_first_of(".e") == std::string::npos) {
    s += ".0";
  }
  return s;
}

std::string format_number(double v) {
  return fmt::format("{:g}", v);  // ostream's default, %g with 6 significant digits
}

}  // namespace demcal::common
