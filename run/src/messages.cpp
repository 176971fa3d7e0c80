#include "demcal/run/messages.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

#include "demcal/records/hdf5_io.hpp"

namespace demcal::run {

std::string join_lines(const std::vector<std::string>& lines) {
  std::string all;
  for (const std::string& l : lines) {
    if (!all.empty()) {
      all += '\n';
    }
    all += l;
  }
  return all;
}

std::vector<std::string> split_lines(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) {
    out.push_back(line);
  }
  return out;
}

namespace {

// The kinds on the wire; their numbers are the protocol (both ends run the same binary).
enum class MessageKind { kJob = 1, kStop = 2, kCheckpoint = 3, kResult = 4, kHalt = 5, kDone = 6 };

constexpr const char* kKind = "message.kind";

// A message on its way out: the test "message" and the run's checkpoint slot.
struct Wire {
  records::TestRecord body;
  std::optional<records::TestRecord> record;
};

Wire wire(MessageKind kind) {
  Wire w;
  w.body.name = "message";
  w.body.mode = records::Mode::kCustom;  // a message is no test of the programme
  w.body.numbers[kKind] = static_cast<double>(kind);
  return w;
}

std::vector<unsigned char> encode_wire(Wire w) {
  records::RunRecord run;
  run.tests.push_back(std::move(w.body));
  run.checkpoint = std::move(w.record);
  return records::encode_run(run);
}

[[noreturn]] void malformed(int source, const std::string& why) {
  throw std::runtime_error("malformed message from MPI rank " + std::to_string(source) + ": " +
                           why);
}

// A message on its way in, with its kind; the fields are read through the checked accessors.
struct Received {
  MessageKind kind;
  Wire w;
  int source;

  double number(const char* key) const {
    const auto it = w.body.numbers.find(key);
    if (it == w.body.numbers.end()) {
      malformed(source, std::string("no ") + key);
    }
    return it->second;
  }
  // A count: a whole number in [0, 2^53].
  std::int64_t count(const char* key) const {
    const double v = number(key);
    if (!(v >= 0.0 && v <= 9007199254740992.0) || std::floor(v) != v) {
      malformed(source, std::string(key) + " is not a count");
    }
    return static_cast<std::int64_t>(v);
  }
  bool flag(const char* key) const {
    const double v = number(key);
    if (v != 0.0 && v != 1.0) {
      malformed(source, std::string(key) + " is not 0 or 1");
    }
    return v == 1.0;
  }
  std::string text(const char* key) const {
    const auto it = w.body.strings.find(key);
    return it == w.body.strings.end() ? std::string() : it->second;
  }
};

Received receive_wire(const std::vector<unsigned char>& bytes, int source) {
  records::RunRecord run;
  try {
    run = records::decode_run(bytes, "message from MPI rank " + std::to_string(source));
  } catch (const std::exception& e) {
    malformed(source, e.what());
  }
  if (run.tests.size() != 1 || run.tests[0].name != "message") {
    malformed(source, "no message");
  }
  Received r{MessageKind::kJob, Wire{std::move(run.tests[0]), std::move(run.checkpoint)}, source};
  const double k = r.number(kKind);
  if (!(k >= 1.0 && k <= 6.0) || std::floor(k) != k) {
    malformed(source, "unknown kind");
  }
  r.kind = static_cast<MessageKind>(static_cast<int>(k));
  return r;
}

[[noreturn]] void wrong_channel(int source) {
  malformed(source, "a kind this channel does not carry");
}

}  // namespace

std::vector<unsigned char> encode(const JobMessage& m) {
  Wire w = wire(MessageKind::kJob);
  w.body.numbers["index"] = static_cast<double>(m.index);
  if (m.job.start) {
    w.body.snapshots.push_back(*m.job.start);
  }
  w.record = m.job.partial;
  return encode_wire(std::move(w));
}

std::vector<unsigned char> encode(const StopMessage&) {
  return encode_wire(wire(MessageKind::kStop));
}

std::vector<unsigned char> encode(const CheckpointMessage& m) {
  Wire w = wire(MessageKind::kCheckpoint);
  w.record = m.record;
  return encode_wire(std::move(w));
}

std::vector<unsigned char> encode(const ResultMessage& m) {
  const Outcome& o = m.outcome;
  Wire w = wire(MessageKind::kResult);
  auto& n = w.body.numbers;
  n["ok"] = o.ok ? 1.0 : 0.0;
  n["interrupted"] = o.interrupted ? 1.0 : 0.0;
  n["wall"] = o.wall;
  n["steps"] = static_cast<double>(o.steps);
  if (!o.error.empty()) {
    w.body.strings["error"] = o.error;
  }
  if (!o.warnings.empty()) {
    w.body.strings["warnings"] = join_lines(o.warnings);
  }
  if (o.ok) {
    w.record = o.record;
  }
  return encode_wire(std::move(w));
}

std::vector<unsigned char> encode(const HaltMessage& m) {
  return encode_wire(wire(m.halt ? MessageKind::kHalt : MessageKind::kDone));
}

JobChannel decode_job(const std::vector<unsigned char>& bytes, int source) {
  Received r = receive_wire(bytes, source);
  if (r.kind == MessageKind::kStop) {
    return StopMessage{};
  }
  if (r.kind != MessageKind::kJob) {
    wrong_channel(source);
  }
  JobMessage m;
  m.index = static_cast<std::size_t>(r.count("index"));
  if (r.w.body.snapshots.size() > 1) {
    malformed(source, "a job with several start states");
  }
  if (!r.w.body.snapshots.empty()) {
    m.job.start = std::move(r.w.body.snapshots.front());
  }
  m.job.partial = std::move(r.w.record);
  if (m.job.start && m.job.partial) {
    malformed(source, "a job with a start and a checkpoint");
  }
  return m;
}

ReplyChannel decode_reply(const std::vector<unsigned char>& bytes, int source) {
  Received r = receive_wire(bytes, source);
  if (r.kind == MessageKind::kCheckpoint) {
    if (!r.w.record) {
      malformed(source, "a checkpoint without its record");
    }
    return CheckpointMessage{std::move(*r.w.record)};
  }
  if (r.kind != MessageKind::kResult) {
    wrong_channel(source);
  }
  ResultMessage m;
  Outcome& o = m.outcome;
  o.ok = r.flag("ok");
  o.interrupted = r.flag("interrupted");
  o.wall = r.number("wall");
  o.steps = r.count("steps");
  o.error = r.text("error");
  o.warnings = split_lines(r.text("warnings"));
  if (o.ok != r.w.record.has_value()) {
    malformed(source, "a result's record does not match ok");
  }
  if (r.w.record) {
    o.record = std::move(*r.w.record);
  }
  return m;
}

HaltMessage decode_halt(const std::vector<unsigned char>& bytes, int source) {
  const Received r = receive_wire(bytes, source);
  if (r.kind != MessageKind::kHalt && r.kind != MessageKind::kDone) {
    wrong_channel(source);
  }
  return HaltMessage{r.kind == MessageKind::kHalt};
}

}  // namespace demcal::run
