# The version compiled into demcal: `git describe` when the source is a git checkout, otherwise the
# project version. generated/demcal/version.hpp is rewritten at every build (only when the
# version changed, so nothing recompiles needlessly), so a commit never leaves a stale version in
# the binary or in the provenance of the files it writes.
set(DEMCAL_VERSION_HEADER "${PROJECT_BINARY_DIR}/generated/demcal/version.hpp")
set(_demcal_version_args
  -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
  -DOUTPUT=${DEMCAL_VERSION_HEADER}
  -DTEMPLATE=${PROJECT_SOURCE_DIR}/cmake/version.hpp.in
  -DPROJECT_VERSION=${PROJECT_VERSION}
  -DPROJECT_VERSION_MAJOR=${PROJECT_VERSION_MAJOR}
  -DPROJECT_VERSION_MINOR=${PROJECT_VERSION_MINOR}
  -DPROJECT_VERSION_PATCH=${PROJECT_VERSION_PATCH})
# Once at configure time, so the header exists before the first build...
execute_process(COMMAND ${CMAKE_COMMAND} ${_demcal_version_args}
                        -P ${PROJECT_SOURCE_DIR}/cmake/WriteVersion.cmake)
# ...and again at every build.
add_custom_target(demcal_version
  COMMAND ${CMAKE_COMMAND} ${_demcal_version_args} -P ${PROJECT_SOURCE_DIR}/cmake/WriteVersion.cmake
  BYPRODUCTS ${DEMCAL_VERSION_HEADER}
  COMMENT "demcal version from git describe")
