# The demcal executable: subcommands, config loading and validation, progress output.

# examples/quick.toml compiled in: the default programme of `demcal run` and `simulate`.
set(_quick "${PROJECT_SOURCE_DIR}/examples/quick.toml")
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS "${_quick}")
file(READ "${_quick}" DEMCAL_QUICK_TOML)
configure_file(src/embedded_configs.hpp.in
  "${CMAKE_CURRENT_BINARY_DIR}/generated/embedded_configs.hpp" @ONLY)

add_executable(demcal
  src/main.cpp
  src/cmd_fit.cpp
  src/cmd_predict.cpp
  src/cmd_report.cpp
  src/cmd_run.cpp
  src/cmd_smoke.cpp
  src/record_convert.cpp
  src/sim_config.cpp
  src/simulate.cpp
  src/toml_reader.cpp)
demcal_set_warnings(demcal)
target_include_directories(demcal PRIVATE src "${PROJECT_BINARY_DIR}/generated"
                                          "${CMAKE_CURRENT_BINARY_DIR}/generated")
target_link_libraries(demcal PRIVATE demcal::dem demcal::constitutive demcal::records
                                     demcal::calibration demcal::report
                                     CLI11::CLI11 tomlplusplus::tomlplusplus)
install(TARGETS demcal RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
add_dependencies(demcal demcal_version)
