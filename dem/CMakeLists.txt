# demcal::dem: particles, periodic triaxial cell, neighbour search, contact law, integrator,
# measurements. Knows nothing of calibration or files.
demcal_add_library(dem SOURCES
  src/cell.cpp
  src/generate.cpp
  src/material.cpp
  src/measure.cpp
  src/neighbor_list.cpp
  src/particles.cpp
  src/programme.cpp
  src/protocol.cpp
  src/system.cpp
  src/kernels.cpp)
target_link_libraries(demcal_dem PUBLIC Eigen3::Eigen OpenMP::OpenMP_CXX)
