# The demcal executable: subcommands, config loading and validation, progress output.
add_executable(demcal
  src/main.cpp
  src/cmd_predict.cpp
  src/cmd_smoke.cpp)
demcal_set_warnings(demcal)
target_include_directories(demcal PRIVATE src "${PROJECT_BINARY_DIR}/generated")
target_link_libraries(demcal PRIVATE demcal::dem demcal::constitutive CLI11::CLI11)
install(TARGETS demcal RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
