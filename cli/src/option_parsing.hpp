#pragma once
// Small helpers the subcommands share for values given on the command line.
#include <charconv>
#include <cmath>
#include <string>
#include <string_view>

#include <cstdint>

#include "demcal/records/hdf5_io.hpp"
#include "demcal/run/config_error.hpp"

namespace demcal::cli {

// An invalid command-line value (a usage error, exit code 2): the message names the option.
[[noreturn]] inline void fail_option(const std::string& option, const std::string& what) {
  throw run::ConfigError(option + ": " + what);
}

// A finite number, the whole of `text`; otherwise fail_option naming `option`.
inline double parse_number(std::string_view text, const std::string& option) {
  double v = 0.0;
  const auto* end = text.data() + text.size();
  const auto res = std::from_chars(text.data(), end, v);
  if (res.ec != std::errc() || res.ptr != end || !std::isfinite(v)) {
    fail_option(option, "expected a number, got \"" + std::string(text) + "\"");
  }
  return v;
}

// A size in bytes: a number with an optional unit, B, kB, MB, GB, TB (powers of 1000; K, M, G, T
// alone mean the same) or KiB, MiB, GiB, TiB (powers of 1024): "8GB", "500M", "1.5GiB", "4096".
inline std::uint64_t parse_byte_size(std::string_view text, const std::string& option) {
  const std::size_t unit_at = text.find_first_not_of("0123456789.eE+");
  const std::string_view unit = unit_at == std::string_view::npos ? "" : text.substr(unit_at);
  double scale = 0.0;
  static constexpr std::pair<std::string_view, double> kUnits[] = {{"", 1.0},
                                                                   {"B", 1.0},
                                                                   {"kB", 1e3},
                                                                   {"K", 1e3},
                                                                   {"MB", 1e6},
                                                                   {"M", 1e6},
                                                                   {"GB", 1e9},
                                                                   {"G", 1e9},
                                                                   {"TB", 1e12},
                                                                   {"T", 1e12},
                                                                   {"KiB", 1024.0},
                                                                   {"MiB", 1048576.0},
                                                                   {"GiB", 1073741824.0},
                                                                   {"TiB", 1099511627776.0}};
  for (const auto& [name, factor] : kUnits) {
    if (unit == name) {
      scale = factor;
    }
  }
  const std::string_view number = text.substr(0, text.size() - unit.size());
  double v = 0.0;
  const auto res = std::from_chars(number.data(), number.data() + number.size(), v);
  const double bytes = v * scale;
  if (scale == 0.0 || number.empty() || res.ec != std::errc() ||
      res.ptr != number.data() + number.size() || !(bytes >= 1.0) || bytes > 1.8e19) {
    fail_option(option, "expected a size such as 8GB, 500MB, 1.5GiB or a number of bytes, got \"" +
                            std::string(text) + "\"");
  }
  return static_cast<std::uint64_t>(bytes);
}

// The reading options of a records file from --max-memory ("" for the default budget).
inline records::ReadOptions record_read_options(const std::string& max_memory) {
  records::ReadOptions o;
  if (!max_memory.empty()) {
    o.max_bytes = parse_byte_size(max_memory, "--max-memory");
  }
  return o;
}

// The help text of --max-memory, for every command that reads records.
inline constexpr const char* kMaxMemoryHelp =
    "refuse a records file whose datasets claim more memory than this (e.g. 8GB; default: half "
    "the available memory, at least 1 GiB)";

}  // namespace demcal::cli
