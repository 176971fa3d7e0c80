# test_records: the record types, HDF5 round trips, crash safety of the writer, and the
# reader's refusals. The tests damage files with the HDF5 C API directly, hence HDF5 here too.
find_package(HDF5 REQUIRED COMPONENTS C)
demcal_add_test(records
  SOURCES
    record_test.cpp
    hdf5_io_test.cpp
    hdf5_errors_test.cpp
    hostile_files_test.cpp
    quasi_static_test.cpp
  LIBS demcal::records HDF5::HDF5)
