# demcal::common: small utilities for the modules that read untrusted input (configs, records,
# parameter files): printable() for error messages, check_toml_text() (the limits of TOML text
# before toml++ parses it), toml_basic_string() (TOML strings written by hand) and
# available_memory(). No dependencies; every module may use it.
demcal_add_library(common SOURCES
  src/memory.cpp
  src/printable.cpp
  src/toml_guard.cpp
  src/toml_string.cpp)
