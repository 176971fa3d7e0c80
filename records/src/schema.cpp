#include "demcal/records/schema.hpp"

#include <stdexcept>

#include "demcal/common/printable.hpp"

namespace demcal::records {

std::optional<Mode> find_mode(std::string_view name) {
  for (const ModeName& m : kModes) {
    if (m.name == name) {
      return m.mode;
    }
  }
  return std::nullopt;
}

bool is_mode(std::string_view name) {
  return find_mode(name).has_value();
}

std::string mode_problem(std::string_view name) {
  if (is_mode(name)) {
    return "";
  }
  return "mode '" + common::printable(name) + "' is not one of " + mode_list();
}

Mode parse_mode(std::string_view name) {
  if (const std::optional<Mode> m = find_mode(name)) {
    return *m;
  }
  throw std::invalid_argument(mode_problem(name));
}

std::string mode_list() {
  std::string out;
  for (std::size_t i = 0; i < kModes.size(); ++i) {
    if (i > 0) {
      out += i + 1 == kModes.size() ? " or " : ", ";
    }
    out += kModes[i].name;
  }
  return out;
}

std::optional<Column> find_column(std::string_view name) {
  for (std::size_t k = 0; k < kColumnCount; ++k) {
    const ColumnSpec& c = spec(static_cast<Column>(k));
    if (c.name == name) {
      return c.column;
    }
  }
  return std::nullopt;
}

}  // namespace demcal::records
