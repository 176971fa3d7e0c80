#pragma once
// The strict reading of TOML input that every module shares (configs, parameter files):
// parse_toml() checks the limits of check_toml_text() before toml++ parses, TableReader reads one
// table with every value type- and range-checked and every key not read refused (with the nearest
// valid key suggested), and read_text_file() reads a file up to the size limit. Every error is a
// TomlError "SOURCE:LINE: KEY: DETAIL": the file, the line of the value (of the table when the
// key is absent), the dotted key and what was given against what is allowed. A module hands its
// own exception type in through a TomlRaise (the demcal executable maps each to an exit code).
#include <cstddef>
#include <cstdint>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <toml++/toml.h>

#include "demcal/common/number_format.hpp"  // format_number() of the messages

namespace demcal::common {

// One input error, in parts and as one line. what() is "SOURCE:LINE: KEY: DETAIL" (a syntax
// error "SOURCE:LINE:COLUMN: DETAIL"); a part that is empty (LINE or COLUMN 0) is left out with
// its separator. Control characters become \xNN (one_line()).
class TomlError : public std::runtime_error {
 public:
  TomlError(std::string source, std::size_t line, std::string key, std::string detail,
            std::size_t column = 0);
  [[nodiscard]] const std::string& source() const { return source_; }
  [[nodiscard]] std::size_t line() const { return line_; }
  [[nodiscard]] std::size_t column() const { return column_; }
  [[nodiscard]] const std::string& key() const { return key_; }
  [[nodiscard]] const std::string& detail() const { return detail_; }

 private:
  std::string source_;
  std::size_t line_;
  std::size_t column_;
  std::string key_;
  std::string detail_;
};

// Throws the module's own exception for `error` (built from its parts or its what()). When it is
// null, or returns, the TomlError itself is thrown.
using TomlRaise = void (*)(const TomlError& error);

// Levenshtein distance.
[[nodiscard]] std::size_t edit_distance(std::string_view a, std::string_view b);

// The candidate nearest to `key` when it is a near miss (fewer than 4 edits), else "".
[[nodiscard]] std::string nearest_key(std::string_view key,
                                      const std::vector<std::string>& candidates);

// "\"a\", \"b\", \"c\"": a list of allowed strings as messages show it.
[[nodiscard]] std::string quoted_list(const std::vector<std::string>& v);

// A value as messages show it: a string in quotes, "a table", "an array", else its TOML text.
[[nodiscard]] std::string show_value(const toml::node& n);

class TableReader {
 public:
  // table: null when the table is absent (every read gives its fallback); prefix: dotted path of
  // this table ("" for the root); source: the file name for messages; region: where an absent
  // table's errors point (its parent's).
  TableReader(const toml::table* table, std::string prefix, std::string source,
              toml::source_region region = {}, TomlRaise raise = nullptr);

  [[nodiscard]] bool present() const { return table_ != nullptr; }
  [[nodiscard]] bool has(const std::string& key) const;

  // Numbers accept integers and floats. The range is closed; `expected` replaces "a number in
  // [lo, hi]" in messages.
  double number(const std::string& key, double fallback, double lo, double hi,
                const char* expected = nullptr);
  // A number that must be strictly positive (and finite).
  double positive(const std::string& key, double fallback);
  std::int64_t integer(const std::string& key, std::int64_t fallback, std::int64_t lo,
                       std::int64_t hi, const char* expected = nullptr);
  bool boolean(const std::string& key, bool fallback);
  std::string string(const std::string& key, const std::string& fallback,
                     const std::vector<std::string>& allowed = {});
  std::vector<double> numbers(const std::string& key, const std::vector<double>& fallback,
                              double lo, double hi);
  std::vector<std::int64_t> integers(const std::string& key, std::int64_t lo, std::int64_t hi);
  std::vector<std::string> strings(const std::string& key, const std::vector<std::string>& fallback,
                                   const std::vector<std::string>& allowed);
  // Optional: empty when absent.
  std::optional<double> optional_positive(const std::string& key);
  // Any TOML number, nan and inf included (the caller checks the range); empty when absent.
  std::optional<double> optional_number(const std::string& key);

  // A key that must be there: absent, an error "missing, expected WHAT".
  void require(const std::string& key, const std::string& what) const;
  // Keys this table may hold that are read elsewhere or not at all: finish() accepts them.
  void accept(const std::vector<std::string>& keys);
  // The raw node (null when absent), the key counted as read.
  const toml::node* node(const std::string& key);
  // Every key of the table, in the table's order, each counted as read.
  std::vector<std::string> keys();

  TableReader table(const std::string& key);
  // Array of tables ([[key]]): one reader per element.
  std::vector<TableReader> tables(const std::string& key);

  // Throws for the first key of this table not read: "unknown key; did you mean 'P'?" for a near
  // miss, else "unknown key; expected one of: ..." (the keys read).
  void finish() const;

  // Throws the error located at the key's value (at the table when the key is absent).
  [[noreturn]] void fail(const std::string& key, const std::string& what) const;

  [[nodiscard]] std::string path(const std::string& key) const;
  // Line of the key's value (of the table when absent; 0 when unknown).
  [[nodiscard]] std::size_t line_of(const std::string& key) const;
  [[nodiscard]] const std::string& source() const { return source_; }

 private:
  const toml::node* get(const std::string& key);

  const toml::table* table_;
  std::string prefix_;
  std::string source_;
  toml::source_region region_;
  TomlRaise raise_;
  std::set<std::string> known_;
};

// Throws `error` through `raise` (see TomlRaise).
[[noreturn]] void raise_toml_error(const TomlError& error, TomlRaise raise);

// Parses text (source names it in messages) after the limits of check_toml_text() (nesting
// depth, line length, size: docs/config.md, "Limits"): beyond one, "SOURCE:LINE: what was
// exceeded and the limit"; a syntax error, "SOURCE:LINE:COLUMN: TOML syntax error: ...".
toml::table parse_toml(std::string_view text, const std::string& source, TomlRaise raise = nullptr);

// Reads a whole file, `what` naming it in messages ("config file", "parameter file"): a missing
// or unreadable file is "cannot open WHAT 'PATH'" / "cannot read WHAT 'PATH'", one larger than
// the size limit of TOML text "WHAT 'PATH' is larger than the limit of N bytes of TOML text"
// (refused without reading it whole).
std::string read_text_file(const std::string& path, const char* what, TomlRaise raise = nullptr);

}  // namespace demcal::common
