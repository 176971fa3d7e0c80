// The checkpoint store against the records files it writes: contents and order after every
// change, completion replacing a checkpoint, the end time, failed writes leaving the previous
// file, preloaded tests of a resume, and the split of a resumed run.
#include <gtest/gtest.h>

#include <stdexcept>

#include "demcal/records/hdf5_io.hpp"
#include "demcal/run/checkpoint_store.hpp"
#include "helpers.hpp"

namespace demcal::run {
namespace {

using testing::record;
using testing::Scratch;
using testing::snapshot;

records::RunRecord header() {
  records::RunRecord h;
  h.config_text = "[particles]\ncount = 10\n";
  h.start_time = "2026-01-01T00:00:00Z";
  return h;
}

// (name, complete) of each test in the file, in file order.
std::vector<std::pair<std::string, bool>> tests_in(const std::string& path) {
  std::vector<std::pair<std::string, bool>> out;
  for (const auto& t : records::read_run(path).tests) out.emplace_back(t.name, t.complete);
  return out;
}

using Listing = std::vector<std::pair<std::string, bool>>;

TEST(RunStore, RewritesTheFileInProgrammeOrderAfterEveryChange) {
  const Scratch scratch;
  const std::string path = scratch.path("run.h5");
  RunStore store(header(), {"a", "b", "c"}, path);
  store.checkpoint(record("c", false, {snapshot("c.checkpoint", 1.0)}));
  EXPECT_EQ(tests_in(path), (Listing{{"c", false}}));
  store.complete(record("b", true));
  EXPECT_EQ(tests_in(path), (Listing{{"b", true}, {"c", false}}));
  store.checkpoint(record("a", false));
  EXPECT_EQ(tests_in(path), (Listing{{"a", false}, {"b", true}, {"c", false}}));
  store.complete(record("c", true, {snapshot("c.end", 2.0)}));
  EXPECT_EQ(tests_in(path), (Listing{{"a", false}, {"b", true}, {"c", true}}));
  // The completed record replaced the checkpoint, snapshot and all.
  const records::RunRecord run = records::read_run(path);
  ASSERT_EQ(run.tests[2].snapshots.size(), 1u);
  EXPECT_EQ(run.tests[2].snapshots[0].name, "c.end");
  EXPECT_EQ(run.config_text, header().config_text);
  EXPECT_TRUE(run.end_time.empty());
}

TEST(RunStore, FinishStampsTheEndTime) {
  const Scratch scratch;
  const std::string path = scratch.path("run.h5");
  RunStore store(header(), {"a"}, path);
  store.complete(record("a", true));
  store.finish("2026-01-02T03:04:05Z");
  EXPECT_EQ(records::read_run(path).end_time, "2026-01-02T03:04:05Z");
}

TEST(RunStore, AFailedWriteLeavesThePreviousFile) {
  const Scratch scratch;
  const std::string path = scratch.path("run.h5");
  RunStore store(header(), {"a", "bad name"}, path);
  store.complete(record("a", true));
  EXPECT_THROW(store.complete(record("bad name", true)), std::runtime_error);
  EXPECT_EQ(tests_in(path), (Listing{{"a", true}}));
}

TEST(RunStore, FlushFailsOnAnUnwritablePath) {
  const Scratch scratch;
  RunStore store(header(), {"a"}, scratch.path("no/such/folder/run.h5"));
  EXPECT_THROW(store.flush(), std::runtime_error);
}

TEST(RunStore, CompletedTestsServeTheirSnapshotsCheckpointsDoNot) {
  const Scratch scratch;
  const std::string path = scratch.path("run.h5");
  RunStore store(header(), {"prep", "iso"}, path);
  store.preload_done(record("prep", true, {snapshot("prep.end", 3.5)}));
  store.checkpoint(record("iso", false, {snapshot("iso.checkpoint", 4.0)}));
  EXPECT_TRUE(store.completed("prep"));
  EXPECT_FALSE(store.completed("iso"));
  EXPECT_TRUE(store.has_snapshot("prep.end"));
  EXPECT_FALSE(store.has_snapshot("iso.checkpoint"));
  const auto s = store.snapshot("prep.end");
  ASSERT_TRUE(s.has_value());
  EXPECT_EQ(s->x, std::vector<double>{3.5});
  EXPECT_FALSE(store.snapshot("nothing").has_value());
  // The preloaded test is written with the others.
  EXPECT_EQ(tests_in(path), (Listing{{"prep", true}, {"iso", false}}));
}

TEST(RunStore, TheHookRunsOnceAfterEachCheckpointIsWritten) {
  const Scratch scratch;
  const std::string path = scratch.path("run.h5");
  RunStore store(header(), {"a", "b"}, path);
  std::vector<std::size_t> seen;  // tests in the file when the hook ran
  store.on_checkpoint([&] { seen.push_back(records::read_run(path).tests.size()); });
  store.checkpoint(record("a", false));
  store.complete(record("a", true));
  store.checkpoint(record("b", false));
  EXPECT_EQ(seen, (std::vector<std::size_t>{1, 2}));
}

TEST(SplitResumed, SeparatesCompletedAndInterruptedTestsFromTheHeader) {
  records::RunRecord old = header();
  old.tests = {record("a", true), record("b", false), record("c", true)};
  const ResumedRun r = split_resumed(old);
  EXPECT_TRUE(r.header.tests.empty());
  EXPECT_EQ(r.header.config_text, old.config_text);
  ASSERT_EQ(r.done.size(), 2u);
  EXPECT_TRUE(r.done.count("a") && r.done.count("c"));
  ASSERT_EQ(r.partial.size(), 1u);
  EXPECT_FALSE(r.partial.at("b").complete);
}

}  // namespace
}  // namespace demcal::run
