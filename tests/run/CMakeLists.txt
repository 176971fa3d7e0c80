# test_run: the application layer of `demcal simulate` (run/): the standard columns of the
# records against the schema, the LAMMPS file formats, manifest, decks and import (with dumps
# written by the tests; the LAMMPS runs themselves are in tests/cli/lammps_test.cpp), the
# checkpoint store against the files it writes, the scheduler with fake executors, the typed MPI
# messages (round trips and refusals), the slot layout and tags, the signal scope, and the
# summary. The MPI exchange itself runs end to end in tests/cli/mpi_test.cpp.
demcal_add_test(run
  SOURCES
    checkpoint_store_test.cpp
    contact_config_test.cpp
    frictional_records_test.cpp
    lammps_deck_test.cpp
    lammps_import_test.cpp
    lammps_io_test.cpp
    lammps_manifest_test.cpp
    messages_test.cpp
    mpi_executor_test.cpp
    progress_test.cpp
    record_convert_test.cpp
    scheduler_test.cpp
    stop_signal_test.cpp
  LIBS demcal::run demcal::dem demcal::records)
