# The Python module demcal (docs/python.md): the extension _demcal (src/module.cpp, pybind11) over
# demcal::records and demcal::constitutive, and the package demcal/ that re-exports it. In the
# build tree the package lies in <build>/python/demcal (PYTHONPATH=<build>/python imports it);
# `cmake --install` puts it under DEMCAL_PYTHON_INSTALL_DIR of the install prefix.

pybind11_add_module(_demcal MODULE NO_EXTRAS src/module.cpp)
demcal_set_warnings(_demcal)
target_link_libraries(_demcal PRIVATE demcal::records demcal::constitutive demcal::common)
set_target_properties(_demcal PROPERTIES
  LIBRARY_OUTPUT_DIRECTORY "${CMAKE_CURRENT_BINARY_DIR}/demcal")

set(_demcal_py_sources demcal/__init__.py)
foreach(_f IN LISTS _demcal_py_sources)
  configure_file(${_f} "${CMAKE_CURRENT_BINARY_DIR}/${_f}" COPYONLY)
endforeach()

# The interpreter's platform library directory relative to its installation prefix
# (lib/python3.11/dist-packages on Debian, whose prefix /usr/local is CMake's default), so that a
# scratch prefix gets the same layout.
if(NOT DEFINED DEMCAL_PYTHON_INSTALL_DIR)
  execute_process(
    COMMAND "${Python3_EXECUTABLE}" -c
      "import os, sysconfig; print(os.path.relpath(sysconfig.get_path('platlib'), sysconfig.get_path('data')))"
    OUTPUT_VARIABLE _platlib OUTPUT_STRIP_TRAILING_WHITESPACE RESULT_VARIABLE _rc)
  if(NOT _rc EQUAL 0 OR _platlib STREQUAL "" OR _platlib MATCHES "^\\.\\.")
    set(_platlib "${CMAKE_INSTALL_LIBDIR}/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/site-packages")
  endif()
  set(DEMCAL_PYTHON_INSTALL_DIR "${_platlib}" CACHE STRING
    "Where cmake --install puts the Python package demcal, relative to the install prefix")
endif()
install(TARGETS _demcal LIBRARY DESTINATION "${DEMCAL_PYTHON_INSTALL_DIR}/demcal")
install(FILES ${_demcal_py_sources} DESTINATION "${DEMCAL_PYTHON_INSTALL_DIR}/demcal")

if(DEMCAL_BUILD_TESTS)
  add_subdirectory(tests)
endif()
