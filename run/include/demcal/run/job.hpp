#pragma once
// One test's unit of work, as the scheduler hands it to an executor (a local thread or a slot on
// another MPI rank), and what comes back.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "demcal/records/record.hpp"

namespace demcal::run {

// What a test starts from: the start snapshot, or the record of its interrupted run so far
// (with its checkpoint snapshot) to continue; neither for a test that starts from the gas.
struct TestJob {
  std::optional<records::Snapshot> start;
  std::optional<records::TestRecord> partial;
};

// How a test ended. ok: completed, `record` is the completed test; interrupted: stopped by a
// stop request after writing a checkpoint; neither: failed with `error`.
struct Outcome {
  bool ok = false;
  bool interrupted = false;
  std::string error;
  double wall = 0.0;       // seconds of this run of the test (0 for a test kept from before)
  std::int64_t steps = 0;  // steps of this run of the test
  records::TestRecord record;
  std::vector<std::string> warnings;
};

// Lines joined with '\n' (no trailing newline), and back: warnings in a record or a message.
[[nodiscard]] std::string join_lines(const std::vector<std::string>& lines);
[[nodiscard]] std::vector<std::string> split_lines(const std::string& text);

}  // namespace demcal::run
