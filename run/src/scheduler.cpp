#include "demcal/run/scheduler.hpp"

#include <algorithm>
#include <condition_variable>
#include <iostream>
#include <mutex>
#include <thread>

#include "demcal/run/mpi_world.hpp"

namespace demcal::run {

struct Scheduler::Shared {
  std::mutex mu;
  std::condition_variable cv;
  int running = 0;
  bool failed = false;
};

Scheduler::Scheduler(std::vector<ScheduledTest> tests, RunStore& store,
                     std::map<std::string, records::TestRecord> partial)
    : tests_(std::move(tests)),
      store_(store),
      partial_(std::move(partial)),
      state_(tests_.size(), TestState::kPending),
      outcomes_(tests_.size()) {
  for (std::size_t i = 0; i < tests_.size(); ++i) {
    if (store_.completed(tests_[i].name)) {
      state_[i] = TestState::kDone;
    }
  }
}

void Scheduler::run(const std::vector<Executor>& slots) {
  Shared shared;
  std::vector<std::thread> pool;
  for (const Executor& e : slots) {
    pool.emplace_back([&, ex = &e] { work(*ex, shared); });
  }
  for (auto& t : pool) {
    t.join();
  }
}

void Scheduler::work(const Executor& execute, Shared& shared) {
  const std::size_t none = tests_.size();
  auto ready = [&](std::size_t i) {
    return state_[i] == TestState::kPending &&
           (tests_[i].start.empty() || store_.has_snapshot(tests_[i].start));
  };
  std::unique_lock<std::mutex> lock(shared.mu);
  for (;;) {
    std::size_t pick = none;
    shared.cv.wait(lock, [&] {
      if (shared.failed) {
        return true;
      }
      for (std::size_t i = 0; i < tests_.size(); ++i) {
        if (ready(i)) {
          pick = i;
          return true;
        }
      }
      const bool pending =
          std::find(state_.begin(), state_.end(), TestState::kPending) != state_.end();
      return !pending || shared.running == 0;
    });
    if (shared.failed || pick == none) {
      shared.cv.notify_all();
      return;
    }
    state_[pick] = TestState::kRunning;
    ++shared.running;
    lock.unlock();
    const ScheduledTest& test = tests_[pick];
    TestJob job;
    if (auto it = partial_.find(test.name); it != partial_.end()) {
      job.partial = it->second;
    } else if (!test.start.empty()) {
      job.start = store_.snapshot(test.start);
    }
    Outcome o;
    try {
      o = execute(pick, std::move(job));
      if (o.ok) {
        store_.complete(std::move(o.record));
      }
    } catch (const std::exception& e) {
      // Only the store or MPI fail here: the run cannot go on consistently.
      std::cerr << "demcal: error: test '" << test.name << "': " << e.what() << std::endl;
      mpi::abort(1);
    }
    o.record = {};
    lock.lock();
    state_[pick] = o.ok            ? TestState::kDone
                   : o.interrupted ? TestState::kStopped
                                   : TestState::kFailed;
    if (!o.ok) {
      shared.failed = true;
    }
    outcomes_[pick] = std::move(o);
    --shared.running;
    shared.cv.notify_all();
  }
}

}  // namespace demcal::run
