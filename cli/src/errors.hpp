#pragma once
// The error the demcal executable reports with exit code 2: the command line, the config or an
// input file is wrong, and nothing was computed (docs/troubleshooting.md, "Exit codes").
#include <stdexcept>

namespace demcal::cli {

// A usage, config or input-file error; what() is the full one-line message (for a config: file,
// line, key, the value given and what is allowed).
class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace demcal::cli
