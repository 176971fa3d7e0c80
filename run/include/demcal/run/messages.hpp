#pragma once
// The messages between rank 0 and the other MPI ranks of `demcal simulate`, one struct per kind.
// Each tag carries one channel, and each channel a fixed set of kinds:
//   jobs    (rank 0 -> a remote slot):  JobMessage, StopMessage
//   replies (a remote slot -> rank 0):  CheckpointMessage, ResultMessage
//   halt    (rank 0 -> a rank's watcher, once): HaltMessage
// On the wire a message is a run-record image (records::encode_run, doubles bitwise): one test
// "message" whose numbers hold the kind (a MessageKind) and the scalar fields, its strings the
// text fields, its snapshots a job's start state; the run's checkpoint slot holds a test record.
// decode_*() throws std::runtime_error naming the source rank for bytes that are not an image,
// a kind that does not belong to the channel, or a missing or out-of-range field.
#include <cstddef>
#include <string>
#include <variant>
#include <vector>

#include "demcal/run/job.hpp"

namespace demcal::run {

// Run test `index` of the programme (the same programme on every rank) from `job`.
struct JobMessage {
  std::size_t index = 0;
  TestJob job;
};
// No more jobs for this slot.
struct StopMessage {};
// A checkpoint of the test running on the slot, for rank 0's store.
struct CheckpointMessage {
  records::TestRecord record;
};
// The end of the slot's test: the outcome, with the record when it completed.
struct ResultMessage {
  Outcome outcome;
};
// halt: stop the running tests at their next sample, as a signal does; otherwise the run ended.
struct HaltMessage {
  bool halt = false;
};

using JobChannel = std::variant<JobMessage, StopMessage>;
using ReplyChannel = std::variant<CheckpointMessage, ResultMessage>;

[[nodiscard]] std::vector<unsigned char> encode(const JobMessage& m);
[[nodiscard]] std::vector<unsigned char> encode(const StopMessage& m);
[[nodiscard]] std::vector<unsigned char> encode(const CheckpointMessage& m);
[[nodiscard]] std::vector<unsigned char> encode(const ResultMessage& m);
[[nodiscard]] std::vector<unsigned char> encode(const HaltMessage& m);

[[nodiscard]] JobChannel decode_job(const std::vector<unsigned char>& bytes, int source);
[[nodiscard]] ReplyChannel decode_reply(const std::vector<unsigned char>& bytes, int source);
[[nodiscard]] HaltMessage decode_halt(const std::vector<unsigned char>& bytes, int source);

}  // namespace demcal::run
