#pragma once
// The records of a running programme: what `demcal simulate` keeps of its tests and when it
// writes them (docs/architecture.md, "Protocols, records and `demcal simulate`").
#include <functional>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "demcal/records/record.hpp"

namespace demcal::run {

// Where a running test sends its checkpoints: the run's store, or rank 0 over MPI. A checkpoint
// is the test's record so far, marked incomplete, with a "<test>.checkpoint" snapshot and the
// cursor in its numbers: enough to continue the test bitwise.
class CheckpointSink {
 public:
  virtual ~CheckpointSink() = default;
  virtual void checkpoint(records::TestRecord rec) = 0;
};

// The run's records file. Contract:
// - it holds the header and, in the programme's order, each test's completed record or else its
//   latest checkpoint (a completed test replaces its checkpoint; tests with neither are absent);
// - the whole file is rewritten after every completed test, every checkpoint and flush(), with
//   records::write_run, which replaces the file atomically: a reader, or a resume after a kill,
//   sees the state before or after a write, never a mix;
// - finish() stamps the header's end time (the records of a run that ended);
// - for resume, the tests completed before are preloaded (they are written unchanged) and their
//   snapshots serve as start states like those of tests completed in this run.
// Thread-safe; only one process (rank 0 under MPI) has one.
class RunStore final : public CheckpointSink {
 public:
  // `order`: the programme's test names, the order of the tests in the file.
  RunStore(records::RunRecord header, std::vector<std::string> order, std::string path);

  void complete(records::TestRecord rec);
  void checkpoint(records::TestRecord rec) override;
  void finish(const std::string& end_time);
  void flush();
  // Called under the store's lock after each checkpoint is written (the testing aid that stops
  // a run after N of them); it must not call the store.
  void on_checkpoint(std::function<void()> hook);

  // Start state by name among completed tests (copied under the lock); whether there is one.
  [[nodiscard]] std::optional<records::Snapshot> snapshot(const std::string& name);
  [[nodiscard]] bool has_snapshot(const std::string& name);
  // Whether the test `name` is complete in the store.
  [[nodiscard]] bool completed(const std::string& name);

  // Before the run starts (not locked): a test completed by the run being resumed.
  void preload_done(records::TestRecord rec);

 private:
  void write_locked();
  [[nodiscard]] const records::Snapshot* find_snapshot_locked(const std::string& name) const;

  std::mutex mu_;
  records::RunRecord header_;
  std::vector<std::string> order_;
  std::string path_;
  std::map<std::string, records::TestRecord> done_, partial_;
  std::function<void()> hook_;
};

// The records of the run in `path` being resumed, split for the store and the scheduler: its
// header (tests removed) and its tests by name, completed and interrupted.
struct ResumedRun {
  records::RunRecord header;
  std::map<std::string, records::TestRecord> done, partial;
};
[[nodiscard]] ResumedRun split_resumed(records::RunRecord old);

}  // namespace demcal::run
