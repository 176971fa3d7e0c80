#pragma once
// Tests on the slots of other MPI ranks. Rank 0 holds the store and the scheduler; every other
// rank offers test slots, numbered over ranks 1.. in rank order ("remote slots"). For each remote
// slot a thread of rank 0 runs remote_executor(): it sends the job, files the slot's checkpoints
// into the store and returns its result, as if the test ran locally. A job carries the start
// snapshot (or the interrupted record) and a test's result depends on nothing else, so the
// records equal the serial run's (bitwise in the deterministic engine) whatever the placement.
// The messages are those of messages.hpp.
#include <atomic>
#include <cstddef>
#include <functional>
#include <thread>
#include <utility>
#include <vector>

#include "demcal/run/checkpoint_store.hpp"
#include "demcal/run/job.hpp"
#include "demcal/run/scheduler.hpp"

namespace demcal::run {

// Tags of remote slot g: jobs to it, replies from it; and of the one message rank 0 sends each
// other rank's watcher (HaltMessage). Distinct for every slot.
[[nodiscard]] constexpr int job_tag(int g) {
  return 100 + 2 * g;
}
[[nodiscard]] constexpr int reply_tag(int g) {
  return 101 + 2 * g;
}
inline constexpr int kHaltTag = 99;

// The slots of the ranks, from every rank's slot count (index = rank).
struct SlotLayout {
  std::vector<int> slots;

  [[nodiscard]] int total() const;
  // First remote slot number of rank r >= 1 (0 for rank 0, which has no remote slots).
  [[nodiscard]] int first_remote(int rank) const;
  // (remote slot g, its rank) for every slot of ranks 1.., in slot order.
  [[nodiscard]] std::vector<std::pair<int, int>> remote_slots() const;
};

// Test slots of this rank: `threads` when > 0, else this node's hardware threads shared by its
// ranks (at least 1).
[[nodiscard]] int slots_of_this_rank(int threads);

// Rank 0's executor for remote slot g on rank r; checkpoints go to `store`. Throws
// std::runtime_error for a malformed reply (the scheduler then aborts the run).
[[nodiscard]] Executor remote_executor(int g, int r, RunStore& store);

// A remote slot's sink: its checkpoints go to rank 0.
class ForwardSink final : public CheckpointSink {
 public:
  explicit ForwardSink(int slot) : slot_(slot) {}
  void checkpoint(records::TestRecord rec) override;

 private:
  int slot_;
};

// Rank 0, while the scheduler runs: tells every other rank once, HaltMessage{true} as soon as a
// stop is requested here (a signal that reached rank 0 alone), else HaltMessage{false} at
// close(). close() also sends StopMessage to every remote slot. No-op on one rank.
class HaltRelay {
 public:
  explicit HaltRelay(const SlotLayout& layout);
  ~HaltRelay();
  HaltRelay(const HaltRelay&) = delete;
  HaltRelay& operator=(const HaltRelay&) = delete;
  void close();

 private:
  const SlotLayout& layout_;
  std::atomic<bool> done_{false};
  std::thread monitor_;
  bool closed_ = false;
};

// Runs `test` on rank r with checkpoints to `sink`; the outcome's record when ok.
using SlotWork = std::function<Outcome(std::size_t index, TestJob job, CheckpointSink& sink)>;

// A rank other than 0: serves jobs on each of its slots until rank 0 sends StopMessage, with a
// watcher that requests a stop on HaltMessage{true}. An index outside [0, tests) or a malformed
// message ends every rank (mpi::abort(1)).
void serve_slots(const SlotLayout& layout, std::size_t tests, const SlotWork& work);

}  // namespace demcal::run
