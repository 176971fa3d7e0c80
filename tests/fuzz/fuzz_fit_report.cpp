// libFuzzer target: a seed record edited by the input (fit_report_entry.cpp), written, read back,
// calibrated and reported on, as `demcal fit` and `demcal report` do.
#include <cstddef>
#include <cstdint>

#include "entry_points.hpp"

// As in fuzz_records: HDF5 may ask for huge buffers and keeps what it allocated for a file it gave
// up on.
extern "C" const char* __asan_default_options() {
  return "allocator_may_return_null=1:detect_leaks=0";
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static_cast<void>(demcal::fuzz::fit_report_input(data, size));
  return 0;
}
