# demcal::records: element-test records and their HDF5 reader/writer.
# The module has no sources yet; the target exists so that the layout and link graph are in place.
add_library(demcal_records INTERFACE)
add_library(demcal::records ALIAS demcal_records)
