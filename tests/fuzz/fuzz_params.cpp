// libFuzzer target: bytes as a parameter file through ModelParameters::from_toml (`demcal predict`)
// and report::parse_parameter_text (`demcal report`).
#include <cstddef>
#include <cstdint>

#include "entry_points.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static_cast<void>(demcal::fuzz::params_input(data, size));
  return 0;
}
