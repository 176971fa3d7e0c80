# demcal::run: the application layer of `demcal simulate` between the modules and the command
# line: the simulation config (sim_config.hpp, read through config_reader.hpp), the conversion
# of the engine's samples and states to records (record_convert.hpp), one test from its job to
# its outcome (test_execution.hpp), the checkpoint store, the programme scheduler, the typed MPI
# messages and executor, the signal handling, the progress and summary output, and the LAMMPS
# export and import (lammps_io.hpp: the file formats; lammps_manifest.hpp, lammps_deck.hpp,
# lammps_import.hpp). cli/ parses options and calls it.
demcal_add_library(run SOURCES
  src/checkpoint_store.cpp
  src/config_reader.cpp
  src/lammps_deck.cpp
  src/lammps_import.cpp
  src/lammps_io.cpp
  src/lammps_manifest.cpp
  src/messages.cpp
  src/mpi_executor.cpp
  src/mpi_world.cpp
  src/progress.cpp
  src/record_convert.cpp
  src/scheduler.cpp
  src/sim_config.cpp
  src/stop_signal.cpp
  src/test_execution.cpp)
target_link_libraries(demcal_run PUBLIC demcal::dem demcal::records demcal::common)
add_dependencies(demcal_run demcal_version)  # record_convert.cpp: demcal/version.hpp
# MPI (found by the top-level CMakeLists.txt) stays private: the headers do not include mpi.h.
if(DEMCAL_HAVE_MPI)
  target_link_libraries(demcal_run PRIVATE MPI::MPI_CXX)
  target_compile_definitions(demcal_run PRIVATE DEMCAL_HAVE_MPI)
endif()

# bench_lammps_state (bench/compare-lammps) writes the model through run's lammps_io.hpp.
add_library(demcal_lammps_io INTERFACE)
target_link_libraries(demcal_lammps_io INTERFACE demcal::run)
