#pragma once
// Untrusted text inside an error message: a name from a records file or a config may hold control
// characters (a terminal escape, a newline that forges a second message line) or be very long.
#include <cstddef>
#include <string>
#include <string_view>

namespace demcal::common {

// `text` as one printable line: bytes outside printable ASCII (0x20-0x7e) become \xNN, a
// backslash becomes \\, and text longer than `max_chars` bytes is cut there with "..." appended.
[[nodiscard]] std::string printable(std::string_view text, std::size_t max_chars = 80);

// `text` kept whole and as it is, except that control characters (0x00-0x1f, 0x7f) become \xNN:
// for a message built from parts of which some are untrusted and some already printable().
[[nodiscard]] std::string one_line(std::string_view text);

}  // namespace demcal::common
