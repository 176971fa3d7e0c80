# test_common: the TOML guard against hand-written hostile texts (50,000-level keys and headers,
# deep arrays and inline tables, strings and comments full of dots and brackets), against the
# files the project ships, and against toml++'s own count; the TOML string writer against toml++.
demcal_add_test(common
  SOURCES
    toml_guard_test.cpp
    toml_string_test.cpp
  LIBS demcal::common tomlplusplus::tomlplusplus)
target_compile_definitions(test_common PRIVATE DEMCAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
