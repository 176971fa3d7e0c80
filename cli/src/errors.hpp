#pragma once
// cli's name for the error reported with exit code 2 (demcal/run/config_error.hpp): a usage,
// config or input-file error, nothing computed.
#include "demcal/run/config_error.hpp"

namespace demcal::cli {

using run::ConfigError;

}  // namespace demcal::cli
