cmake_minimum_required(VERSION 3.25)

project(demcal
  VERSION 0.1.0
  DESCRIPTION "Calibrate continuum models of granular materials from DEM element tests"
  LANGUAGES C CXX)  # C is needed by FindHDF5's probe

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

option(DEMCAL_WERROR "Treat compiler warnings as errors" OFF)
option(DEMCAL_BUILD_TESTS "Build the GoogleTest suites" ON)
option(DEMCAL_BUILD_BENCH "Build the Google Benchmark programs" ON)
option(DEMCAL_NATIVE "Optimise for the build machine's CPU (-march=native)" OFF)
option(DEMCAL_MPI "Spread the tests of demcal simulate over MPI ranks (when MPI is found)" ON)
option(DEMCAL_FUZZ "Build only the libFuzzer targets of tests/fuzz/ (clang; scripts/fuzz)" OFF)
option(DEMCAL_PYTHON "Build the Python module demcal (python/) when pybind11 and Python 3 are found"
  ON)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

include(GNUInstallDirs)
include(cmake/Version.cmake)
include(cmake/Warnings.cmake)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
# Under AddressSanitizer Eigen stops trusting malloc's alignment and allocates with its own
# offset scheme, while Debian's libceres (built without it) frees with std::free: one Eigen
# template instantiated on each side (BDCSVD calling JacobiSVD in Ceres' covariance) then frees
# what the other allocated. Our code keeps libceres' assumption, which glibc and ASan both meet.
if(CMAKE_CXX_FLAGS MATCHES "-fsanitize=[^ ]*address")
  add_compile_definitions(EIGEN_MALLOC_ALREADY_ALIGNED=1)
endif()
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(tomlplusplus REQUIRED)
find_package(CLI11 REQUIRED)
find_package(fmt REQUIRED)  # number formatting in messages, figures and reports
find_package(OpenSSL REQUIRED COMPONENTS Crypto)
set(DEMCAL_HAVE_MPI OFF)
if(DEMCAL_MPI AND NOT DEMCAL_FUZZ)
  find_package(MPI COMPONENTS CXX)
  if(MPI_CXX_FOUND)
    set(DEMCAL_HAVE_MPI ON)
  else()
    message(STATUS "demcal: MPI not found; demcal simulate runs on one process")
  endif()
endif()

if(DEMCAL_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "DEMCAL_FUZZ needs clang++ (libFuzzer); see scripts/fuzz")
  endif()
  # The modules the targets drive: configs (dem, records, cli's config library), records, parameter
  # files (constitutive), fit and report (calibration: Ceres, NLopt; report: gnuplot at run time).
  add_subdirectory(common)
  add_subdirectory(dem)
  add_subdirectory(records)
  add_subdirectory(constitutive)
  add_subdirectory(calibration)
  add_subdirectory(report)
  add_subdirectory(run)
  add_subdirectory(cli)
  add_subdirectory(tests/fuzz)
  return()
endif()

add_subdirectory(common)
add_subdirectory(dem)
add_subdirectory(records)
add_subdirectory(constitutive)
add_subdirectory(calibration)
add_subdirectory(report)
add_subdirectory(run)
add_subdirectory(cli)

if(DEMCAL_BUILD_TESTS)
  enable_testing()
endif()

# The Python module (docs/python.md): needs Python 3's headers, pybind11 and, for its tests,
# numpy and pytest in the same interpreter (Python3_EXECUTABLE picks another one than
# /usr/bin/python3).
set(DEMCAL_HAVE_PYTHON OFF)
if(DEMCAL_PYTHON)
  # Debian's interpreter first: pybind11-dev, python3-numpy and python3-pytest are built for it,
  # and a python3 earlier on PATH (pyenv, a virtual environment) may lack them.
  if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python3_EXECUTABLE /usr/bin/python3)
  endif()
  find_package(Python3 COMPONENTS Interpreter Development.Module)
  if(Python3_FOUND)
    find_package(pybind11 CONFIG QUIET)
    execute_process(COMMAND "${Python3_EXECUTABLE}" -c "import numpy"
      RESULT_VARIABLE _demcal_numpy_rc OUTPUT_QUIET ERROR_QUIET)
  endif()
  if(NOT Python3_FOUND)
    message(STATUS "demcal: Python module off: no Python 3 interpreter with its headers "
                   "(python3-dev) found")
  elseif(NOT pybind11_FOUND)
    message(STATUS "demcal: Python module off: pybind11 not found (pybind11-dev)")
  elseif(NOT _demcal_numpy_rc EQUAL 0)
    message(STATUS "demcal: Python module off: ${Python3_EXECUTABLE} cannot import numpy "
                   "(python3-numpy; or set Python3_EXECUTABLE)")
  else()
    set(DEMCAL_HAVE_PYTHON ON)
    message(STATUS "demcal: Python module on (${Python3_EXECUTABLE}, pybind11 ${pybind11_VERSION})")
    add_subdirectory(python)
  endif()
endif()

if(DEMCAL_BUILD_TESTS)
  find_package(GTest REQUIRED)
  include(GoogleTest)
  add_subdirectory(tests)
endif()

if(DEMCAL_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()

include(cmake/Install.cmake)
