# One GoogleTest binary per module (tests/<module>/, tests/run/ for the application layer run/),
# end-to-end tests of the CLI, and the regression test of the fuzz targets (tests/fuzz/).

# demcal_add_test(<module> SOURCES ... LIBS ...): builds test_<module> and registers its tests.
function(demcal_add_test module)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(test_${module} ${ARG_SOURCES})
  demcal_set_warnings(test_${module})
  target_link_libraries(test_${module} PRIVATE ${ARG_LIBS} GTest::gtest_main)
  target_compile_definitions(test_${module} PRIVATE
    DEMCAL_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data")
  # tests/common/scratch_dir.hpp: the scratch folders of every module's tests.
  target_include_directories(test_${module} PRIVATE "${PROJECT_SOURCE_DIR}/tests/common")
  gtest_discover_tests(test_${module}
    WORKING_DIRECTORY "${CMAKE_CURRENT_BINARY_DIR}"
    DISCOVERY_TIMEOUT 60
    PROPERTIES LABELS ${module})
endfunction()

add_subdirectory(common)
add_subdirectory(dem)
add_subdirectory(records)
add_subdirectory(constitutive)
add_subdirectory(calibration)
add_subdirectory(report)
add_subdirectory(run)
add_subdirectory(cli)
add_subdirectory(fuzz)
