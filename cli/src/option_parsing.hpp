#pragma once
// Small helpers the subcommands share for values given on the command line.
#include <charconv>
#include <cmath>
#include <string>
#include <string_view>

#include "errors.hpp"

namespace demcal::cli {

// An invalid command-line value (a usage error, exit code 2): the message names the option.
[[noreturn]] inline void FailOption(const std::string& option, const std::string& what) {
  throw ConfigError(option + ": " + what);
}

// A finite number, the whole of `text`; otherwise FailOption naming `option`.
inline double ParseNumber(std::string_view text, const std::string& option) {
  double v = 0.0;
  const auto* end = text.data() + text.size();
  const auto res = std::from_chars(text.data(), end, v);
  if (res.ec != std::errc() || res.ptr != end || !std::isfinite(v)) {
    FailOption(option, "expected a number, got \"" + std::string(text) + "\"");
  }
  return v;
}

}  // namespace demcal::cli
