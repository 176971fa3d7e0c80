#pragma once
// `demcal simulate`: runs the programme of a config and writes the HDF5 records, with progress
// output, parallel tests and resume from checkpoints.
#include <string>

#include "demcal/run/sim_config.hpp"

namespace demcal::cli {

struct SimulateOptions {
  std::string output;   // RUN.h5
  int threads = 0;      // tests run at once; 0 = hardware threads
  bool resume = false;  // continue the run in `output`
  bool overwrite = false;
  bool quiet = false;    // no progress lines (summary and warnings only)
  bool dry_run = false;  // validate, print the tests and their estimated steps, run nothing
  bool force = false;
  std::string max_memory;  // --max-memory for reading OUTPUT with --resume; "" for the default //
                           // run even when the memory estimate exceeds the available memory
  double progress_seconds = 5.0;
  // Testing aid: behave as if interrupted (SIGINT) after this many checkpoints (0: never).
  int stop_after_checkpoints = 0;
  std::string resume_hint;  // the command line that resumes, printed when interrupted
};

// Exit code of an interrupted run (SIGINT, SIGTERM): the records hold a checkpoint to resume.
inline constexpr int kExitInterrupted = 3;

// Runs the whole programme; returns the process exit code (0: every test completed, 1: a test
// failed, kExitInterrupted: interrupted, resumable). SIGINT and SIGTERM make the running tests
// checkpoint at their next sample and stop.
int run_simulation(const run::SimulationConfig& config, const SimulateOptions& options);

}  // namespace demcal::cli
