#pragma once
// The error the demcal executable reports with exit code 2: the command line, the config or an
// input file is wrong, and nothing was computed (docs/troubleshooting.md, "Exit codes"). The
// config reader throws it; cli/ throws it too for options and input files.
#include <stdexcept>
#include <string>

#include "demcal/common/printable.hpp"

namespace demcal::run {

// A usage, config or input-file error; what() is the full one-line message (for a config: file,
// line, key, the value given and what is allowed). Control characters of untrusted parts (a key,
// a value) are shown as \xNN, so the message stays one line.
class ConfigError : public std::runtime_error {
 public:
  explicit ConfigError(const std::string& what) : std::runtime_error(common::one_line(what)) {}
};

}  // namespace demcal::run
