// libFuzzer target: names of [[custom]] tests through the config reader and
// `demcal export lammps` (lammps_entry.cpp).
#include <cstddef>
#include <cstdint>

#include "entry_points.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static_cast<void>(demcal::fuzz::lammps_names_input(data, size));
  return 0;
}
