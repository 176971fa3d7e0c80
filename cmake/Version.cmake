# The version compiled into demcal: `git describe` when the source is a git checkout, otherwise the
# project version. The header is regenerated at configure time.
set(DEMCAL_VERSION_STRING "${PROJECT_VERSION}")
find_package(Git QUIET)
if(GIT_FOUND AND EXISTS "${PROJECT_SOURCE_DIR}/.git")
  execute_process(
    COMMAND "${GIT_EXECUTABLE}" describe --tags --always --dirty
    WORKING_DIRECTORY "${PROJECT_SOURCE_DIR}"
    OUTPUT_VARIABLE _demcal_git_describe
    OUTPUT_STRIP_TRAILING_WHITESPACE
    ERROR_QUIET
    RESULT_VARIABLE _demcal_git_result)
  if(_demcal_git_result EQUAL 0 AND _demcal_git_describe)
    set(DEMCAL_VERSION_STRING "${PROJECT_VERSION}+g${_demcal_git_describe}")
  endif()
endif()
message(STATUS "demcal version: ${DEMCAL_VERSION_STRING}")
configure_file("${PROJECT_SOURCE_DIR}/cmake/version.hpp.in"
               "${PROJECT_BINARY_DIR}/generated/demcal/version.hpp" @ONLY)
