# Installs the libraries, their headers, the demcal executable and a CMake package so that a
# downstream project can `find_package(demcal)` and link `demcal::dem`.
include(CMakePackageConfigHelpers)

get_property(_demcal_targets GLOBAL PROPERTY DEMCAL_EXPORTED_TARGETS)
install(TARGETS ${_demcal_targets} EXPORT demcalTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(FILES "${DEMCAL_VERSION_HEADER}"
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/demcal)
install(EXPORT demcalTargets NAMESPACE demcal::
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/demcal)

configure_package_config_file(cmake/demcalConfig.cmake.in
  "${PROJECT_BINARY_DIR}/demcalConfig.cmake"
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/demcal)
write_basic_package_version_file("${PROJECT_BINARY_DIR}/demcalConfigVersion.cmake"
  COMPATIBILITY SameMinorVersion)
install(FILES "${PROJECT_BINARY_DIR}/demcalConfig.cmake"
              "${PROJECT_BINARY_DIR}/demcalConfigVersion.cmake"
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/demcal)
