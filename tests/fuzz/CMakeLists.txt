# The entry points of the fuzz targets (entry_points.hpp): in the normal build, the regression
# test that replays corpus/ and crashes/ through them; with DEMCAL_FUZZ=ON (clang, scripts/fuzz),
# the libFuzzer targets fuzz_config, fuzz_records, fuzz_params, fuzz_fit_report and
# fuzz_lammps_names.

# `demcal export lammps` is no library of its own: its subcommand (cli/src/cmd_lammps.cpp, with the
# output lock it takes) is compiled here as it is over run/'s deck writer (demcal_cli_config links
# demcal::run), and fuzz_lammps_names drives it through cli::add_export_command(). Not under the
# project's warning set: cli/ builds these files with its own.
set(_cli "${PROJECT_SOURCE_DIR}/cli/src")
add_library(demcal_fuzz_lammps_export STATIC
  "${_cli}/cmd_lammps.cpp" "${_cli}/output_lock.cpp")
target_include_directories(demcal_fuzz_lammps_export PRIVATE "${PROJECT_BINARY_DIR}/generated")
target_link_libraries(demcal_fuzz_lammps_export PUBLIC demcal_cli_config demcal::dem
                                                       demcal::records CLI11::CLI11
                                                       tomlplusplus::tomlplusplus)
add_dependencies(demcal_fuzz_lammps_export demcal_version)

add_library(demcal_fuzz_entries STATIC
  entry_points.cpp fit_report_entry.cpp fuzz_util.cpp lammps_entry.cpp)
demcal_set_warnings(demcal_fuzz_entries)
target_include_directories(demcal_fuzz_entries PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}"
                           PRIVATE "${PROJECT_SOURCE_DIR}/tests/calibration")
target_compile_definitions(demcal_fuzz_entries PRIVATE DEMCAL_FUZZ_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
target_link_libraries(demcal_fuzz_entries
  PUBLIC demcal_cli_config demcal_fuzz_lammps_export demcal::records demcal::constitutive
         demcal::calibration demcal::report demcal::common CLI11::CLI11)
# fit_report_entry.cpp writes mode names the records API cannot hold into the file (HDF5 C API).
find_package(HDF5 REQUIRED COMPONENTS C)
target_link_libraries(demcal_fuzz_entries PRIVATE HDF5::HDF5)

if(DEMCAL_FUZZ)
  foreach(target config records params fit_report lammps_names)
    add_executable(fuzz_${target} fuzz_${target}.cpp)
    demcal_set_warnings(fuzz_${target})
    target_link_libraries(fuzz_${target} PRIVATE demcal_fuzz_entries)
    target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
  endforeach()
  return()
endif()

demcal_add_test(fuzz SOURCES regression_test.cpp LIBS demcal_fuzz_entries)
target_compile_definitions(test_fuzz PRIVATE DEMCAL_FUZZ_DIR="${CMAKE_CURRENT_SOURCE_DIR}")

# fuzz_replay TARGET FILE...: an input through an entry point, with its verdict (replay.cpp).
add_executable(fuzz_replay replay.cpp)
demcal_set_warnings(fuzz_replay)
target_link_libraries(fuzz_replay PRIVATE demcal_fuzz_entries)
