#pragma once
// Strict reading of TOML tables for configs: every value is type- and range-checked, unknown keys
// are errors with the nearest valid key suggested, and every message names the file, line, key,
// the value given and what is allowed.
#include <cstdint>
#include <limits>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include <toml++/toml.h>

#include "errors.hpp"

namespace demcal::cli {

// A number as messages show it (ostream's default: 6 significant digits).
std::string format_number(double v);

// Levenshtein distance, for "did you mean" suggestions.
std::size_t edit_distance(const std::string& a, const std::string& b);

class TableReader {
 public:
  // prefix: dotted path of this table ("" for the root); source: file name for messages.
  TableReader(const toml::table* table, std::string prefix, std::string source,
              toml::source_region region = {});

  [[nodiscard]] bool present() const { return table_ != nullptr; }
  [[nodiscard]] bool has(const std::string& key) const;

  // Numbers accept integers and floats. The range is closed unless stated; error names the key.
  double number(const std::string& key, double fallback, double lo, double hi,
                const char* expected = nullptr);
  // A number that must be strictly positive (and finite).
  double positive(const std::string& key, double fallback);
  std::int64_t integer(const std::string& key, std::int64_t fallback, std::int64_t lo,
                       std::int64_t hi);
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

  TableReader table(const std::string& key);
  // Array of tables ([[key]]): one reader per element.
  std::vector<TableReader> tables(const std::string& key);

  // Throws for any key of this table not read (suggesting the nearest known key).
  void finish() const;

  // Throws a ConfigError located at the key (or at the table when the key is absent).
  [[noreturn]] void fail(const std::string& key, const std::string& what) const;

  [[nodiscard]] std::string path(const std::string& key) const;

 private:
  const toml::node* get(const std::string& key);
  std::string location(const toml::source_region& r) const;

  const toml::table* table_;
  std::string prefix_;
  std::string source_;
  toml::source_region region_;
  std::set<std::string> known_;
};

// Parses text (source names it in messages); parse errors become ConfigError with line/column.
// The text is first checked against the limits of common::check_toml_text() (nesting depth, line
// length, size: docs/config.md, "Limits"), a text beyond one a ConfigError "SOURCE:LINE: ...".
toml::table parse_toml(const std::string& text, const std::string& source);

// Reads a whole file (a config, a parameter file); a missing or unreadable file, or one larger
// than the size limit of TOML text, is a ConfigError naming what it is and the path.
std::string read_text_file(const std::string& path, const char* what);

}  // namespace demcal::cli
