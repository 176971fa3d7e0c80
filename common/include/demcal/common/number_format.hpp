#pragma once
// Doubles as text. The shortest round-trip form is what files carry (parameter files, the CSV of
// `demcal predict`, the report's data and scripts, the config values handed to `demcal fit`'s
// options), so that a reader gets back the very double that was written; format_number() is the
// short form of messages.
#include <string>

namespace demcal::common {

// The shortest decimal text that std::from_chars (and strtod, toml++, Python's float) reads back
// as the same double: std::to_chars's plain form, the fewest significant digits that round-trip,
// in fixed or exponent notation, whichever is shorter (fixed on a tie): "0.1", "100", "10000",
// "1e+05", "1e-04", "-0". Infinities are "inf" and "-inf"; a NaN is "nan", or "-nan" with its sign
// bit set (its payload is not kept).
[[nodiscard]] std::string shortest_number(double v);

// shortest_number() with every NaN written "nan", its sign bit dropped: text for people and for
// gnuplot, where the sign of a NaN means nothing.
[[nodiscard]] std::string shortest_number_plain_nan(double v);

// A TOML float: shortest_number_plain_nan() with ".0" appended to finite text that has neither a
// '.' nor an exponent ("6" -> "6.0", "-0" -> "-0.0"), so that TOML reads the value back as a
// float, not an integer; "1e+20", "inf", "-inf" and "nan" stay as they are.
[[nodiscard]] std::string toml_float(double v);

// A number as messages show it: ostream's default, %g with 6 significant digits ("0.333333",
// "1e+20"); not a round trip.
[[nodiscard]] std::string format_number(double v);

}  // namespace demcal::common
