#include "demcal/common/printable.hpp"

#include <array>

namespace demcal::common {

std::string printable(std::string_view text, std::size_t max_chars) {
  static constexpr std::array<char, 16> kHex = {'0', '1', '2', '3', '4', '5', '6', '7',
                                                '8', '9', 'a', 'b', 'c', 'd', 'e', 'f'};
  const bool cut = text.size() > max_chars;
  if (cut) {
    text = text.substr(0, max_chars);
  }
  std::string out;
  out.reserve(text.size() + 3);
  for (const char ch : text) {
    const auto c = static_cast<unsigned char>(ch);
    if (c == '\\') {
      out += "\\\\";
    } else if (c >= 0x20 && c < 0x7f) {
      out += ch;
    } else {
      out += "\\x";
      out += kHex[c >> 4];
      out += kHex[c & 0xf];
    }
  }
  if (cut) {
    out += "...";
  }
  return out;
}

std::string one_line(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (const char ch : text) {
    const auto c = static_cast<unsigned char>(ch);
    if (c < 0x20 || c == 0x7f) {
      out += printable(std::string_view(&ch, 1));
    } else {
      out += ch;
    }
  }
  return out;
}

}  // namespace demcal::common
