#pragma once
// The configs' view of the shared strict TOML reading (demcal/common/toml_reader.hpp): the same
// reader, whose errors are ConfigError (exit code 2) "FILE:LINE: KEY: what was given, what is
// allowed".
#include <string>
#include <vector>

#include <toml++/toml.h>

#include "demcal/common/toml_reader.hpp"
#include "demcal/run/config_error.hpp"

namespace demcal::run {

using common::edit_distance;
using common::format_number;

// Throws e as a ConfigError (its what(), one line).
[[noreturn]] void raise_config_error(const common::TomlError& e);

// common::TableReader raising ConfigError, down to its subtables.
class TableReader : public common::TableReader {
 public:
  // prefix: dotted path of this table ("" for the root); source: file name for messages.
  TableReader(const toml::table* table, std::string prefix, std::string source,
              toml::source_region region = {});

  TableReader table(const std::string& key);
  std::vector<TableReader> tables(const std::string& key);

 private:
  explicit TableReader(common::TableReader reader);
};

// common::parse_toml() and common::read_text_file() raising ConfigError.
toml::table parse_toml(const std::string& text, const std::string& source);
std::string read_text_file(const std::string& path, const char* what);

}  // namespace demcal::run
