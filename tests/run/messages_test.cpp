// The typed MPI messages: every kind survives encode and decode (doubles bitwise), and decode
// refuses bytes that are not a message, kinds of another channel and missing or bad fields.
#include <gtest/gtest.h>

#include <cstring>
#include <limits>
#include <stdexcept>

#include "demcal/records/hdf5_io.hpp"
#include "demcal/run/messages.hpp"
#include "helpers.hpp"

namespace demcal::run {
namespace {

using testing::record;
using testing::snapshot;

std::uint64_t bits(double v) {
  std::uint64_t b = 0;
  std::memcpy(&b, &v, sizeof b);
  return b;
}

TEST(Messages, JobWithStartSnapshotRoundTripsBitwise) {
  JobMessage job{5, {}};
  job.job.start = snapshot("iso.end", std::numeric_limits<double>::denorm_min());
  const JobChannel back = decode_job(encode(job), 0);
  const auto& m = std::get<JobMessage>(back);
  EXPECT_EQ(m.index, 5u);
  ASSERT_TRUE(m.job.start.has_value());
  EXPECT_FALSE(m.job.partial.has_value());
  EXPECT_EQ(m.job.start->name, "iso.end");
  EXPECT_EQ(bits(m.job.start->x.at(0)), bits(std::numeric_limits<double>::denorm_min()));
  EXPECT_EQ(bits(m.job.start->z.at(0)), bits(-0.0));
  EXPECT_EQ(m.job.start->step, 7);
}

TEST(Messages, JobWithInterruptedRecordRoundTrips) {
  JobMessage job{0, {}};
  job.job.partial = record("d2", false, {snapshot("d2.checkpoint", 0.1)});
  job.job.partial->numbers["cursor.stage"] = 2.0;
  const auto m = std::get<JobMessage>(decode_job(encode(job), 0));
  EXPECT_FALSE(m.job.start.has_value());
  ASSERT_TRUE(m.job.partial.has_value());
  EXPECT_EQ(m.job.partial->name, "d2");
  EXPECT_FALSE(m.job.partial->complete);
  EXPECT_EQ(m.job.partial->numbers.at("cursor.stage"), 2.0);
  EXPECT_EQ(bits(m.job.partial->snapshots.at(0).x.at(0)), bits(0.1));
}

TEST(Messages, StopCheckpointAndHaltRoundTrip) {
  EXPECT_TRUE(std::holds_alternative<StopMessage>(decode_job(encode(StopMessage{}), 0)));
  const ReplyChannel c = decode_reply(encode(CheckpointMessage{record("uni", false)}), 2);
  ASSERT_TRUE(std::holds_alternative<CheckpointMessage>(c));
  EXPECT_EQ(std::get<CheckpointMessage>(c).record.name, "uni");
  EXPECT_TRUE(decode_halt(encode(HaltMessage{true}), 0).halt);
  EXPECT_FALSE(decode_halt(encode(HaltMessage{false}), 0).halt);
}

TEST(Messages, ResultRoundTripsWithItsRecordOrItsError) {
  Outcome ok;
  ok.ok = true;
  ok.wall = 0.1 + 0.2;
  ok.steps = (std::int64_t{1} << 53) - 1;
  ok.warnings = {"first: a", "second: b"};
  ok.record = record("iso", true);
  const auto r = std::get<ResultMessage>(decode_reply(encode(ResultMessage{ok}), 1)).outcome;
  EXPECT_TRUE(r.ok);
  EXPECT_FALSE(r.interrupted);
  EXPECT_EQ(bits(r.wall), bits(0.1 + 0.2));
  EXPECT_EQ(r.steps, ok.steps);
  EXPECT_EQ(r.warnings, ok.warnings);
  EXPECT_EQ(r.record.name, "iso");
  EXPECT_TRUE(r.error.empty());

  Outcome failed;
  failed.interrupted = true;
  failed.error = "diverged";
  failed.record = record("ignored", true);  // not sent: only a completed test has its record
  const auto f = std::get<ResultMessage>(decode_reply(encode(ResultMessage{failed}), 1)).outcome;
  EXPECT_FALSE(f.ok);
  EXPECT_TRUE(f.interrupted);
  EXPECT_EQ(f.error, "diverged");
  EXPECT_TRUE(f.warnings.empty());
  EXPECT_TRUE(f.record.name.empty());
}

// A message image made by hand: kind and numbers of the "message" test, and a checkpoint slot.
std::vector<unsigned char> raw(double kind, std::map<std::string, double> numbers = {},
                               std::optional<records::TestRecord> slot = std::nullopt) {
  records::RunRecord run;
  records::TestRecord t = record("message", false);
  t.numbers = std::move(numbers);
  t.numbers["message.kind"] = kind;
  run.tests.push_back(std::move(t));
  run.checkpoint = std::move(slot);
  return records::encode_run(run);
}

void expect_refused(const std::function<void()>& decode, const std::string& part) {
  try {
    decode();
    ADD_FAILURE() << "accepted, expected a refusal with '" << part << "'";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("MPI rank 3"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
  }
}

TEST(Messages, DecodeRefusesBytesThatAreNoMessage) {
  expect_refused([] { (void)decode_job({1, 2, 3, 4}, 3); }, "malformed");
  expect_refused([] { (void)decode_job({}, 3); }, "malformed");
  records::RunRecord other;
  other.tests.push_back(record("iso", true));
  expect_refused([&] { (void)decode_reply(records::encode_run(other), 3); }, "no message");
}

TEST(Messages, DecodeRefusesKindsOfAnotherChannelOrUnknown) {
  expect_refused([] { (void)decode_reply(encode(StopMessage{}), 3); }, "channel");
  expect_refused([] { (void)decode_job(encode(HaltMessage{true}), 3); }, "channel");
  expect_refused([] { (void)decode_halt(encode(CheckpointMessage{record("a", false)}), 3); },
                 "channel");
  expect_refused([] { (void)decode_job(raw(9.0), 3); }, "unknown kind");
  expect_refused([] { (void)decode_job(raw(1.5), 3); }, "unknown kind");
}

TEST(Messages, DecodeRefusesMissingAndBadFields) {
  // Job (kind 1): the index must be a count.
  expect_refused([] { (void)decode_job(raw(1.0), 3); }, "no index");
  expect_refused([] { (void)decode_job(raw(1.0, {{"index", -1.0}}), 3); }, "not a count");
  expect_refused([] { (void)decode_job(raw(1.0, {{"index", 0.5}}), 3); }, "not a count");
  // Checkpoint (kind 3) without its record.
  expect_refused([] { (void)decode_reply(raw(3.0), 3); }, "without its record");
  // Result (kind 4): flags 0 or 1, a record exactly when ok.
  const std::map<std::string, double> ok{
      {"ok", 1.0}, {"interrupted", 0.0}, {"wall", 1.0}, {"steps", 3.0}};
  expect_refused([&] { (void)decode_reply(raw(4.0, ok), 3); }, "record");
  auto bad_flag = ok;
  bad_flag["ok"] = 2.0;
  expect_refused([&] { (void)decode_reply(raw(4.0, bad_flag), 3); }, "not 0 or 1");
  auto no_steps = ok;
  no_steps.erase("steps");
  expect_refused([&] { (void)decode_reply(raw(4.0, no_steps, record("a", true)), 3); }, "no steps");
  // The same fields with the record are a valid result.
  EXPECT_NO_THROW((void)decode_reply(raw(4.0, ok, record("a", true)), 3));
}

}  // namespace
}  // namespace demcal::run
