# The demcal executable: subcommands and option parsing; the application logic of `demcal
# simulate`, the config reader included, is demcal::run (run/).

# examples/quick.toml compiled in: the default programme of `demcal run` and `simulate`.
set(_quick "${PROJECT_SOURCE_DIR}/examples/quick.toml")
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS "${_quick}")
file(READ "${_quick}" DEMCAL_QUICK_TOML)
configure_file(src/embedded_configs.hpp.in
  "${CMAKE_CURRENT_BINARY_DIR}/generated/embedded_configs.hpp" @ONLY)

# cli's own headers and the embedded config over demcal::run, whose config reader (sim_config.hpp)
# the fuzz targets and the tests of bad input call: one interface target for them and demcal.
add_library(demcal_cli_config INTERFACE)
target_include_directories(demcal_cli_config INTERFACE src "${CMAKE_CURRENT_BINARY_DIR}/generated")
target_link_libraries(demcal_cli_config INTERFACE demcal::run)

if(DEMCAL_FUZZ)
  return()  # the fuzz build needs only the config library
endif()

add_executable(demcal
  src/main.cpp
  src/memory_estimate.cpp
  src/output_lock.cpp
  src/cmd_fit.cpp
  src/fit_options.cpp
  src/cmd_lammps.cpp
  src/cmd_pack.cpp
  src/cmd_predict.cpp
  src/cmd_report.cpp
  src/cmd_run.cpp
  src/cmd_smoke.cpp
  src/simulate.cpp)
demcal_set_warnings(demcal)
target_include_directories(demcal PRIVATE "${PROJECT_BINARY_DIR}/generated")
target_link_libraries(demcal PRIVATE demcal_cli_config demcal::dem demcal::constitutive
                                     demcal::records demcal::calibration demcal::report demcal::run
                                     CLI11::CLI11 tomlplusplus::tomlplusplus)
# MPI comes with demcal::run (its private dependency): `mpirun -np K demcal simulate` spreads the
# tests over the ranks (docs/scale-out.md).
install(TARGETS demcal RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
add_dependencies(demcal demcal_version)
