// The scheduler with fake executors: dependency order through start snapshots, the jobs it hands
// out (start snapshot or interrupted record), resume of finished tests, the stop after a failure
// or an interruption, tests whose start never appears, and slots running at once.
#include <gtest/gtest.h>

#include <chrono>
#include <condition_variable>
#include <functional>
#include <map>
#include <mutex>
#include <set>

#include "demcal/records/hdf5_io.hpp"
#include "demcal/run/scheduler.hpp"
#include "helpers.hpp"

namespace demcal::run {
namespace {

using testing::record;
using testing::Scratch;
using testing::snapshot;

// prep from the gas; iso from prep's end; d1 and d2 from iso's end.
std::vector<ScheduledTest> programme() {
  return {{"prep", ""}, {"iso", "prep.end"}, {"d1", "iso.end"}, {"d2", "iso.end"}};
}

std::vector<std::string> names(const std::vector<ScheduledTest>& tests) {
  std::vector<std::string> out;
  for (const auto& t : tests) out.push_back(t.name);
  return out;
}

// An executor that completes each test with a "<name>.end" snapshot tagged by its index and
// logs the jobs it got, in start order.
struct Fake {
  explicit Fake(std::vector<ScheduledTest> t) : tests(std::move(t)) {}
  std::vector<ScheduledTest> tests;
  std::mutex mu;
  std::vector<std::pair<std::size_t, TestJob>> jobs;
  std::function<Outcome(std::size_t)> outcome = [this](std::size_t i) {
    Outcome o;
    o.ok = true;
    o.wall = 1.0;
    o.steps = 10;
    o.record =
        record(tests[i].name, true, {snapshot(tests[i].name + ".end", static_cast<double>(i))});
    return o;
  };

  Executor executor() {
    return [this](std::size_t i, TestJob job) {
      {
        std::lock_guard<std::mutex> lock(mu);
        jobs.emplace_back(i, std::move(job));
      }
      return outcome(i);
    };
  }
  std::vector<std::size_t> order() {
    std::vector<std::size_t> out;
    for (const auto& j : jobs) out.push_back(j.first);
    return out;
  }
};

TEST(Scheduler, RunsEachTestOnceAfterItsStartAndStoresItInProgrammeOrder) {
  const Scratch scratch;
  Fake fake(programme());
  RunStore store({}, names(fake.tests), scratch.path("run.h5"));
  Scheduler scheduler(fake.tests, store, {});
  scheduler.run({fake.executor(), fake.executor(), fake.executor()});
  const auto order = fake.order();
  ASSERT_EQ(order.size(), 4u);
  EXPECT_EQ(order[0], 0u);
  EXPECT_EQ(order[1], 1u);
  EXPECT_EQ(std::set<std::size_t>(order.begin() + 2, order.end()), (std::set<std::size_t>{2, 3}));
  // Each job carries the start snapshot its test names, from the test that made it.
  EXPECT_FALSE(fake.jobs[0].second.start.has_value());
  ASSERT_TRUE(fake.jobs[1].second.start.has_value());
  EXPECT_EQ(fake.jobs[1].second.start->name, "prep.end");
  EXPECT_EQ(fake.jobs[1].second.start->x, std::vector<double>{0.0});
  for (std::size_t k = 2; k < 4; ++k) {
    ASSERT_TRUE(fake.jobs[k].second.start.has_value());
    EXPECT_EQ(fake.jobs[k].second.start->x, std::vector<double>{1.0});
    EXPECT_FALSE(fake.jobs[k].second.partial.has_value());
  }
  for (TestState s : scheduler.states()) EXPECT_EQ(s, TestState::kDone);
  const records::RunRecord run = records::read_run(scratch.path("run.h5"));
  ASSERT_EQ(run.tests.size(), 4u);
  for (std::size_t i = 0; i < 4; ++i) EXPECT_EQ(run.tests[i].name, fake.tests[i].name);
  // The outcomes keep the figures, not the records (those are in the store).
  EXPECT_EQ(scheduler.outcomes()[2].steps, 10);
  EXPECT_TRUE(scheduler.outcomes()[2].record.name.empty());
}

TEST(Scheduler, ResumeSkipsFinishedTestsAndContinuesInterruptedOnes) {
  const Scratch scratch;
  Fake fake(programme());
  RunStore store({}, names(fake.tests), scratch.path("run.h5"));
  store.preload_done(record("prep", true, {snapshot("prep.end", 9.0)}));
  std::map<std::string, records::TestRecord> partial;
  partial["iso"] = record("iso", false, {snapshot("iso.checkpoint", 5.0)});
  Scheduler scheduler(fake.tests, store, partial);
  EXPECT_EQ(scheduler.states()[0], TestState::kDone);
  scheduler.run({fake.executor()});
  EXPECT_EQ(fake.order(), (std::vector<std::size_t>{1, 2, 3}));  // one slot: programme order
  const TestJob& iso = fake.jobs[0].second;
  EXPECT_FALSE(iso.start.has_value());
  ASSERT_TRUE(iso.partial.has_value());
  EXPECT_EQ(iso.partial->snapshots.at(0).name, "iso.checkpoint");
  for (TestState s : scheduler.states()) EXPECT_EQ(s, TestState::kDone);
  EXPECT_EQ(scheduler.outcomes()[0].wall, 0.0);  // kept, not run
}

TEST(Scheduler, AFailureStartsNoFurtherTest) {
  const Scratch scratch;
  Fake fake(programme());
  fake.outcome = [](std::size_t) {
    Outcome o;
    o.error = "boom";
    return o;
  };
  RunStore store({}, names(fake.tests), scratch.path("run.h5"));
  Scheduler scheduler(fake.tests, store, {});
  scheduler.run({fake.executor(), fake.executor()});
  EXPECT_EQ(fake.order(), (std::vector<std::size_t>{0}));
  EXPECT_EQ(scheduler.states(), (std::vector<TestState>{TestState::kFailed, TestState::kPending,
                                                        TestState::kPending, TestState::kPending}));
  EXPECT_EQ(scheduler.outcomes()[0].error, "boom");
}

TEST(Scheduler, AnInterruptedTestIsStoppedAndIndependentTestsDoNotStart) {
  const Scratch scratch;
  Fake fake({{"a", ""}, {"b", ""}});
  fake.outcome = [](std::size_t) {
    Outcome o;
    o.interrupted = true;
    return o;
  };
  RunStore store({}, names(fake.tests), scratch.path("run.h5"));
  Scheduler scheduler(fake.tests, store, {});
  scheduler.run({fake.executor()});
  EXPECT_EQ(scheduler.states(), (std::vector<TestState>{TestState::kStopped, TestState::kPending}));
}

TEST(Scheduler, ATestWhoseStartNeverAppearsStaysPending) {
  const Scratch scratch;
  Fake fake({{"a", ""}, {"b", "nowhere"}});
  RunStore store({}, names(fake.tests), scratch.path("run.h5"));
  Scheduler scheduler(fake.tests, store, {});
  scheduler.run({fake.executor(), fake.executor()});
  EXPECT_EQ(scheduler.states(), (std::vector<TestState>{TestState::kDone, TestState::kPending}));
}

TEST(Scheduler, SlotsRunTestsAtOnce) {
  const Scratch scratch;
  Fake fake({{"a", ""}, {"b", ""}});
  std::mutex mu;
  std::condition_variable cv;
  int started = 0;
  bool both = true;
  auto base = fake.outcome;
  // Each test waits for the other to start: only two slots at once finish both in time.
  fake.outcome = [&](std::size_t i) {
    std::unique_lock<std::mutex> lock(mu);
    ++started;
    cv.notify_all();
    if (!cv.wait_for(lock, std::chrono::seconds(20), [&] { return started == 2; })) both = false;
    lock.unlock();
    return base(i);
  };
  RunStore store({}, names(fake.tests), scratch.path("run.h5"));
  Scheduler scheduler(fake.tests, store, {});
  scheduler.run({fake.executor(), fake.executor()});
  EXPECT_TRUE(both);
  EXPECT_EQ(scheduler.states(), (std::vector<TestState>{TestState::kDone, TestState::kDone}));
}

}  // namespace
}  // namespace demcal::run
