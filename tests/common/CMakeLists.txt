# test_common: the TOML guard against hand-written hostile texts (50,000-level keys and headers,
# deep arrays and inline tables, strings and comments full of dots and brackets), against the
# files the project ships, and against toml++'s own count; the strict reading layer's values and
# messages; the TOML string writer against toml++; the number formats (shortest round trip of
# random doubles, special values, integers, TOML floats read back by toml++).
demcal_add_test(common
  SOURCES
    number_format_test.cpp
    toml_guard_test.cpp
    toml_reader_test.cpp
    toml_string_test.cpp
  LIBS demcal::common tomlplusplus::tomlplusplus)
target_compile_definitions(test_common PRIVATE DEMCAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# End to end (label cli): configs with a 50,000-level dotted key or table header, which crashed
# toml++ (SIGSEGV), are refused with exit code 2 and one line naming the file, the line and the
# limit. The texts are written at configure time; expect_refusal.sh checks status, lines, text.
if(TARGET demcal)
  string(REPEAT ".a" 49999 _segments)
  set(_deep_key "${CMAKE_CURRENT_BINARY_DIR}/deep_key.toml")
  set(_deep_header "${CMAKE_CURRENT_BINARY_DIR}/deep_header.toml")
  file(WRITE "${_deep_key}" "[particles]\ncount = 100\n\na${_segments} = 1\n")
  file(WRITE "${_deep_header}" "# line 1\n[a${_segments}]\n")
  set(_expect "${CMAKE_CURRENT_SOURCE_DIR}/expect_refusal.sh")
  set(_depth "TOML nesting depth exceeds the limit of 32")
  add_test(NAME cli.simulate.deep_key_refused
    COMMAND sh "${_expect}" "^demcal: error: .*deep_key\\.toml:4: ${_depth}"
            $<TARGET_FILE:demcal> simulate "${_deep_key}" --dry-run)
  add_test(NAME cli.simulate.deep_header_refused
    COMMAND sh "${_expect}" "^demcal: error: .*deep_header\\.toml:2: ${_depth}"
            $<TARGET_FILE:demcal> simulate "${_deep_header}" --dry-run)
  set_tests_properties(cli.simulate.deep_key_refused cli.simulate.deep_header_refused
    PROPERTIES LABELS "cli;common")
endif()
