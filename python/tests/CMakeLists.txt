# The pytest files of the module, one ctest each (label python): the package from the build tree
# (PYTHONPATH), the demcal executable and the shipped data from the environment (conftest.py).
execute_process(COMMAND "${Python3_EXECUTABLE}" -c "import pytest"
  RESULT_VARIABLE _demcal_pytest_rc OUTPUT_QUIET ERROR_QUIET)
if(NOT _demcal_pytest_rc EQUAL 0)
  message(STATUS "demcal: the Python module's tests are off: ${Python3_EXECUTABLE} cannot import "
                 "pytest (python3-pytest)")
  return()
endif()

foreach(_t IN ITEMS records parameters predict)
  add_test(NAME python.${_t}
    COMMAND "${Python3_EXECUTABLE}" -m pytest -q -p no:cacheprovider
            "${CMAKE_CURRENT_SOURCE_DIR}/test_${_t}.py"
    WORKING_DIRECTORY "${CMAKE_CURRENT_BINARY_DIR}")
  set_tests_properties(python.${_t} PROPERTIES
    LABELS python
    ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python;DEMCAL_EXE=$<TARGET_FILE:demcal>;DEMCAL_DATA_DIR=${PROJECT_SOURCE_DIR}/data;PYTHONDONTWRITEBYTECODE=1")
endforeach()
