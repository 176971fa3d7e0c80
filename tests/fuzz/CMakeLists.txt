# The entry points of the fuzz targets (entry_points.hpp): in the normal build, the regression
# test that replays corpus/ and crashes/ through them; with DEMCAL_FUZZ=ON (clang, scripts/fuzz),
# the libFuzzer targets fuzz_config, fuzz_records, fuzz_params and fuzz_fit_report.

add_library(demcal_fuzz_entries STATIC
  entry_points.cpp fit_report_entry.cpp fuzz_util.cpp)
demcal_set_warnings(demcal_fuzz_entries)
target_include_directories(demcal_fuzz_entries PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}"
                           PRIVATE "${PROJECT_SOURCE_DIR}/tests/calibration")
target_compile_definitions(demcal_fuzz_entries PRIVATE DEMCAL_FUZZ_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
target_link_libraries(demcal_fuzz_entries
  PUBLIC demcal_cli_config demcal::records demcal::constitutive
         demcal::calibration demcal::report demcal::common)

if(DEMCAL_FUZZ)
  foreach(target config records params fit_report)
    add_executable(fuzz_${target} fuzz_${target}.cpp)
    demcal_set_warnings(fuzz_${target})
    target_link_libraries(fuzz_${target} PRIVATE demcal_fuzz_entries)
    target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
  endforeach()
  return()
endif()

demcal_add_test(fuzz SOURCES regression_test.cpp LIBS demcal_fuzz_entries)
target_compile_definitions(test_fuzz PRIVATE DEMCAL_FUZZ_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
