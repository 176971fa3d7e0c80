# demcal::common: small utilities for the modules that read untrusted input (configs, records,
# parameter files): printable() for error messages, check_toml_text() (the limits of TOML text
# before toml++ parses it), the strict TOML reading layer (toml_reader.hpp: typed, range-checked
# reads, unknown keys refused, "FILE:LINE: KEY: what" errors), toml_basic_string() (TOML strings
# written by hand), available_memory() and the number formats (number_format.hpp: the shortest
# round-trip text of a double that files carry, and the short form of messages). Depends on toml++
# and fmt; every module may use it.
demcal_add_library(common SOURCES
  src/memory.cpp
  src/number_format.cpp
  src/printable.cpp
  src/toml_guard.cpp
  src/toml_reader.cpp
  src/toml_string.cpp)
target_link_libraries(demcal_common PUBLIC tomlplusplus::tomlplusplus PRIVATE fmt::fmt)
