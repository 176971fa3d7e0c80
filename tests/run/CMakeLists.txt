# test_run: the application layer of `demcal simulate` (run/): the standard columns of the
# records against the schema, the checkpoint store against the files it writes, the scheduler with fake executors, the typed MPI messages (round trips and
# refusals), the slot layout and tags, the signal scope, and the summary. The MPI exchange itself
# runs end to end in tests/cli/mpi_test.cpp.
demcal_add_test(run
  SOURCES
    checkpoint_store_test.cpp
    contact_config_test.cpp
    messages_test.cpp
    mpi_executor_test.cpp
    progress_test.cpp
    record_convert_test.cpp
    scheduler_test.cpp
    stop_signal_test.cpp
  LIBS demcal::run demcal::dem demcal::records)
