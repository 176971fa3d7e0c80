#include "demcal/records/names.hpp"

#include <stdexcept>

#include "demcal/common/printable.hpp"

namespace demcal::records {

namespace {

bool is_alnum(char c) {
  return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9');
}

bool is_name_char(char c) {
  return is_alnum(c) || c == '_' || c == '.' || c == '+' || c == '-';
}

}  // namespace

std::string name_problem(std::string_view name, std::size_t max_length) {
  if (name.empty()) {
    return "is empty";
  }
  if (name.size() > max_length) {
    return "is " + std::to_string(name.size()) + " characters long, more than " +
           std::to_string(max_length);
  }
  for (const char c : name) {
    if (is_name_char(c)) {
      continue;
    }
    const auto u = static_cast<unsigned char>(c);
    if (u >= 0x20 && u < 0x7f) {
      return std::string("contains the character '") + c + "'";
    }
    return "contains the byte " + common::printable(std::string_view(&c, 1));
  }
  if (!is_alnum(name.front()) && name.front() != '_') {
    return std::string("starts with '") + name.front() + "'";
  }
  return "";
}

void check_name(std::string_view what, std::string_view name) {
  const std::string why = name_problem(name);
  if (why.empty()) {
    return;
  }
  throw std::invalid_argument(std::string(what) + " '" + common::printable(name) + "' " + why +
                              "; names are 1 to " + std::to_string(kMaxNameLength) +
                              " characters from A-Z a-z 0-9 _ . + -, the first a letter, digit "
                              "or _");
}

}  // namespace demcal::records
