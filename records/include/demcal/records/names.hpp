#pragma once
// The character set of record names (docs/data-format.md, "Names"; docs/security.md). The test
// modes are in schema.hpp, included here for is_mode() and mode_list(). Names of tests, snapshots
// and series columns reach other languages (gnuplot scripts, HTML, TOML, shell scripts, LAMMPS
// decks) through the report and the exports, so they are checked where they enter: the config
// reader, the records reader and the importers.
#include <cstddef>
#include <string>
#include <string_view>

#include "demcal/records/schema.hpp"

namespace demcal::records {

// A name is 1 to kMaxNameLength characters from A-Z a-z 0-9 _ . + -, the first a letter, a digit
// or '_'. Plain ASCII with no quote, space, '$', '`', '\', ';', ',' or control character: the
// same name is safe as a file name, a CSV cell, a shell word and a string in every emitted
// language.
inline constexpr std::size_t kMaxNameLength = 64;

// "" when `name` is a valid name, else why not ("is empty", "contains the character '$'", ...).
// `max_length` other than kMaxNameLength serves file names made of names (LAMMPS exports).
[[nodiscard]] std::string name_problem(std::string_view name,
                                       std::size_t max_length = kMaxNameLength);

// Throws std::invalid_argument("<what> '<name>' <why>; names are ...") when `name` is not valid;
// the name is quoted with common::printable().
void check_name(std::string_view what, std::string_view name);

}  // namespace demcal::records
