# test_constitutive: the laws against an independent table, Jet derivatives against finite
# differences, the evolution law against RK4, property tests over random valid parameters, the
# parameter file, and the material-point driver. Ceres is used here for ceres::Jet only.
find_package(Ceres REQUIRED)
demcal_add_test(constitutive
  SOURCES
    laws_test.cpp
    jet_test.cpp
    evolution_test.cpp
    property_test.cpp
    parameters_test.cpp
    driver_test.cpp
    overshoot_test.cpp
  LIBS demcal::constitutive Ceres::ceres)
# This module's own data files (parameter files) live beside its tests.
target_compile_definitions(test_constitutive PRIVATE
  DEMCAL_CONSTITUTIVE_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data")

# End-to-end runs of `demcal predict` (label cli), when the executable is part of the build: runs
# must exit with status 0 and print the expected line (tests/common/expect_success.sh), refusals
# exit with an error status and one line (tests/common/expect_refusal.sh).
if(TARGET demcal)
  set(_data "${CMAKE_CURRENT_SOURCE_DIR}/data")
  set(_expect_success "${PROJECT_SOURCE_DIR}/tests/common/expect_success.sh")
  set(_expect_refusal "${PROJECT_SOURCE_DIR}/tests/common/expect_refusal.sh")
  add_test(NAME cli.predict.uni
    COMMAND sh "${_expect_success}" "^wrote 199 rows .*final nu = 0\\.82, p\\* = 0\\.0957"
            $<TARGET_FILE:demcal> predict "${_data}/paper.toml" --path uni --nu0 0.673 --nu-max 0.82
            -o "${CMAKE_CURRENT_BINARY_DIR}/predict_uni.csv")
  add_test(NAME cli.predict.d2_reverse
    COMMAND sh "${_expect_success}" "2 segments; final nu = 0\\.75, .* s = -0\\.24"
            $<TARGET_FILE:demcal> predict "${_data}/paper.toml" --path d2 --nu0 0.75 --eps-dev 0.3
            --reverse -o "${CMAKE_CURRENT_BINARY_DIR}/predict_d2.csv")
  add_test(NAME cli.predict.bad_parameter_file
    COMMAND sh "${_expect_refusal}"
            "^demcal: error: .*bad_alpha\\.toml:8: isotropic\\.alpha: .*must be > 0"
            $<TARGET_FILE:demcal> predict "${_data}/bad_alpha.toml" --path uni
            -o "${CMAKE_CURRENT_BINARY_DIR}/predict_bad.csv")
  set_tests_properties(cli.predict.uni cli.predict.d2_reverse cli.predict.bad_parameter_file
    PROPERTIES LABELS cli)
  # A parameter file with a 50,000-level dotted key on line 3 (it crashed toml++): exit code 2,
  # one line naming the file, the line and the limit (tests/common/expect_refusal.sh).
  string(REPEAT ".a" 49999 _segments)
  file(READ "${_data}/paper.toml" _paper)
  set(_deep "${CMAKE_CURRENT_BINARY_DIR}/deep_params.toml")
  file(WRITE "${_deep}" "# line 1\n\nx${_segments} = 1\n${_paper}")
  add_test(NAME cli.predict.deep_key_refused
    COMMAND sh "${_expect_refusal}"
            "^demcal: error: .*deep_params\\.toml:3: TOML nesting depth exceeds the limit of 32"
            $<TARGET_FILE:demcal> predict "${_deep}" --path uni
            -o "${CMAKE_CURRENT_BINARY_DIR}/predict_deep.csv")
  set_tests_properties(cli.predict.deep_key_refused PROPERTIES LABELS cli)
  add_test(NAME cli.predict.hdf5_refused
    COMMAND sh "${_expect_refusal}" "^demcal: error: --output.*predict writes CSV only"
            $<TARGET_FILE:demcal> predict "${_data}/paper.toml" --path uni -o out.h5)
  set_tests_properties(cli.predict.hdf5_refused PROPERTIES LABELS cli)
endif()
