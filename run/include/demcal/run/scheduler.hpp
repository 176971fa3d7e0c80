#pragma once
// The programme scheduler of `demcal simulate`: which test runs when, on which slot.
#include <cstddef>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "demcal/run/checkpoint_store.hpp"
#include "demcal/run/job.hpp"

namespace demcal::run {

enum class TestState {
  kPending,  // waits for its start snapshot or a free slot
  kRunning,
  kDone,     // completed, in this run or in the run resumed
  kFailed,   // ended with an error
  kStopped,  // interrupted by a stop request, its checkpoint written
};

// A test of the programme as the scheduler sees it: its name and the snapshot it starts from
// ("" for the random gas).
struct ScheduledTest {
  std::string name;
  std::string start;
};

// Runs test `index` of the programme from its job (blocking); a slot of the run.
using Executor = std::function<Outcome(std::size_t index, TestJob job)>;

// Contract:
// - a test already complete in the store is kDone and never runs again (resume);
// - a pending test is ready once its start snapshot is among the store's completed tests; each
//   slot (executor, one thread each) takes the first ready test in programme order;
// - the job carries the test's interrupted record when `partial` has one (resume), else its start
//   snapshot from the store;
// - a completed test goes into the store (RunStore::complete) before the next test is picked;
// - after a test fails or stops no slot starts another test; the running ones finish;
// - run() returns when no test is running and none can start (pending tests whose start never
//   appeared stay kPending: "not run").
// An executor or the store that throws leaves the run inconsistent: the message goes to stderr
// and every MPI rank ends (mpi::abort(1)).
class Scheduler {
 public:
  Scheduler(std::vector<ScheduledTest> tests, RunStore& store,
            std::map<std::string, records::TestRecord> partial);

  void run(const std::vector<Executor>& slots);

  [[nodiscard]] const std::vector<TestState>& states() const { return state_; }
  // Outcome of each test (default for tests that did not run; their records are not kept).
  [[nodiscard]] const std::vector<Outcome>& outcomes() const { return outcomes_; }

 private:
  struct Shared;
  void work(const Executor& execute, Shared& shared);

  std::vector<ScheduledTest> tests_;
  RunStore& store_;
  std::map<std::string, records::TestRecord> partial_;
  std::vector<TestState> state_;
  std::vector<Outcome> outcomes_;
};

}  // namespace demcal::run
