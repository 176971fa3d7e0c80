# test_calibration: SHA-256 against FIPS 180 examples, the least-squares engine against NIST StRD
# certified values, the global start on a multi-minimum problem, rank-deficiency reporting,
# recovery of known parameters from synthetic records, the coverage of the standard errors over
# many noise seeds, degenerate data, the parameter file, and
# the replica spread.
demcal_add_test(calibration
  SOURCES
    sha256_test.cpp
    least_squares_test.cpp
    recovery_test.cpp
    coverage_test.cpp
    degenerate_test.cpp
    parameter_file_test.cpp
    replicas_test.cpp
    power_form_test.cpp
    branches_test.cpp
    overshoot_test.cpp
  LIBS demcal::calibration tomlplusplus::tomlplusplus)
