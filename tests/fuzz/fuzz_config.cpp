// libFuzzer target: config text through the parse and validation of `demcal simulate`.
#include <cstddef>
#include <cstdint>

#include "entry_points.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static_cast<void>(demcal::fuzz::config_input(data, size));
  return 0;
}
