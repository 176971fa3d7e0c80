#pragma once
// cli's name for the error reported with exit code 2 (demcal/run/config_error.hpp): a usage,
// config or input-file error, nothing computed.
// Only the fuzz targets (tests/fuzz/entry_points.cpp, lammps_entry.cpp) include this header; cli/
// names run:: and common:: itself. It goes when they do too.
#include "demcal/run/config_error.hpp"

namespace demcal::cli {

using run::ConfigError;

}  // namespace demcal::cli
