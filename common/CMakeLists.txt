# demcal::common: small utilities for the modules that read untrusted input (configs, records,
# parameter files): printable() for error messages, the memory available to the process. No
# dependencies; every module may use it.
demcal_add_library(common SOURCES
  src/memory.cpp
  src/printable.cpp)
