# End-to-end checks of the demcal executable. tests/common/expect_success.sh requires exit status 0
# and a line of output matching the pattern (PASS_REGULAR_EXPRESSION alone ignores the status).
set(_expect_success "${PROJECT_SOURCE_DIR}/tests/common/expect_success.sh")
add_test(NAME cli.version
  COMMAND sh "${_expect_success}" "^demcal [0-9]+\\.[0-9]+\\.[0-9]+"
          $<TARGET_FILE:demcal> --version)
add_test(NAME cli.no_subcommand COMMAND demcal)
set_tests_properties(cli.no_subcommand PROPERTIES WILL_FAIL TRUE)
add_test(NAME cli.smoke
  COMMAND sh "${_expect_success}" "^relaxed .* nu 0\\.70"
          $<TARGET_FILE:demcal> smoke -n 200 --nu 0.7 --rate-tc 1e-3)

# inputs_test.cpp damages records with the HDF5 C API and fits synthetic records
# (tests/calibration/synthetic.hpp).
find_package(HDF5 REQUIRED COMPONENTS C)
demcal_add_test(cli SOURCES simulate_test.cpp inputs_test.cpp fit_config_test.cpp pack_test.cpp shipped_data_test.cpp
                        mpi_test.cpp lammps_test.cpp untrusted_test.cpp
                LIBS demcal::records demcal::constitutive demcal::run HDF5::HDF5)
# tests/run/lammps_helpers.hpp: the dumps of the import refusals.
target_include_directories(test_cli PRIVATE "${PROJECT_SOURCE_DIR}/tests/calibration"
                                            "${PROJECT_SOURCE_DIR}/tests/run")
target_compile_definitions(test_cli PRIVATE DEMCAL_EXE="$<TARGET_FILE:demcal>"
  DEMCAL_FUZZ_CRASHES_DIR="${PROJECT_SOURCE_DIR}/tests/fuzz/crashes"
  DEMCAL_SHIPPED_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
if(DEMCAL_HAVE_MPI)
  target_compile_definitions(test_cli PRIVATE DEMCAL_TEST_MPI)
endif()
add_dependencies(test_cli demcal)
