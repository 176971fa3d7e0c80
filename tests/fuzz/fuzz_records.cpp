// libFuzzer target: bytes as a records file through records::read_run.
#include <cstddef>
#include <cstdint>

#include "entry_points.hpp"

// HDF5 allocates buffers of sizes it reads from the file, which a corrupt file makes huge: plain
// malloc then returns null and HDF5 reports an error, which AddressSanitizer must allow. HDF5 also
// keeps what it allocated for a file it gave up on, which is not a leak of demcal's.
extern "C" const char* __asan_default_options() {
  return "allocator_may_return_null=1:detect_leaks=0";
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static_cast<void>(demcal::fuzz::records_input(data, size));
  return 0;
}
