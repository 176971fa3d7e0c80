#pragma once
// A check of TOML text before toml++ parses it. toml++ 3.3 recurses once per level of the
// document it builds (a table per segment of a dotted key or of a [table] header), with no limit:
// `a.a.a...a = 1` or `[a.a...a]` with 50,000 segments overflows the stack (SIGSEGV) in every
// command that reads the text. check_toml_text() refuses such text first, with a small lexer that
// knows the four TOML string forms and comments, so that dots and brackets inside them do not
// count. Run it on every text before toml::parse (configs, parameter files, a records file's
// config_text, manifests); docs/config.md, "Limits", states the figures.
#include <cstddef>
#include <stdexcept>
#include <string>
#include <string_view>

namespace demcal::common {

struct TomlLimits {
  // Nesting depth of a value: the segments of the current [table] / [[array]] header, plus the
  // segments of its dotted key (and of the keys of the inline tables around it), plus one per
  // [ or { open around it. `x = 1` has depth 1, `[a.b]` then `c = [[0]]` has 5. toml++ builds
  // at most twice that many levels (a header segment that names an array of tables stands for the
  // array and its last table); it crashes at about 30,000. The files demcal ships and writes reach
  // 7 (the correlation matrices of the parameter file).
  std::size_t max_depth = 32;
  // Bytes of one line, without its line break. Every line demcal writes is far shorter; the
  // longest is a string value: a path of PATH_MAX (4096) bytes escaped is at most 24 KiB.
  std::size_t max_line_bytes = std::size_t{64} * 1024;
  // Bytes of the whole text: about 200 times the shipped parameter file of the paper's programme
  // (42 kB with 12 shear tests), and thousands of times any config.
  std::size_t max_bytes = std::size_t{8} * 1024 * 1024;
};

// A text beyond a limit. what() is one line, "SOURCE:LINE: DETAIL", where DETAIL names the
// limit exceeded and its value; source and detail are printable ASCII.
class TomlLimitError : public std::runtime_error {
 public:
  TomlLimitError(const std::string& source, std::size_t line, const std::string& detail);
  [[nodiscard]] std::size_t line() const { return line_; }
  [[nodiscard]] const std::string& detail() const { return detail_; }

 private:
  std::size_t line_;
  std::string detail_;
};

// Throws TomlLimitError when `text` exceeds a limit; `source` names it in the message (cut to
// 1024 bytes, through printable()). One pass, no recursion, O(size). The text need not be valid
// TOML (toml++ reports syntax errors): the count follows the TOML grammar, so the bound above
// holds for every valid text, and for invalid text up to its first error, where toml++ stops.
void check_toml_text(std::string_view text, std::string_view source, const TomlLimits& limits = {});

}  // namespace demcal::common
