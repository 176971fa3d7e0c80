# demcal::records: element-test records (record.hpp), the schema's modes and standard columns
# (schema.hpp) and the HDF5 reader/writer (hdf5_io.hpp).
# HDF5's C API is used behind a small RAII layer (src/h5.hpp); the public headers do not include
# hdf5.h, so HDF5 is a private dependency.
find_package(HDF5 REQUIRED COMPONENTS C)
demcal_add_library(records SOURCES
  src/h5.cpp
  src/hdf5_io.cpp
  src/names.cpp
  src/record.cpp
  src/schema.cpp)
target_link_libraries(demcal_records PRIVATE HDF5::HDF5)
target_link_libraries(demcal_records PUBLIC demcal::common)
