#include "demcal/dem/protocol.hpp"

#include "demcal/dem/contact_loop.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <utility>

namespace demcal::dem {

namespace {

bool fail(std::string* error, const std::string& msg) {
  if (error) {
    *error = msg;
  }
  return false;
}

Mat3 deviator_of(const Vec3& d) {
  Mat3 a = Mat3::Zero();
  a.diagonal() = d.array() - d.mean();
  return a;
}

}  // namespace

std::string snapshot_name(const std::string& prefix, double nu) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "_nu%.3f", nu);
  return prefix + buf;
}

double StrainStage::scale() const {
  switch (measure) {
    case RateMeasure::kVolumetric:
      return rate / std::abs(direction.sum());
    case RateMeasure::kDeviatoric:
      return rate / deviatoric_invariant_diagonal(direction);
    case RateMeasure::kScale:
      break;
  }
  return rate;
}

bool StrainStage::is_valid(std::string* error) const {
  const std::string where = "stage '" + label + "': ";
  if (!direction.allFinite() || direction.isZero()) {
    return fail(error, where + "direction must be finite and not zero");
  }
  if (!(std::isfinite(rate) && rate > 0.0)) {
    return fail(error, where + "rate must be finite and > 0 (the sign comes from the direction)");
  }
  if (measure == RateMeasure::kVolumetric && std::abs(direction.sum()) < 1e-12) {
    return fail(error, where +
                           "a volumetric rate needs a direction that changes the volume; use a "
                           "deviatoric rate for volume-conserving directions");
  }
  if (measure == RateMeasure::kDeviatoric && deviatoric_invariant_diagonal(direction) < 1e-12) {
    return fail(error, where + "a deviatoric rate needs a direction with a deviatoric part");
  }
  if (!(std::isfinite(target) && target > 0.0)) {
    return fail(error, where + "target must be finite and > 0");
  }
  if (stop == StopKind::kVolumeFraction && !(target < 1.0)) {
    return fail(error, where + "target volume fraction must be in (0, 1)");
  }
  if (stop == StopKind::kVolumeFraction && std::abs(direction.sum()) < 1e-12) {
    return fail(error, where + "a volume-conserving direction cannot reach a volume fraction");
  }
  if (!snapshot_at_nu.empty() && snapshot_prefix.empty()) {
    return fail(error, where + "snapshot_at_nu needs a snapshot_prefix");
  }
  return true;
}

bool RelaxStage::is_valid(std::string* error) const {
  if (!(std::isfinite(tolerance) && tolerance > 0.0)) {
    return fail(error, "relax: tolerance must be finite and > 0");
  }
  if (max_steps < 1) {
    return fail(error, "relax: max_steps must be >= 1");
  }
  if (check_every < 1) {
    return fail(error, "relax: check_every must be >= 1");
  }
  return true;
}

bool SamplingOptions::is_valid(std::string* error) const {
  if (every_steps < 1) {
    return fail(error, "sampling.every_steps must be >= 1");
  }
  if (!(std::isfinite(every_strain) && every_strain >= 0.0)) {
    return fail(error, "sampling.every_strain must be finite and >= 0 (0: use every_steps)");
  }
  if (!(std::isfinite(max_overlap) && max_overlap > 0.0)) {
    return fail(error, "max_overlap must be finite and > 0 (a fraction of the mean radius)");
  }
  if (!(std::isfinite(max_kinetic_energy) && max_kinetic_energy > 0.0)) {
    return fail(error, "max_kinetic_energy must be finite and > 0 (a multiple of N 1/2 k <r>^2)");
  }
  if (checkpoint_every_samples < 0) {
    return fail(error, "sampling.checkpoint_every_samples must be >= 0 (0: no checkpoints)");
  }
  return true;
}

std::string stage_label(const Stage& s) {
  return std::visit(
      [](const auto& st) -> std::string {
        using T = std::decay_t<decltype(st)>;
        if constexpr (std::is_same_v<T, SnapshotStage>) {
          return "snapshot " + st.name;
        } else {
          return st.label;
        }
      },
      s);
}

double deviatoric_sign(const Mat3& a, const Vec3& d) {
  const Mat3 dd = deviator_of(d);
  if (dd.norm() < 1e-12) {
    return 1.0;
  }
  const Mat3 da = a - Mat3::Identity() * (a.trace() / 3.0);
  return (da.cwiseProduct(dd).sum() >= 0.0) ? 1.0 : -1.0;
}

namespace {

// A strain stage's stop test and snapshot marks as functions of the box lengths and the steps
// into the stage: the box moves independently of the particles, so run_test() and
// strain_stage_path() apply exactly this test to the same sequence of lengths.
class StageGoal {
 public:
  StageGoal(const StrainStage& s, const Vec3& start_lengths, double solid_volume)
      : s_(s),
        start_(start_lengths),
        solid_(solid_volume),
        compress_(s.direction.sum() > 0.0),
        nu0_(solid_volume / start_lengths.prod()),
        marks_(s.snapshot_at_nu) {
    // Sorted in the order the stage crosses them.
    std::sort(marks_.begin(), marks_.end());
    if (!compress_) {
      std::reverse(marks_.begin(), marks_.end());
    }
  }

  // Throws when a volume-fraction target lies behind the start; `where` names the stage.
  void check_start(const std::string& where) const {
    if (s_.stop == StopKind::kVolumeFraction &&
        (compress_ ? nu0_ >= s_.target : nu0_ <= s_.target)) {
      std::ostringstream os;
      os << where << ": starts at nu = " << nu0_ << ", which is already "
         << (compress_ ? "at or above" : "at or below") << " its target " << s_.target << " for a "
         << (compress_ ? "compression" : "decompression");
      throw std::runtime_error(os.str());
    }
  }

  [[nodiscard]] double nu(const Vec3& L) const { return solid_ / L.prod(); }

  [[nodiscard]] double accumulated_dev(const Vec3& L) const {
    const Vec3 e(std::log(L.x() / start_.x()), std::log(L.y() / start_.y()),
                 std::log(L.z() / start_.z()));
    return deviatoric_invariant_diagonal(e);
  }

  // Fraction of the stage done after k steps with lengths L.
  [[nodiscard]] double progress(const Vec3& L, std::int64_t k, double lambda, double dt) const {
    switch (s_.stop) {
      case StopKind::kVolumeFraction:
        return std::log(nu(L) / nu0_) / std::log(s_.target / nu0_);
      case StopKind::kDeviatoricStrain:
        return accumulated_dev(L) / s_.target;
      case StopKind::kStrain:
        return lambda * static_cast<double>(k) * dt / s_.target;
    }
    return 1.0;
  }

  [[nodiscard]] bool reached(const Vec3& L, std::int64_t k, double lambda, double dt) const {
    switch (s_.stop) {
      case StopKind::kVolumeFraction:
        return compress_ ? nu(L) >= s_.target : nu(L) <= s_.target;
      case StopKind::kDeviatoricStrain:
        return accumulated_dev(L) >= s_.target;
      case StopKind::kStrain:
        return lambda * static_cast<double>(k) * dt >= s_.target;
    }
    return true;
  }

  // Whether the box at L has crossed mark `taken` (the next one not yet taken).
  [[nodiscard]] bool crossed(const Vec3& L, std::size_t taken) const {
    return taken < marks_.size() && (compress_ ? nu(L) >= marks_[taken] : nu(L) <= marks_[taken]);
  }
  [[nodiscard]] const std::vector<double>& marks() const { return marks_; }

  // The stage must end: a generous cap on its steps from the analytic strain it needs.
  [[nodiscard]] std::int64_t cap(double lambda, double dt) const {
    const double needed = s_.stop == StopKind::kVolumeFraction
                              ? std::abs(std::log(s_.target / nu0_)) / std::abs(s_.direction.sum())
                          : s_.stop == StopKind::kDeviatoricStrain
                              ? s_.target / deviatoric_invariant_diagonal(s_.direction)
                              : s_.target;
    // At most 2^62 steps (no run gets there): a tiny rate must not overflow the conversion.
    double steps = 2.0 * needed / (lambda * dt);
    if (!(steps < 0x1p62)) {
      steps = 0x1p62;
    }
    return static_cast<std::int64_t>(steps) + 10;
  }

  [[noreturn]] void fail_cap(const std::string& where, std::int64_t k, double lambda,
                             double dt) const {
    std::ostringstream os;
    os << where << ": did not reach its target " << s_.target << " in " << k
       << " steps (expected about " << cap(lambda, dt) / 2 << ")";
    throw std::runtime_error(os.str());
  }

 private:
  const StrainStage& s_;
  Vec3 start_;
  double solid_;
  bool compress_;
  double nu0_;
  std::vector<double> marks_;
};

}  // namespace

std::int64_t strain_sample_every(const SamplingOptions& sampling, double lambda, double dt) {
  if (sampling.every_strain > 0.0) {
    return std::max<std::int64_t>(
        1, static_cast<std::int64_t>(std::llround(sampling.every_strain / (lambda * dt))));
  }
  return sampling.every_steps;
}

StrainStagePath strain_stage_path(const StrainStage& s, const Vec3& start_lengths,
                                  double solid_volume, double dt) {
  const std::string where = "stage '" + s.label + "'";
  std::string error;
  if (!s.is_valid(&error)) {
    throw std::runtime_error(where + ": " + error);
  }
  const StageGoal goal(s, start_lengths, solid_volume);
  goal.check_start(where);
  const double lambda = s.scale();
  PeriodicCell cell(start_lengths);
  cell.set_strain_rates(-lambda * s.direction);
  StrainStagePath path;
  const std::int64_t cap = goal.cap(lambda, dt);
  for (std::int64_t k = 1;; ++k) {
    cell.advance(dt);
    while (goal.crossed(cell.lengths(), path.snapshot_steps.size())) {
      path.snapshot_names.push_back(
          snapshot_name(s.snapshot_prefix, goal.marks()[path.snapshot_steps.size()]));
      path.snapshot_steps.push_back(k);
    }
    if (goal.reached(cell.lengths(), k, lambda, dt)) {
      path.steps = k;
      path.end_lengths = cell.lengths();
      return path;
    }
    if (k > cap) {
      goal.fail_cap(where, k, lambda, dt);
    }
  }
}

Sample make_sample(const System& sys, const TestPlan& plan, std::size_t stage, double lambda) {
  Sample s;
  s.m = measure(sys);
  s.stage = stage;
  s.strain_rate = lambda;
  const double dev = deviatoric_invariant_diagonal(plan.direction);
  const double vol = std::abs(plan.direction.sum());
  // The inertial number uses the dominant strain rate of the stage: lambda times the larger of
  // the volumetric and deviatoric magnitudes of the direction.
  const double rate = lambda * std::max(dev, vol);
  s.inertial_number =
      lambda > 0.0 ? inertial_number(rate, sys.r_mean(), sys.material().density, s.m.pressure)
                   : 0.0;
  s.kinetic_ratio = kinetic_ratio(s.m);
  const Vec3 dir = plan.direction.isZero() ? modes::iso() : plan.direction;
  s.s_signed = deviatoric_sign(s.m.stress.total(), dir) * s.m.stress_ratio;
  s.fabric_signed = deviatoric_sign(s.m.fabric, dir) * s.m.fabric_ratio;
  return s;
}

namespace {

class Runner {
 public:
  Runner(const TestPlan& plan, System& sys, const SamplingOptions& sampling, TestObserver& obs)
      : plan_(plan), sys_(sys), sampling_(sampling), obs_(obs) {
    solid_volume_ = solid_volume(sys.particles());
  }

  bool run(Cursor c) {
    for (; c.stage < plan_.stages.size(); ++c.stage) {
      if (!c.started) {
        // Strains of a test are measured from its start state.
        if (c.stage == 0) {
          sys_.mutable_cell().set_reference_to_current();
        }
        c.started = true;
        c.stage_start_step = sys_.steps();
        c.stage_start_lengths = sys_.cell().lengths();
        c.snapshots_taken = 0;
        if (c.stage == 0) {
          sample(c, 0.0);
        }
      }
      const Stage& st = plan_.stages[c.stage];
      bool done = true;
      if (const auto* s = std::get_if<StrainStage>(&st)) {
        done = strain(*s, c);
      } else if (const auto* r = std::get_if<RelaxStage>(&st)) {
        done = relax(*r, c);
      } else {
        obs_.on_snapshot(std::get<SnapshotStage>(st).name, sys_);
      }
      if (!done) {
        return false;
      }
      if (!std::holds_alternative<SnapshotStage>(st)) {
        obs_.on_stage_end(c.stage, sys_);
      }
      c.started = false;
    }
    sys_.mutable_cell().set_strain_rates(Vec3::Zero());
    return true;
  }

 private:
  std::string where(const Cursor& c) const {
    return "test '" + plan_.name + "', stage " + std::to_string(c.stage + 1) + " '" +
           stage_label(plan_.stages[c.stage]) + "'";
  }

  // Stops the test when the state is no longer physical, naming where and the likely cause.
  void check_state(const Cursor& c, const Measurements& m, double lambda) const {
    const Particles& p = sys_.particles();
    const ContactTimeStep lim =
        contact_time_step(sys_.material(), sys_.contact_model(), sys_.r_min(), sys_.r_max());
    const double tc = lim.contact_time;
    for (std::size_t i = 0; i < p.size(); ++i) {
      const double all =
          p.x[i] + p.y[i] + p.z[i] + p.vx[i] + p.vy[i] + p.vz[i] + p.fx[i] + p.fy[i] + p.fz[i];
      if (!std::isfinite(all)) {
        std::ostringstream os;
        os << where(c) << ", step " << sys_.steps() << ": particle " << i
           << " has a non-finite position, velocity or force; likely cause: a time step above the "
              "stability limit or an exploding contact (dt / t_c = "
           << sys_.dt() / tc << ")";
        throw NumericalFailure(os.str());
      }
    }
    const double energy_scale = static_cast<double>(p.size()) * 0.5 * sys_.material().stiffness *
                                sys_.r_mean() * sys_.r_mean();
    if (m.kinetic_energy > sampling_.max_kinetic_energy * energy_scale) {
      std::size_t fastest = 0;
      double v2 = -1.0;
      for (std::size_t i = 0; i < p.size(); ++i) {
        const double s = p.vx[i] * p.vx[i] + p.vy[i] * p.vy[i] + p.vz[i] * p.vz[i];
        if (s > v2) {
          v2 = s;
          fastest = i;
        }
      }
      std::ostringstream os;
      os << where(c) << ", step " << sys_.steps() << ": kinetic energy " << m.kinetic_energy
         << " = " << m.kinetic_energy / energy_scale << " N 1/2 k <r>^2 exceeds the limit "
         << sampling_.max_kinetic_energy << " N 1/2 k <r>^2; fastest particle " << fastest
         << " at |v| = " << std::sqrt(v2) << " = " << std::sqrt(v2) * tc / sys_.r_mean()
         << " <r>/t_c (nu = " << m.nu << ", max overlap " << m.max_overlap
         << " <r>); likely cause: an unstable time step (dt / t_c = " << sys_.dt() / tc
         << ", dt over the explicit-damping limit = " << sys_.dt() / lim.damping_limit
         << "; many contacts per particle lower the stability limit below that of one pair) or a "
            "strain rate too high (rate * t_c = "
         << lambda * tc << ")";
      throw NumericalFailure(os.str());
    }
    if (m.max_overlap > sampling_.max_overlap) {
      std::uint32_t pi = 0, pj = 0;
      double worst = -1.0;
      for_each_contact(p, sys_.cell(), sys_.neighbor_list(), [&](const Contact& ct) {
        if (ct.overlap > worst) {
          worst = ct.overlap;
          pi = ct.i;
          pj = ct.j;
        }
      });
      std::ostringstream os;
      os << where(c) << ", step " << sys_.steps() << ": overlap " << m.max_overlap
         << " <r> between particles " << pi << " and " << pj << " exceeds the limit "
         << sampling_.max_overlap << " <r> (nu = " << m.nu << ", p* = " << m.p_star
         << "); likely cause: a strain rate too high for the stiffness (rate * t_c = "
         << lambda * tc << "), a compression far beyond the elastic range of k, or a time step "
         << "too large";
      throw NumericalFailure(os.str());
    }
  }

  void sample(const Cursor& c, double lambda) {
    const Sample s = make_sample(sys_, plan_, c.stage, lambda);
    check_state(c, s.m, lambda);
    obs_.on_sample(s);
    last_ = s.m;
  }

  // Regular sample point k (steps into the stage): sample, maybe checkpoint, maybe stop.
  bool regular_sample(const Cursor& c, std::int64_t k, std::int64_t every, double lambda,
                      double fraction) {
    sample(c, lambda);
    Progress p;
    p.stage = c.stage;
    p.label = stage_label(plan_.stages[c.stage]);
    p.fraction = std::clamp(fraction, 0.0, 1.0);
    p.m = last_;
    obs_.on_progress(p);
    const std::int64_t ck = sampling_.checkpoint_every_samples;
    const bool stop = obs_.should_stop();
    if (stop || (ck > 0 && (k / every) % ck == 0)) {
      obs_.on_checkpoint(sys_, c);
    }
    return !stop;
  }

  bool strain(const StrainStage& s, Cursor& c) {
    std::string error;
    if (!s.is_valid(&error)) {
      throw std::runtime_error(where(c) + ": " + error);
    }
    const double lambda = s.scale();
    const double dt = sys_.dt();
    const StageGoal goal(s, c.stage_start_lengths, solid_volume_);
    goal.check_start(where(c));
    const std::int64_t every = strain_sample_every(sampling_, lambda, dt);
    sys_.mutable_cell().set_strain_rates(-lambda * s.direction);
    const std::int64_t cap = goal.cap(lambda, dt);
    for (;;) {
      // The steps up to the next one after which the loop has something to do, in one run()
      // (fewer passes over the particles per step than step() by step()). The lengths of the cell
      // depend on the steps alone, so a copy advanced as the system's cell will be finds that step
      // (as strain_stage_path() predicts the whole stage).
      PeriodicCell ahead = sys_.cell();
      const std::int64_t k0 = sys_.steps() - c.stage_start_step;
      std::int64_t m = 0;
      for (;;) {
        ahead.advance(dt);
        const std::int64_t k = k0 + ++m;
        if (goal.crossed(ahead.lengths(), c.snapshots_taken) ||
            goal.reached(ahead.lengths(), k, lambda, dt) || k > cap || k % every == 0) {
          break;
        }
      }
      sys_.run(m);
      const std::int64_t k = sys_.steps() - c.stage_start_step;
      const Vec3 L = sys_.cell().lengths();
      while (goal.crossed(L, c.snapshots_taken)) {
        obs_.on_snapshot(snapshot_name(s.snapshot_prefix, goal.marks()[c.snapshots_taken]), sys_);
        ++c.snapshots_taken;
      }
      if (goal.reached(L, k, lambda, dt)) {
        sample(c, lambda);
        return true;
      }
      if (k > cap) {
        goal.fail_cap(where(c), k, lambda, dt);
      }
      if (k % every == 0 && !regular_sample(c, k, every, lambda, goal.progress(L, k, lambda, dt))) {
        return false;
      }
    }
  }

  bool relax(const RelaxStage& r, Cursor& c) {
    std::string error;
    if (!r.is_valid(&error)) {
      throw std::runtime_error(where(c) + ": " + error);
    }
    sys_.mutable_cell().set_strain_rates(Vec3::Zero());
    const double floor = static_cast<double>(sys_.particles().size()) * 0.5 *
                         sys_.material().stiffness * std::pow(1e-4 * sys_.r_mean(), 2);
    const std::int64_t every = sampling_.every_steps;
    for (;;) {
      // The steps up to the next check, sample or max_steps, in one run().
      const std::int64_t k0 = sys_.steps() - c.stage_start_step;
      sys_.run(std::min({r.check_every - k0 % r.check_every, every - k0 % every,
                         std::max<std::int64_t>(1, r.max_steps - k0)}));
      const std::int64_t k = sys_.steps() - c.stage_start_step;
      if (k % r.check_every == 0 || k >= r.max_steps) {
        const Measurements m = measure(sys_);
        const double ek = m.total_kinetic_energy();
        const double el = std::max(m.elastic_energy, floor);
        const bool calm = ek < r.tolerance * el;
        if (calm || k >= r.max_steps) {
          if (!calm) {
            std::ostringstream os;
            os << where(c) << ": E_kin / E_el = " << ek / el << " still above the tolerance "
               << r.tolerance << " after max_steps = " << r.max_steps;
            obs_.on_warning(os.str());
          }
          sample(c, 0.0);
          return true;
        }
      }
      if (k % every == 0 &&
          !regular_sample(c, k, every, 0.0,
                          static_cast<double>(k) / static_cast<double>(r.max_steps))) {
        return false;
      }
    }
  }

  const TestPlan& plan_;
  System& sys_;
  const SamplingOptions& sampling_;
  TestObserver& obs_;
  double solid_volume_ = 0.0;
  Measurements last_;
};

}  // namespace

bool run_test(const TestPlan& plan, System& sys, const SamplingOptions& sampling,
              TestObserver& observer, Cursor cursor) {
  std::string error;
  if (!sampling.is_valid(&error)) {
    throw std::invalid_argument(error);
  }
  Runner runner(plan, sys, sampling, observer);
  return runner.run(std::move(cursor));
}

}  // namespace demcal::dem
