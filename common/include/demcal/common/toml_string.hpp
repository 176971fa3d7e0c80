#pragma once
// TOML strings written by hand (the model part of the parameter file, the LAMMPS manifest): a
// name or a path can hold ''' or """, a line break or a control character, and written raw it
// ends the string early and forges keys and tables of its own.
#include <string>
#include <string_view>

namespace demcal::common {

// `text` as a TOML basic string, quotes included, in printable ASCII only: " and \ escaped,
// \b \t \n \f \r by name, the other control characters and DEL as \u00XX, every valid UTF-8
// character as \uXXXX or \UXXXXXXXX (so the string reads back to the same bytes), and each byte
// of invalid UTF-8 (a stray continuation byte, an overlong form, a surrogate, a truncated
// sequence) as \u00XX: TOML strings are Unicode, so such bytes read back as U+0080..U+00FF, as
// toml++'s own formatter writes them. Usable as a value and as a quoted key.
[[nodiscard]] std::string toml_basic_string(std::string_view text);

}  // namespace demcal::common
