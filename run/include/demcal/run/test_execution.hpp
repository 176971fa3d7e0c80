#pragma once
// One test of a `demcal simulate` run from its job to its outcome (the engine's observer, the
// records through record_convert.hpp, the quasi-static scan), and the dry run's plan.
#include <vector>

#include "demcal/dem/protocol.hpp"
#include "demcal/run/checkpoint_store.hpp"
#include "demcal/run/job.hpp"
#include "demcal/run/progress.hpp"
#include "demcal/run/sim_config.hpp"

namespace demcal::run {

// Runs one test from its job and returns its outcome with the completed record (the standard
// columns, the snapshots of its stages and its end, the dimensionless groups, rates, steps, wall
// time and the quasi-static warnings). Checkpoints go to `sink`; a stop request
// (run::stop_requested) makes the test checkpoint at its next sample and return interrupted.
// Exceptions of the test become the outcome's error.
Outcome execute_test(const dem::TestPlan& plan, const TestJob& job, CheckpointSink& sink,
                     Printer& printer, const SimulationConfig& config, double progress_seconds);

// Prints the plan with an estimate of the steps of each test (relaxations counted at their cap)
// and returns the estimated total particle-steps.
double print_plan(const std::vector<dem::TestPlan>& plans, const SimulationConfig& config,
                  double dt);

}  // namespace demcal::run
