#include "demcal/run/config_reader.hpp"

#include <utility>

namespace demcal::run {

void raise_config_error(const common::TomlError& e) {
  throw ConfigError(e.what());
}

TableReader::TableReader(const toml::table* table, std::string prefix, std::string source,
                         toml::source_region region)
    : common::TableReader(table, std::move(prefix), std::move(source), std::move(region),
                          &raise_config_error) {}

TableReader::TableReader(common::TableReader reader) : common::TableReader(std::move(reader)) {}

TableReader TableReader::table(const std::string& key) {
  return TableReader(common::TableReader::table(key));
}

std::vector<TableReader> TableReader::tables(const std::string& key) {
  std::vector<TableReader> out;
  for (common::TableReader& t : common::TableReader::tables(key)) {
    out.push_back(TableReader(t));
  }
  return out;
}

toml::table parse_toml(const std::string& text, const std::string& source) {
  return common::parse_toml(text, source, &raise_config_error);
}

std::string read_text_file(const std::string& path, const char* what) {
  return common::read_text_file(path, what, &raise_config_error);
}

}  // namespace demcal::run
