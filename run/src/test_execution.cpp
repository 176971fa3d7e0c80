#include "demcal/run/test_execution.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <sstream>

#include "demcal/dem/generate.hpp"
#include "demcal/records/schema.hpp"
#include "demcal/run/mpi_world.hpp"
#include "demcal/run/record_convert.hpp"
#include "demcal/run/stop_signal.hpp"

namespace demcal::run {

namespace {

using Clock = std::chrono::steady_clock;

// Largest strain rate of a plan's stages: lambda times the larger of the volumetric and
// deviatoric magnitude of the direction.
double max_rate(const dem::TestPlan& plan) {
  double r = 0.0;
  for (const dem::Stage& st : plan.stages) {
    if (const auto* s = std::get_if<dem::StrainStage>(&st)) {
      r = std::max(r, s->scale() * std::max(std::abs(s->direction.sum()),
                                            dem::deviatoric_invariant_diagonal(s->direction)));
    }
  }
  return r;
}

// Stretches of consecutive samples that break a quasi-static threshold, as warnings.
std::vector<std::string> quasi_static_warnings(const records::TestRecord& rec,
                                               const QuasiStaticThresholds& q) {
  using C = records::Column;
  std::vector<std::string> out;
  const auto& t = rec.series;
  if (t.rows() == 0) {
    return out;
  }
  const auto& nu = t.at(C::kNu).values;
  const auto& ed = t.at(C::kEpsDev).values;
  const auto& ps = t.at(C::kPStar).values;
  const auto& rate = t.at(C::kStrainRate).values;
  const auto& stage = t.at(C::kStage).values;
  auto scan = [&](records::Column column, double limit, const char* what) {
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
      while (e + 1 < v.size() && bad(e + 1)) {
        worst = std::max(worst, v[++e]);
      }
      std::ostringstream os;
      os << "test '" << rec.name << "': " << what << " above " << limit << " (max " << worst
         << ") for nu " << nu[k] << " to " << nu[e] << ", eps_dev " << ed[k] << " to " << ed[e]
         << " in stage " << stage[k] + 1 << ", samples " << k << "-" << e
         << "; lower the strain rate for quasi-static results";
      out.push_back(os.str());
      k = e + 1;
    }
  };
  scan(C::kInertialNumber, q.max_inertial_number, "inertial number");
  scan(C::kKineticRatio, q.max_kinetic_ratio, "E_kin/E_el");
  return out;
}

class TestRun : public dem::TestObserver {
 public:
  // `frictional` (the run's SystemOptions::frictional()): the record holds the frictional
  // columns after the standard ones; a frictionless record stays as it was.
  TestRun(const dem::TestPlan& plan, CheckpointSink& store, Printer& printer,
          double progress_seconds, bool frictional)
      : plan_(plan),
        store_(store),
        printer_(printer),
        every_(progress_seconds),
        frictional_(frictional),
        rec_(empty_record(plan, frictional)) {}
  // Continue an interrupted test: its record so far, without the checkpoint snapshot.
  void resume_from(records::TestRecord partial) {
    rec_ = std::move(partial);
    const std::string ck = plan_.name + ".checkpoint";
    std::erase_if(rec_.snapshots, [&](const records::Snapshot& s) { return s.name == ck; });
    for (auto it = rec_.numbers.begin(); it != rec_.numbers.end();) {
      it = it->first.rfind("cursor.", 0) == 0 ? rec_.numbers.erase(it) : std::next(it);
    }
  }

  void on_sample(const dem::Sample& s) override {
    rec_.series.append_row(standard_row(s, frictional_));
    last_ = s;
  }
  void on_snapshot(const std::string& name, const dem::System& sys) override {
    rec_.snapshots.push_back(to_snapshot(name, sys));
  }
  void on_stage_end(std::size_t stage, const dem::System& sys) override {
    // A snapshot stage right after this one stores the same state under its own name.
    if (stage + 1 < plan_.stages.size() &&
        std::holds_alternative<dem::SnapshotStage>(plan_.stages[stage + 1])) {
      return;
    }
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
    if (std::chrono::duration<double>(now - last_print_).count() < every_) {
      return;
    }
    const double in_stage = std::chrono::duration<double>(now - stage_begin_).count();
    const double eta = p.fraction > 0.0 ? in_stage * (1.0 - p.fraction) / p.fraction : -1.0;
    const double ps = in_stage > 0 ? static_cast<double>(p.m.step - stage_steps_) *
                                         static_cast<double>(n_) / in_stage
                                   : 0.0;
    if (ps <= 0.0) {
      return;  // the first report of a stage has no rate yet
    }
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
  bool should_stop() override { return stop_requested(); }

  records::TestRecord& record() { return rec_; }
  std::vector<std::string>& warnings() { return warnings_; }
  void set_particles(std::size_t n) { n_ = n; }

 private:
  const dem::TestPlan& plan_;
  CheckpointSink& store_;
  Printer& printer_;
  double every_;
  bool frictional_;
  records::TestRecord rec_;
  dem::Sample last_;
  std::vector<std::string> warnings_;
  std::size_t stage_ = static_cast<std::size_t>(-1);
  Clock::time_point stage_begin_ = Clock::now(), last_print_{};
  std::int64_t stage_steps_ = 0;
  std::size_t n_ = 0;
};

// " on rank R (HOST)" under MPI, for the progress lines of a test; "" otherwise.
std::string where() {
  if (mpi::size() <= 1) {
    return "";
  }
  return " on rank " + std::to_string(mpi::rank()) + " (" + host_name() + ")";
}

// The system a test starts from, its line printed once it is there: the checkpoint of an
// interrupted test (its cursor into `cursor`, its record so far handed to `obs`), else the random
// gas of the plan's seed, else the start snapshot of the job. Throws for a missing checkpoint or
// start state.
dem::System start_system(const dem::TestPlan& plan, const TestJob& job,
                         const SimulationConfig& config, TestRun& obs, Printer& printer,
                         dem::Cursor& cursor) {
  if (job.partial) {
    const records::Snapshot* ck = nullptr;
    for (const auto& s : job.partial->snapshots) {
      if (s.name == plan.name + ".checkpoint") {
        ck = &s;
      }
    }
    if (!ck) {
      throw std::runtime_error("interrupted test '" + plan.name + "' has no checkpoint");
    }
    dem::System sys = from_snapshot(*ck, config.system);
    cursor = load_cursor(job.partial->numbers, plan.name);
    obs.resume_from(*job.partial);
    printer.line("[" + plan.name + "] resuming at step " + std::to_string(sys.steps()) + where());
    return sys;
  }
  const std::string started =
      "[" + plan.name + "] start" +
      (plan.start.empty() ? " from the random gas" : " from " + plan.start) + where();
  if (plan.start.empty()) {
    dem::GasOptions gas_options = config.gas;
    gas_options.seed = plan.seed;
    dem::Gas gas = dem::random_gas(gas_options);
    dem::System sys(std::move(gas.particles), gas.cell, config.system);
    printer.line(started);
    return sys;
  }
  if (!job.start) {
    throw std::runtime_error("the start state '" + plan.start + "' of test '" + plan.name +
                             "' is missing");
  }
  dem::System sys = from_snapshot(*job.start, config.system);
  printer.line(started);
  return sys;
}

// Completes the record of a finished test: the end snapshot, the dimensionless groups (at the
// last pressure and the largest strain rate), seed, steps, wall time and throughput, and the
// quasi-static warnings (printed, and kept in the record's "warnings").
void complete_record(const dem::TestPlan& plan, const dem::System& sys,
                     const SimulationConfig& config, const Outcome& out, TestRun& obs) {
  records::TestRecord& rec = obs.record();
  rec.complete = true;
  rec.snapshots.push_back(to_snapshot(plan.name + ".end", sys));
  const double pressure =
      rec.series.rows() ? rec.series.at(records::Column::kP).values.back() : 0.0;
  const dem::DimensionlessGroups g =
      dem::dimensionless_groups(config.system.material, config.system.contact, sys.r_min(),
                                sys.r_mean(), sys.r_max(), sys.dt(), max_rate(plan), pressure);
  auto& n = rec.numbers;
  store_groups(g, n);
  n["seed"] = static_cast<double>(plan.seed);  // the replica's gas (exact below 2^53)
  n["max_strain_rate"] = max_rate(plan);
  n["steps"] = static_cast<double>(sys.steps());
  n["wall_time_s"] = out.wall;
  n["particle_steps_per_s"] =
      out.wall > 0
          ? static_cast<double>(out.steps) * static_cast<double>(sys.particles().size()) / out.wall
          : 0.0;
  for (const std::string& w : quasi_static_warnings(rec, config.quasi_static)) {
    obs.on_warning(w);
  }
  if (!obs.warnings().empty()) {
    rec.strings["warnings"] = join_lines(obs.warnings());
  }
}

}  // namespace

Outcome execute_test(const dem::TestPlan& plan, const TestJob& job, CheckpointSink& sink,
                     Printer& printer, const SimulationConfig& config, double progress_seconds) {
  TestRun obs(plan, sink, printer, progress_seconds, config.system.frictional());
  Outcome out;
  const auto t0 = Clock::now();
  try {
    dem::Cursor cursor;
    dem::System sys = start_system(plan, job, config, obs, printer, cursor);
    obs.set_particles(sys.particles().size());
    const std::int64_t step0 = sys.steps();
    if (!dem::run_test(plan, sys, config.sampling, obs, cursor)) {
      out.interrupted = true;
      printer.line("[" + plan.name + "] interrupted at step " + std::to_string(sys.steps()) +
                   "; checkpoint written");
      return out;
    }
    out.wall = std::chrono::duration<double>(Clock::now() - t0).count();
    out.steps = sys.steps() - step0;
    complete_record(plan, sys, config, out, obs);
    records::TestRecord& rec = obs.record();
    char buf[200];
    std::snprintf(buf, sizeof buf,
                  "[%s] done: %lld steps in %s (%.2e particle-steps/s), %zu samples",
                  plan.name.c_str(), static_cast<long long>(out.steps), hms(out.wall).c_str(),
                  rec.numbers["particle_steps_per_s"], rec.series.rows());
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
          for (double v : s->snapshot_at_nu) {
            start_nu[dem::snapshot_name(s->snapshot_prefix, v)] = v;
          }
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

}  // namespace demcal::run
