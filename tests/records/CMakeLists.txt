# test_records: the record types, the schema tables, HDF5 round trips, crash safety of the
# writer, and the reader's refusals. The tests damage files with the HDF5 C API directly, hence
# HDF5 here too. schema_test.cpp reads docs/data-format.md and the shipped data/paper.h5.
find_package(HDF5 REQUIRED COMPONENTS C)
demcal_add_test(records
  SOURCES
    record_test.cpp
    schema_test.cpp
    hdf5_io_test.cpp
    hdf5_errors_test.cpp
    hostile_files_test.cpp
    quasi_static_test.cpp
  LIBS demcal::records HDF5::HDF5)
target_compile_definitions(test_records PRIVATE DEMCAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                DEMCAL_SHIPPED_DATA_DIR="${PROJECT_SOURCE_DIR}/data")

