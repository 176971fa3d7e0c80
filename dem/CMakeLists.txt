# demcal::dem: particles, periodic triaxial cell, neighbour search, contact law, integrator,
# measurements. Knows nothing of calibration or files.
demcal_add_library(dem SOURCES
  src/cell.cpp
  src/contact_history.cpp
  src/contact_model.cpp
  src/generate.cpp
  src/material.cpp
  src/measure.cpp
  src/neighbor_list.cpp
  src/particles.cpp
  src/programme.cpp
  src/protocol.cpp
  src/step_phases.cpp
  src/system.cpp
  src/thread_schedule.cpp
  src/kernels.cpp
  src/frictional_kernel.cpp
  src/huge_pages.cpp)
target_link_libraries(demcal_dem PUBLIC Eigen3::Eigen OpenMP::OpenMP_CXX)

# The engine's SIMD loops (src/kernels.cpp), measured in docs/benchmarks.md ("Vector width and
# trapping maths of the kernels"):
# - -fno-trapping-math: the minimum image and the wraps are selects around a subtraction, which
#   under the default trapping maths GCC if-converts only with AVX-512's masked arithmetic; for
#   AVX2 and baseline x86-64 it left the force loop, the partner search and the drift scalar.
#   Nothing reads the floating-point exception flags, and the values do not change.
# - -mprefer-vector-width=256: the AVX-512 versions use 256-bit vectors, with which the force
#   kernel is faster on Skylake-SP than with 512-bit ones (its gathers are scalar loads either
#   way).
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  set(_kernel_options -fno-trapping-math)
  if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
    list(APPEND _kernel_options -mprefer-vector-width=256)
  endif()
  set_source_files_properties(src/kernels.cpp PROPERTIES COMPILE_OPTIONS "${_kernel_options}")
  # The frictional loop: the same, and no fused multiply-adds, so that its vector versions give
  # bitwise the scalar law's results (src/frictional_kernel.cpp). Its vector type passes between
  # inlined functions only, so GCC's note that the ABI of such a type differs without AVX
  # (-Wpsabi) does not apply.
  set(_friction_options ${_kernel_options} -ffp-contract=off)
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    list(APPEND _friction_options -Wno-psabi)
  endif()
  set_source_files_properties(src/frictional_kernel.cpp PROPERTIES COMPILE_OPTIONS
                              "${_friction_options}")
endif()
