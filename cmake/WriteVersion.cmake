# Script mode (cmake -P): writes OUTPUT from TEMPLATE with the version of SOURCE_DIR, leaving the
# file untouched when the version is unchanged.
set(DEMCAL_VERSION_STRING "${PROJECT_VERSION}")
find_package(Git QUIET)
if(GIT_FOUND AND EXISTS "${SOURCE_DIR}/.git")
  execute_process(
    COMMAND "${GIT_EXECUTABLE}" describe --tags --always --dirty
    WORKING_DIRECTORY "${SOURCE_DIR}"
    OUTPUT_VARIABLE _describe
    OUTPUT_STRIP_TRAILING_WHITESPACE
    ERROR_QUIET
    RESULT_VARIABLE _result)
  if(_result EQUAL 0 AND _describe)
    set(DEMCAL_VERSION_STRING "${PROJECT_VERSION}+g${_describe}")
  endif()
endif()
configure_file("${TEMPLATE}" "${OUTPUT}" @ONLY)
