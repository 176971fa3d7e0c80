# demcal::common: small text utilities for the modules that read untrusted input (configs, records,
# parameter files): printable() for error messages. No dependencies; every module may use it.
demcal_add_library(common SOURCES
  src/printable.cpp)
