#include "simulate.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <iostream>
#include <map>
#include <mutex>
#include <numeric>
#include <optional>
#include <set>
#include <sstream>
#include <thread>

#include "commands.hpp"
#include "demcal/common/memory.hpp"
#include "demcal/dem/generate.hpp"
#include "demcal/records/hdf5_io.hpp"
#include "fit_options.hpp"
#include "memory_estimate.hpp"
#include "mpi_world.hpp"
#include "option_parsing.hpp"
#include "output_lock.hpp"
#include "record_convert.hpp"
#include "toml_reader.hpp"

namespace demcal::cli {

namespace {

using Clock = std::chrono::steady_clock;

// Set by SIGINT / SIGTERM (or the testing aid): running tests checkpoint and stop.
std::atomic<bool> g_stop{false};
std::atomic<int> g_checkpoints_left{0};

extern "C" void on_signal(int) {
  g_stop.store(true);
}

std::string hms(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "--:--:--";
  const auto s = static_cast<long long>(seconds + 0.5);
  char buf[32];
  std::snprintf(buf, sizeof buf, "%lld:%02lld:%02lld", s / 3600, (s / 60) % 60, s % 60);
  return buf;
}

// Largest strain rate of a plan's stages: lambda times the larger of the volumetric and
// deviatoric magnitude of the direction.
double max_rate(const dem::TestPlan& plan) {
  double r = 0.0;
  for (const dem::Stage& st : plan.stages)
    if (const auto* s = std::get_if<dem::StrainStage>(&st))
      r = std::max(r, s->scale() * std::max(std::abs(s->direction.sum()),
                                            dem::deviatoric_invariant_diagonal(s->direction)));
  return r;
}

// Stretches of consecutive samples that break a quasi-static threshold, as warnings.
std::vector<std::string> quasi_static_warnings(const records::TestRecord& rec,
                                               const QuasiStaticThresholds& q) {
  std::vector<std::string> out;
  const auto& t = rec.series;
  if (t.rows() == 0) return out;
  const auto& nu = t.at("nu").values;
  const auto& ed = t.at("eps_dev").values;
  const auto& ps = t.at("p_star").values;
  const auto& rate = t.at("strain_rate").values;
  const auto& stage = t.at("stage").values;
  auto scan = [&](const char* column, double limit, const char* what) {
    const auto& v = t.at(column).values;
    std::size_t k = 0;
    while (k < v.size()) {
      auto bad = [&](std::size_t i) {
        return rate[i] > 0.0 && ps[i] >= q.min_p_star && v[i] > limit;
      };
      if (!bad(k)) {
        ++k;
        continue;
      }
      std::size_t e = k;
      double worst = v[k];
      while (e + 1 < v.size() && bad(e + 1)) worst = std::max(worst, v[++e]);
      std::ostringstream os;
      os << "test '" << rec.name << "': " << what << " above " << limit << " (max " << worst
         << ") for nu " << nu[k] << " to " << nu[e] << ", eps_dev " << ed[k] << " to " << ed[e]
         << " in stage " << stage[k] + 1 << ", samples " << k << "-" << e
         << "; lower the strain rate for quasi-static results";
      out.push_back(os.str());
      k = e + 1;
    }
  };
  scan("inertial_number", q.max_inertial_number, "inertial number");
  scan("kinetic_ratio", q.max_kinetic_ratio, "E_kin/E_el");
  return out;
}

// Prints the plan with an estimate of the steps of each test (relaxations counted at their cap)
// and returns the estimated total particle-steps.
double print_plan(const std::vector<dem::TestPlan>& plans, const SimulationConfig& config,
                  double dt) {
  std::map<std::string, double> start_nu;  // volume fraction of each snapshot
  start_nu[""] = config.gas.volume_fraction;
  double total = 0.0;
  std::printf("%-16s %-14s %14s  stages\n", "test", "start", "steps (est.)");
  for (const dem::TestPlan& p : plans) {
    double nu = start_nu.count(p.start) ? start_nu[p.start] : 0.0;
    double steps = 0.0;
    std::string stages;
    for (const dem::Stage& st : p.stages) {
      stages += (stages.empty() ? "" : ", ") + dem::stage_label(st);
      if (const auto* s = std::get_if<dem::StrainStage>(&st)) {
        const double lambda = s->scale();
        if (s->stop == dem::StopKind::kVolumeFraction && nu > 0.0) {
          steps +=
              std::abs(std::log(s->target / nu)) / (lambda * std::abs(s->direction.sum()) * dt);
          for (double v : s->snapshot_at_nu)
            start_nu[dem::snapshot_name(s->snapshot_prefix, v)] = v;
          nu = s->target;
        } else if (s->stop == dem::StopKind::kDeviatoricStrain) {
          steps += s->target / (lambda * dem::deviatoric_invariant_diagonal(s->direction) * dt);
        } else if (s->stop == dem::StopKind::kStrain) {
          steps += s->target / (lambda * dt);
          nu *= std::exp(s->target * s->direction.sum());
        }
      } else if (const auto* r = std::get_if<dem::RelaxStage>(&st)) {
        steps += static_cast<double>(r->max_steps);
      } else {
        start_nu[std::get<dem::SnapshotStage>(st).name] = nu;
      }
    }
    total += steps * static_cast<double>(config.gas.count);
    std::printf("%-16s %-14s %14.3g  %s\n", p.name.c_str(),
                p.start.empty() ? "(gas)" : p.start.c_str(), steps, stages.c_str());
  }
  std::printf("total about %.3g particle-steps (relaxations at their caps)\n", total);
  return total;
}

class Printer {
 public:
  explicit Printer(bool quiet) : quiet_(quiet) {}
  void line(const std::string& s) {
    if (quiet_) return;
    std::lock_guard<std::mutex> lock(mu_);
    std::cout << s << std::endl;
  }
  void always(const std::string& s) {
    std::lock_guard<std::mutex> lock(mu_);
    std::cout << s << std::endl;
  }
  void warn(const std::string& s) {
    std::lock_guard<std::mutex> lock(mu_);
    std::cerr << "demcal: warning: " << s << std::endl;
  }

 private:
  bool quiet_;
  std::mutex mu_;
};

// Where a running test sends its checkpoints: the run's store, or rank 0 over MPI.
class CheckpointSink {
 public:
  virtual ~CheckpointSink() = default;
  virtual void checkpoint(records::TestRecord rec) = 0;
};

// The records of the run so far, written atomically after each completed test and checkpoint.
// Only one process (rank 0 under MPI) has one.
class RunStore final : public CheckpointSink {
 public:
  RunStore(records::RunRecord header, std::vector<std::string> order, std::string path)
      : header_(std::move(header)), order_(std::move(order)), path_(std::move(path)) {}

  void complete(records::TestRecord rec) {
    std::lock_guard<std::mutex> lock(mu_);
    partial_.erase(rec.name);
    done_[rec.name] = std::move(rec);
    write_locked();
  }
  void checkpoint(records::TestRecord rec) override {
    std::lock_guard<std::mutex> lock(mu_);
    partial_[rec.name] = std::move(rec);
    write_locked();
    // The testing aid counts the checkpoints of the whole run, from every rank.
    if (g_checkpoints_left.load() > 0 && --g_checkpoints_left == 0) g_stop.store(true);
  }
  void finish() {
    std::lock_guard<std::mutex> lock(mu_);
    header_.end_time = utc_now();
    write_locked();
  }
  void flush() {
    std::lock_guard<std::mutex> lock(mu_);
    write_locked();
  }
  // Start state by name among completed tests (copied under the lock).
  std::optional<records::Snapshot> snapshot(const std::string& name) {
    std::lock_guard<std::mutex> lock(mu_);
    for (const auto& [n, rec] : done_)
      for (const auto& s : rec.snapshots)
        if (s.name == name) return s;
    return std::nullopt;
  }
  bool has_snapshot(const std::string& name) {
    std::lock_guard<std::mutex> lock(mu_);
    for (const auto& [n, rec] : done_)
      for (const auto& s : rec.snapshots)
        if (s.name == name) return true;
    return false;
  }
  void preload_done(records::TestRecord rec) { done_[rec.name] = std::move(rec); }
  void preload_partial(records::TestRecord rec) { partial_[rec.name] = std::move(rec); }

 private:
  void write_locked() {
    records::RunRecord run = header_;
    for (const std::string& name : order_) {
      if (auto it = done_.find(name); it != done_.end()) {
        run.tests.push_back(it->second);
      } else if (auto jt = partial_.find(name); jt != partial_.end()) {
        run.tests.push_back(jt->second);
      }
    }
    records::write_run(run, path_);
  }

  std::mutex mu_;
  records::RunRecord header_;
  std::vector<std::string> order_;
  std::string path_;
  std::map<std::string, records::TestRecord> done_, partial_;
};

class TestRun : public dem::TestObserver {
 public:
  TestRun(const dem::TestPlan& plan, CheckpointSink& store, Printer& printer,
          double progress_seconds)
      : plan_(plan),
        store_(store),
        printer_(printer),
        every_(progress_seconds),
        rec_(empty_record(plan)) {}
  // Continue an interrupted test: its record so far, without the checkpoint snapshot.
  void resume_from(records::TestRecord partial) {
    rec_ = std::move(partial);
    const std::string ck = plan_.name + ".checkpoint";
    std::erase_if(rec_.snapshots, [&](const records::Snapshot& s) { return s.name == ck; });
    for (auto it = rec_.numbers.begin(); it != rec_.numbers.end();)
      it = it->first.rfind("cursor.", 0) == 0 ? rec_.numbers.erase(it) : std::next(it);
  }

  void on_sample(const dem::Sample& s) override {
    rec_.series.append_row(standard_row(s));
    last_ = s;
  }
  void on_snapshot(const std::string& name, const dem::System& sys) override {
    rec_.snapshots.push_back(to_snapshot(name, sys));
  }
  void on_stage_end(std::size_t stage, const dem::System& sys) override {
    // A snapshot stage right after this one stores the same state under its own name.
    if (stage + 1 < plan_.stages.size() &&
        std::holds_alternative<dem::SnapshotStage>(plan_.stages[stage + 1]))
      return;
    rec_.snapshots.push_back(to_snapshot(plan_.name + ".stage" + std::to_string(stage + 1) + "." +
                                             dem::stage_label(plan_.stages[stage]),
                                         sys));
  }
  void on_checkpoint(const dem::System& sys, const dem::Cursor& cursor) override {
    records::TestRecord copy = rec_;
    copy.complete = false;
    copy.snapshots.push_back(to_snapshot(plan_.name + ".checkpoint", sys));
    store_cursor(cursor, copy.numbers);
    store_.checkpoint(std::move(copy));
  }
  void on_progress(const dem::Progress& p) override {
    const auto now = Clock::now();
    if (p.stage != stage_) {
      stage_ = p.stage;
      stage_begin_ = now;
      stage_steps_ = p.m.step;
    }
    if (std::chrono::duration<double>(now - last_print_).count() < every_) return;
    const double in_stage = std::chrono::duration<double>(now - stage_begin_).count();
    const double eta = p.fraction > 0.0 ? in_stage * (1.0 - p.fraction) / p.fraction : -1.0;
    const double ps = in_stage > 0 ? static_cast<double>(p.m.step - stage_steps_) *
                                         static_cast<double>(n_) / in_stage
                                   : 0.0;
    if (ps <= 0.0) return;  // the first report of a stage has no rate yet
    last_print_ = now;
    char buf[256];
    std::snprintf(
        buf, sizeof buf,
        "[%s] stage %zu/%zu %-10s nu %.4f p* %.3e s %.3f  %3.0f%%  %.2e particle-steps/s  "
        "stage ETA %s",
        plan_.name.c_str(), p.stage + 1, plan_.stages.size(), p.label.c_str(), p.m.nu, p.m.p_star,
        last_.s_signed, 100.0 * p.fraction, ps, hms(eta).c_str());
    printer_.line(buf);
  }
  void on_warning(const std::string& w) override {
    warnings_.push_back(w);
    printer_.warn(w);
  }
  bool should_stop() override { return g_stop.load(); }

  records::TestRecord& record() { return rec_; }
  std::vector<std::string>& warnings() { return warnings_; }
  void set_particles(std::size_t n) { n_ = n; }

 private:
  const dem::TestPlan& plan_;
  CheckpointSink& store_;
  Printer& printer_;
  double every_;
  records::TestRecord rec_;
  dem::Sample last_;
  std::vector<std::string> warnings_;
  std::size_t stage_ = static_cast<std::size_t>(-1);
  Clock::time_point stage_begin_ = Clock::now(), last_print_{};
  std::int64_t stage_steps_ = 0;
  std::size_t n_ = 0;
};

// Lines joined with '\n' (no trailing newline), and back: warnings in a record or a message.
std::string join_lines(const std::vector<std::string>& lines) {
  std::string all;
  for (const std::string& l : lines) all += (all.empty() ? "" : "\n") + l;
  return all;
}

std::vector<std::string> split_lines(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) out.push_back(line);
  return out;
}

struct Outcome {
  bool ok = false;
  bool interrupted = false;
  std::string error;
  double wall = 0.0;
  std::int64_t steps = 0;
  records::TestRecord record;  // the completed test, when ok
  std::vector<std::string> warnings;
};

// What a test starts from: the start snapshot, or the record of its interrupted run so far
// (with its checkpoint snapshot) to continue; neither for a test that starts from the gas.
struct TestJob {
  std::optional<records::Snapshot> start;
  std::optional<records::TestRecord> partial;
};

// " on rank R (HOST)" under MPI, for the progress lines of a test; "" otherwise.
std::string where() {
  if (mpi::size() <= 1) return "";
  return " on rank " + std::to_string(mpi::rank()) + " (" + host_name() + ")";
}

// Runs one test from its job and returns its outcome with the completed record. Checkpoints go to
// `sink`. Exceptions of the test become the outcome's error.
Outcome execute_test(const dem::TestPlan& plan, const TestJob& job, CheckpointSink& sink,
                     Printer& printer, const SimulationConfig& config, double progress_seconds) {
  TestRun obs(plan, sink, printer, progress_seconds);
  Outcome out;
  const auto t0 = Clock::now();
  try {
    std::optional<dem::System> sys;
    dem::Cursor cursor;
    if (job.partial) {
      const records::Snapshot* ck = nullptr;
      for (const auto& s : job.partial->snapshots)
        if (s.name == plan.name + ".checkpoint") ck = &s;
      if (!ck) throw std::runtime_error("interrupted test '" + plan.name + "' has no checkpoint");
      sys.emplace(from_snapshot(*ck, config.system));
      cursor = load_cursor(job.partial->numbers, plan.name);
      obs.resume_from(*job.partial);
      printer.line("[" + plan.name + "] resuming at step " + std::to_string(sys->steps()) +
                   where());
    } else if (plan.start.empty()) {
      dem::GasOptions gas_options = config.gas;
      gas_options.seed = plan.seed;
      dem::Gas gas = dem::random_gas(gas_options);
      sys.emplace(std::move(gas.particles), gas.cell, config.system);
    } else {
      if (!job.start)
        throw std::runtime_error("the start state '" + plan.start + "' of test '" + plan.name +
                                 "' is missing");
      sys.emplace(from_snapshot(*job.start, config.system));
    }
    obs.set_particles(sys->particles().size());
    const std::int64_t step0 = sys->steps();
    if (!job.partial)
      printer.line("[" + plan.name + "] start" +
                   (plan.start.empty() ? " from the random gas" : " from " + plan.start) + where());
    if (!dem::run_test(plan, *sys, config.sampling, obs, cursor)) {
      out.interrupted = true;
      printer.line("[" + plan.name + "] interrupted at step " + std::to_string(sys->steps()) +
                   "; checkpoint written");
      return out;
    }
    out.wall = std::chrono::duration<double>(Clock::now() - t0).count();
    out.steps = sys->steps() - step0;

    records::TestRecord& rec = obs.record();
    rec.complete = true;
    rec.snapshots.push_back(to_snapshot(plan.name + ".end", *sys));
    const double pressure = rec.series.rows() ? rec.series.at("P").values.back() : 0.0;
    const dem::DimensionlessGroups g =
        dem::dimensionless_groups(config.system.material, sys->r_min(), sys->r_mean(), sys->r_max(),
                                  sys->dt(), max_rate(plan), pressure);
    auto& n = rec.numbers;
    store_groups(g, n);
    n["seed"] = static_cast<double>(plan.seed);  // the replica's gas (exact below 2^53)
    n["max_strain_rate"] = max_rate(plan);
    n["steps"] = static_cast<double>(sys->steps());
    n["wall_time_s"] = out.wall;
    n["particle_steps_per_s"] = out.wall > 0
                                    ? static_cast<double>(out.steps) *
                                          static_cast<double>(sys->particles().size()) / out.wall
                                    : 0.0;
    for (const std::string& w : quasi_static_warnings(rec, config.quasi_static)) obs.on_warning(w);
    if (!obs.warnings().empty()) rec.strings["warnings"] = join_lines(obs.warnings());
    char buf[200];
    std::snprintf(buf, sizeof buf,
                  "[%s] done: %lld steps in %s (%.2e particle-steps/s), %zu samples",
                  plan.name.c_str(), static_cast<long long>(out.steps), hms(out.wall).c_str(),
                  n["particle_steps_per_s"], rec.series.rows());
    printer.line(buf);
    out.warnings = obs.warnings();
    out.record = std::move(rec);
    out.ok = true;
  } catch (const std::exception& e) {
    out.error = e.what();
    printer.warn("test '" + plan.name + "' failed: " + out.error);
  }
  return out;
}

// --- MPI ---------------------------------------------------------------------------------------
// Rank 0 holds the store and the scheduler. Every other rank offers test slots (--threads each);
// for each remote slot, a thread of rank 0 sends it jobs and files its checkpoints and results
// as if the test ran locally. A job carries the start snapshot (or the interrupted record), and a
// test's result depends on nothing else, so the records equal the serial run's (bitwise in the
// deterministic engine) whatever the placement. Messages are run-record images
// (records::encode_run): the test "message" carries the kind, numbers and strings and a job's
// start snapshot; the run's checkpoint slot carries a test record.
struct Message {
  std::string kind;  // "job", "stop", "checkpoint", "result"
  std::map<std::string, double> numbers;
  std::map<std::string, std::string> strings;
  std::optional<records::Snapshot> snapshot;
  std::optional<records::TestRecord> record;
};

std::vector<unsigned char> encode(const Message& m) {
  records::RunRecord run;
  records::TestRecord t;
  t.name = "message";
  t.mode = "custom";  // a record must carry a schema mode; the kind travels as a string
  t.numbers = m.numbers;
  t.strings = m.strings;
  t.strings["message.kind"] = m.kind;
  if (m.snapshot) t.snapshots.push_back(*m.snapshot);
  run.tests.push_back(std::move(t));
  run.checkpoint = m.record;
  return records::encode_run(run);
}

Message decode(const std::vector<unsigned char>& bytes, int source) {
  records::RunRecord run =
      records::decode_run(bytes, "message from MPI rank " + std::to_string(source));
  if (run.tests.size() != 1 || run.tests[0].name != "message")
    throw std::runtime_error("malformed message from MPI rank " + std::to_string(source));
  records::TestRecord& t = run.tests[0];
  const auto kind = t.strings.find("message.kind");
  if (kind == t.strings.end())
    throw std::runtime_error("malformed message from MPI rank " + std::to_string(source));
  Message m{kind->second, std::move(t.numbers), {}, std::nullopt, std::move(run.checkpoint)};
  t.strings.erase(kind);
  m.strings = std::move(t.strings);
  if (!t.snapshots.empty()) m.snapshot = std::move(t.snapshots.front());
  return m;
}

// Tags of remote slot g (numbered over ranks 1.. in rank order): jobs to it, replies from it.
int job_tag(int g) {
  return 100 + 2 * g;
}
// Tag of the one message rank 0 sends each other rank's watcher: "halt" (stop the running tests
// at their next sample, as a signal does) or "done".
constexpr int kHaltTag = 99;
int reply_tag(int g) {
  return 101 + 2 * g;
}

// A remote slot's checkpoints, sent to rank 0.
class ForwardSink final : public CheckpointSink {
 public:
  explicit ForwardSink(int slot) : slot_(slot) {}
  void checkpoint(records::TestRecord rec) override {
    Message m{"checkpoint", {}, {}, std::nullopt, std::move(rec)};
    mpi::send(0, reply_tag(slot_), encode(m));
  }

 private:
  int slot_;
};

// Test slots of this rank: --threads, or this node's hardware threads shared by its ranks.
int slots_of_this_rank(const SimulateOptions& options) {
  if (options.threads > 0) return options.threads;
  const int hw = std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  return std::max(1, hw / std::max(1, mpi::local_size()));
}

// First remote slot number of each rank (ranks 1..), from every rank's slot count.
std::vector<int> first_slots(const std::vector<int>& slots) {
  std::vector<int> first(slots.size(), 0);
  for (std::size_t r = 2; r < slots.size(); ++r) first[r] = first[r - 1] + slots[r - 1];
  return first;
}

// A rank other than 0: serve jobs on each slot until rank 0 says stop; returns the run's exit code.
int serve_remote(const SimulationConfig& config, const SimulateOptions& options) {
  const int status = mpi::broadcast(0);  // rank 0's setup: -1 proceed, else its exit code
  if (status >= 0) return status;
  const std::vector<dem::TestPlan> plans = build_test_plans(config);
  const std::vector<int> slots = mpi::all_gather(slots_of_this_rank(options));
  const int first = first_slots(slots)[static_cast<std::size_t>(mpi::rank())];
  Printer printer(options.quiet);
  auto serve = [&](int g) {
    try {
      for (;;) {
        Message job = decode(mpi::receive(0, job_tag(g)), 0);
        if (job.kind == "stop") return;
        const auto i = static_cast<std::size_t>(job.numbers.at("index"));
        if (i >= plans.size()) throw std::runtime_error("job for test " + std::to_string(i));
        ForwardSink sink(g);
        Outcome o = execute_test(plans[i], TestJob{std::move(job.snapshot), std::move(job.record)},
                                 sink, printer, config, options.progress_seconds);
        Message reply{"result",
                      {{"ok", o.ok ? 1.0 : 0.0},
                       {"interrupted", o.interrupted ? 1.0 : 0.0},
                       {"wall", o.wall},
                       {"steps", static_cast<double>(o.steps)}},
                      {},
                      std::nullopt,
                      std::nullopt};
        if (!o.error.empty()) reply.strings["error"] = o.error;
        if (!o.warnings.empty()) reply.strings["warnings"] = join_lines(o.warnings);
        if (o.ok) reply.record = std::move(o.record);
        mpi::send(0, reply_tag(g), encode(reply));
      }
    } catch (const std::exception& e) {
      std::cerr << "demcal: error: MPI rank " << mpi::rank() << ": " << e.what() << std::endl;
      mpi::abort(1);
    }
  };
  g_stop.store(false);
  auto old_int = std::signal(SIGINT, on_signal);
  auto old_term = std::signal(SIGTERM, on_signal);
  {
    std::thread watcher([] {
      try {
        if (decode(mpi::receive(0, kHaltTag), 0).kind == "halt") g_stop.store(true);
      } catch (const std::exception& e) {
        std::cerr << "demcal: error: MPI rank " << mpi::rank() << ": " << e.what() << std::endl;
        mpi::abort(1);
      }
    });
    std::vector<std::thread> pool;
    for (int s = 0; s < slots[static_cast<std::size_t>(mpi::rank())]; ++s)
      pool.emplace_back(serve, first + s);
    for (auto& t : pool) t.join();
    watcher.join();
  }
  std::signal(SIGINT, old_int);
  std::signal(SIGTERM, old_term);
  return mpi::broadcast(0);  // rank 0's exit code
}

// Runs the programme with the store on this process (the serial run, or rank 0 under MPI).
int run_root(const SimulationConfig& config, const SimulateOptions& options) {
  const auto t_start = Clock::now();
  Printer printer(options.quiet);
  const double r_min = config.gas.radii.r_min();
  const dem::TimeStepLimits limits = dem::time_step_limits(config.system.material, r_min);
  const double tc = limits.contact_time_smallest;
  const double dt = config.system.dt;  // resolved by parse_simulation_config (default t_c/50)
  const std::vector<dem::TestPlan> plans = build_test_plans(config);

  // Setup: the other ranks wait for its outcome (-1: go on; else the exit code).
  std::map<std::string, records::TestRecord> done, partial;
  std::optional<RunStore> store_slot;
  std::optional<OutputLock> output_lock;
  try {
    const MemoryEstimate memory =
        estimate_simulation_memory(config, plans, slots_of_this_rank(options));
    if (options.dry_run) {
      print_plan(plans, config, dt);
      std::printf("memory about %s (%s)\n", common::format_bytes(memory.bytes).c_str(),
                  memory.breakdown.c_str());
      (void)mpi::broadcast(0);
      return 0;
    }
    namespace fs = std::filesystem;
    check_simulation_memory(memory, config.source, options.force);
    output_lock.emplace(options.output);
    const bool exists = fs::exists(options.output);
    if (exists && !options.resume && !options.overwrite)
      throw ConfigError(options.output +
                        " exists; use --resume to continue that run or --overwrite to replace it");
    records::RunRecord header;
    if (options.resume && exists) {
      records::RunRecord old =
          records::read_run(options.output, RecordReadOptions(options.max_memory));
      if (old.config_text != config.text)
        throw ConfigError(options.output + " was made with a different config than " +
                          config.source + "; resume needs the same config (or use --overwrite)");
      header = old;
      header.quasi_static = config.quasi_static;  // also when the records predate the attribute
      header.tests.clear();
      for (auto& t : old.tests) (t.complete ? done : partial)[t.name] = std::move(t);
    } else {
      header = run_header(config);
    }
    header.end_time.clear();
    std::vector<std::string> order;
    for (const auto& p : plans) order.push_back(p.name);
    store_slot.emplace(header, order, options.output);
    for (auto& [n, t] : done) store_slot->preload_done(std::move(t));
    store_slot->flush();  // fail early on an unwritable output path
  } catch (const ConfigError&) {
    (void)mpi::broadcast(2);
    throw;
  } catch (const records::ReadError&) {
    (void)mpi::broadcast(2);
    throw;
  } catch (...) {
    (void)mpi::broadcast(1);
    throw;
  }
  (void)mpi::broadcast(-1);
  RunStore& store = *store_slot;

  std::set<std::string> finished;
  for (const auto& p : plans)
    if (done.count(p.name)) finished.insert(p.name);
  const std::vector<int> slots = mpi::all_gather(slots_of_this_rank(options));
  const int remote_slots = std::accumulate(slots.begin() + 1, slots.end(), 0);
  {
    char buf[256];
    std::snprintf(buf, sizeof buf, "demcal simulate: %zu tests, N = %zu, dt = %.4g (t_c/%.1f)",
                  plans.size(), config.gas.count, dt, tc / dt);
    std::string line = buf;
    if (mpi::size() > 1)
      line += ", " + std::to_string(mpi::size()) + " MPI ranks with " +
              std::to_string(slots[0] + remote_slots) + " test slots";
    if (!finished.empty()) line += ", " + std::to_string(finished.size()) + " already complete";
    printer.always(line + " -> " + options.output);
  }

  // Scheduler: a test runs once its start snapshot exists, on the first free slot.
  std::mutex mu;
  std::condition_variable cv;
  std::vector<int> state(plans.size(), 0);  // 0 pending, 1 running, 2 done, 3 failed, 4 stopped
  std::vector<Outcome> outcomes(plans.size());
  for (std::size_t i = 0; i < plans.size(); ++i)
    if (finished.count(plans[i].name)) state[i] = 2;
  int running = 0;
  bool failed = false;

  auto ready = [&](std::size_t i) {
    return state[i] == 0 && (plans[i].start.empty() || store.has_snapshot(plans[i].start));
  };
  using Executor = std::function<Outcome(std::size_t, TestJob)>;
  auto local = [&](std::size_t i, TestJob job) {
    return execute_test(plans[i], job, store, printer, config, options.progress_seconds);
  };
  // Remote slot g on rank r: send the job, file its checkpoints, return its result.
  auto remote = [&](int g, int r) {
    return [&, g, r](std::size_t i, TestJob job) {
      Message m{"job",
                {{"index", static_cast<double>(i)}},
                {},
                std::move(job.start),
                std::move(job.partial)};
      mpi::send(r, job_tag(g), encode(m));
      for (;;) {
        Message reply = decode(mpi::receive(r, reply_tag(g)), r);
        if (reply.kind == "checkpoint" && reply.record) {
          store.checkpoint(std::move(*reply.record));
          continue;
        }
        if (reply.kind != "result")
          throw std::runtime_error("unexpected message '" + reply.kind + "' from MPI rank " +
                                   std::to_string(r));
        Outcome o;
        o.ok = reply.numbers["ok"] != 0.0;
        o.interrupted = reply.numbers["interrupted"] != 0.0;
        o.wall = reply.numbers["wall"];
        o.steps = static_cast<std::int64_t>(reply.numbers["steps"]);
        o.error = reply.strings["error"];
        o.warnings = split_lines(reply.strings["warnings"]);
        if (o.ok && !reply.record)
          throw std::runtime_error("result without its record from MPI rank " + std::to_string(r));
        if (reply.record) o.record = std::move(*reply.record);
        return o;
      }
    };
  };

  auto worker = [&](const Executor& execute) {
    std::unique_lock<std::mutex> lock(mu);
    for (;;) {
      std::size_t pick = plans.size();
      cv.wait(lock, [&] {
        if (failed) return true;
        for (std::size_t i = 0; i < plans.size(); ++i)
          if (ready(i)) {
            pick = i;
            return true;
          }
        bool pending = std::any_of(state.begin(), state.end(), [](int s) { return s == 0; });
        return !pending || running == 0;
      });
      if (failed || pick == plans.size()) {
        cv.notify_all();
        return;
      }
      state[pick] = 1;
      ++running;
      lock.unlock();
      const dem::TestPlan& plan = plans[pick];
      TestJob job;
      if (auto it = partial.find(plan.name); it != partial.end())
        job.partial = it->second;
      else if (!plan.start.empty())
        job.start = store.snapshot(plan.start);
      Outcome o;
      try {
        o = execute(pick, std::move(job));
        if (o.ok) store.complete(std::move(o.record));
      } catch (const std::exception& e) {
        // Only the store or MPI fail here: the run cannot go on consistently.
        std::cerr << "demcal: error: test '" << plan.name << "': " << e.what() << std::endl;
        mpi::abort(1);
      }
      o.record = {};
      lock.lock();
      outcomes[pick] = std::move(o);
      state[pick] = outcomes[pick].ok ? 2 : outcomes[pick].interrupted ? 4 : 3;
      if (!outcomes[pick].ok) failed = true;
      --running;
      cv.notify_all();
    }
  };
  g_stop.store(false);
  g_checkpoints_left.store(options.stop_after_checkpoints);
  auto old_int = std::signal(SIGINT, on_signal);
  auto old_term = std::signal(SIGTERM, on_signal);
  {
    std::vector<Executor> executors(static_cast<std::size_t>(slots[0]), Executor(local));
    std::vector<std::pair<int, int>> remote_slot_ranks;  // (slot g, its rank)
    const std::vector<int> first = first_slots(slots);
    for (int r = 1; r < mpi::size(); ++r)
      for (int s = 0; s < slots[static_cast<std::size_t>(r)]; ++s)
        remote_slot_ranks.emplace_back(first[static_cast<std::size_t>(r)] + s, r);
    for (const auto& [g, r] : remote_slot_ranks) executors.emplace_back(remote(g, r));
    // Tells the other ranks once: "halt" as soon as this rank is interrupted, else "done".
    std::atomic<bool> pool_done{false};
    auto tell_ranks = [](const char* kind) {
      for (int r = 1; r < mpi::size(); ++r)
        mpi::send(r, kHaltTag, encode(Message{kind, {}, {}, std::nullopt, std::nullopt}));
    };
    std::thread monitor;
    if (mpi::size() > 1)
      monitor = std::thread([&] {
        while (!pool_done.load()) {
          if (g_stop.load()) return tell_ranks("halt");
          std::this_thread::sleep_for(std::chrono::milliseconds(20));
        }
        tell_ranks("done");
      });
    std::vector<std::thread> pool;
    for (const Executor& e : executors) pool.emplace_back(worker, std::cref(e));
    for (auto& t : pool) t.join();
    pool_done.store(true);
    if (monitor.joinable()) monitor.join();
    for (const auto& [g, r] : remote_slot_ranks)
      mpi::send(r, job_tag(g), encode(Message{"stop", {}, {}, std::nullopt, std::nullopt}));
  }
  std::signal(SIGINT, old_int);
  std::signal(SIGTERM, old_term);
  store.finish();

  // Summary.
  const double wall = std::chrono::duration<double>(Clock::now() - t_start).count();
  std::ostringstream os;
  os << "\nsummary (" << hms(wall) << " wall):\n";
  int n_warn = 0, n_bad = 0;
  for (std::size_t i = 0; i < plans.size(); ++i) {
    char buf[200];
    const char* st = state[i] == 2   ? (outcomes[i].wall > 0 ? "done" : "kept")
                     : state[i] == 3 ? "FAILED"
                     : state[i] == 4 ? "stopped"
                                     : "not run";
    std::snprintf(buf, sizeof buf, "  %-14s %-8s %10lld steps  %s  %zu warning(s)\n",
                  plans[i].name.c_str(), st, static_cast<long long>(outcomes[i].steps),
                  hms(outcomes[i].wall).c_str(), outcomes[i].warnings.size());
    os << buf;
    n_warn += static_cast<int>(outcomes[i].warnings.size());
    if (state[i] != 2) ++n_bad;
  }
  os << "records: " << options.output;
  printer.always(os.str());
  int code = 0;
  // A test stopped by a signal on its own rank counts as an interrupted run too.
  if (g_stop.load() || std::count(state.begin(), state.end(), 4) > 0) {
    std::cerr << "demcal: interrupted; every finished test and a checkpoint of each running test "
              << "are in " << options.output << ". Resume with:\n  " << options.resume_hint << "\n";
    code = kExitInterrupted;
  } else if (n_bad > 0) {
    std::cerr << "demcal: " << n_bad << " test(s) did not complete; fix the cause and rerun with "
              << "--resume to keep the finished tests\n";
    code = 1;
  } else if (n_warn > 0) {
    std::cerr << "demcal: " << n_warn << " warning(s); see above and the records\n";
  }
  return mpi::broadcast(code);
}

}  // namespace

int run_simulation(const SimulationConfig& config, const SimulateOptions& options) {
  if (mpi::size() > 1 && mpi::rank() != 0) return serve_remote(config, options);
  return run_root(config, options);
}

void add_simulate_command(CLI::App& app) {
  auto opts = std::make_shared<SimulateOptions>();
  auto config = std::make_shared<std::string>();
  CLI::App* cmd = app.add_subcommand(
      "simulate",
      "Run the DEM programme of CONFIG (default: the embedded examples/quick.toml) "
      "into the records file");
  cmd->add_option("config", *config, "simulation config (TOML); see docs/config.md");
  auto* out = cmd->add_option("-o,--output", opts->output, "records file (HDF5)");
  cmd->add_flag("--dry-run", opts->dry_run,
                "validate the config, print the tests and their estimated steps, run nothing");
  cmd->add_option("--threads", opts->threads, "tests run at once (0: all hardware threads)")
      ->check(CLI::Range(0, 1024));
  cmd->add_flag("--resume", opts->resume, "continue the run in OUTPUT from its checkpoints");
  cmd->add_flag("--overwrite", opts->overwrite, "replace an existing OUTPUT");
  cmd->add_option("--max-memory", opts->max_memory, kMaxMemoryHelp);
  cmd->add_flag("--force", opts->force,
                "run even when the memory estimate exceeds the free memory");
  cmd->add_flag("-q,--quiet", opts->quiet, "no progress lines");
  cmd->add_option("--progress-seconds", opts->progress_seconds, "seconds between progress lines")
      ->check(CLI::Range(0.0, 86400.0));
  cmd->add_option("--stop-after-checkpoints", opts->stop_after_checkpoints,
                  "testing aid: act as if interrupted after N checkpoints")
      ->group("Testing");
  cmd->callback([opts, config, out] {
    if (!opts->dry_run && out->count() == 0)
      throw CLI::ValidationError("--output", "the records file is required (or use --dry-run)");
    opts->resume_hint = mpi::launch_prefix() + "demcal simulate " +
                        (config->empty() ? "" : *config + " ") + "-o " + opts->output + " --resume";
    const SimulationConfig c =
        config->empty()
            ? parse_simulation_config(embedded_quick_config(), "<embedded examples/quick.toml>")
            : load_simulation_config(*config);
    {
      // simulate does not fit, but a [fit] that `demcal run` would refuse is refused here too.
      FitCliOptions fit;
      ApplyFitSettings(c.fit, c.source, fit);
      static_cast<void>(BuildFitOptions(fit));
      static_cast<void>(InitialParameters(fit));
    }
    const int code = run_simulation(c, *opts);
    if (code != 0) throw CLI::RuntimeError(code);
  });
}

}  // namespace demcal::cli
