#pragma once
// cli's names for the configs' strict TOML reading (demcal/run/config_reader.hpp): the shared
// reader of common/ whose errors are ConfigError "FILE:LINE: KEY: what".
// Only the fuzz targets (tests/fuzz/entry_points.cpp, lammps_entry.cpp) include this header; cli/
// names run:: and common:: itself. It goes when they do too.
#include "demcal/run/config_reader.hpp"
#include "errors.hpp"

namespace demcal::cli {

using common::edit_distance;
using common::format_number;
using run::parse_toml;
using run::raise_config_error;
using run::read_text_file;
using run::TableReader;

}  // namespace demcal::cli
