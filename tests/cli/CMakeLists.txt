# End-to-end checks of the demcal executable.
add_test(NAME cli.version COMMAND demcal --version)
set_tests_properties(cli.version PROPERTIES PASS_REGULAR_EXPRESSION "^demcal [0-9]+\\.[0-9]+\\.[0-9]+")
add_test(NAME cli.no_subcommand COMMAND demcal)
set_tests_properties(cli.no_subcommand PROPERTIES WILL_FAIL TRUE)
add_test(NAME cli.smoke COMMAND demcal smoke -n 200 --nu 0.7 --rate-tc 1e-3)
set_tests_properties(cli.smoke PROPERTIES PASS_REGULAR_EXPRESSION "relaxed .* nu 0\\.70")

# test_inputs.cpp damages records with the HDF5 C API and fits synthetic records
# (tests/calibration/synthetic.hpp).
find_package(HDF5 REQUIRED COMPONENTS C)
demcal_add_test(cli SOURCES test_simulate.cpp test_inputs.cpp test_fit_config.cpp test_pack.cpp test_shipped_data.cpp
                        test_mpi.cpp test_lammps.cpp test_untrusted.cpp
                LIBS demcal::records demcal::constitutive demcal_lammps_io HDF5::HDF5)
target_include_directories(test_cli PRIVATE "${PROJECT_SOURCE_DIR}/tests/calibration")
target_compile_definitions(test_cli PRIVATE DEMCAL_EXE="$<TARGET_FILE:demcal>"
  DEMCAL_FUZZ_CRASHES_DIR="${PROJECT_SOURCE_DIR}/tests/fuzz/crashes"
  DEMCAL_SHIPPED_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
if(DEMCAL_HAVE_MPI)
  target_compile_definitions(test_cli PRIVATE DEMCAL_TEST_MPI)
endif()
add_dependencies(test_cli demcal)
