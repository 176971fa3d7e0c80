#include "step_phases.hpp"

#include <algorithm>
#include <limits>
#include <thread>

namespace demcal::dem::detail {

ForceKernelInput kernel_input(const Particles& p, const PeriodicCell& cell,
                              const NeighborList& list, std::uint32_t masked_from_pairs) {
  const Vec3& L = cell.lengths();
  const Vec3 rate = cell.strain_rates();
  return {p.x.data(),
          p.y.data(),
          p.z.data(),
          p.vx.data(),
          p.vy.data(),
          p.vz.data(),
          list.offsets().data(),
          list.neighbors().data(),
          list.firsts().data(),
          list.contact_distances().data(),
          L.x(),
          L.y(),
          L.z(),
          rate.x(),
          rate.y(),
          rate.z(),
          masked_from_pairs};
}

MotionArrays motion_arrays(Particles& p) {
  return {p.x.data(),  p.y.data(),  p.z.data(),  p.vx.data(), p.vy.data(),
          p.vz.data(), p.fx.data(), p.fy.data(), p.fz.data(), p.inv_mass.data()};
}

// ---- ForcePhases

std::pair<ForceTargets, ForceTargets> ForcePhases::targets(std::size_t t) const {
  const std::size_t n = p.size();
  const ForceTargets in_place{p.fx.data(),
                              p.fy.data(),
                              p.fz.data(),
                              nullptr,
                              nullptr,
                              nullptr,
                              static_cast<std::uint32_t>(n)};
  ForceTargets f = in_place;
  if (t + 1 < schedule.threads()) {  // not the last range: reactions beyond go to halo t
    double* h = halo.data() + 3 * n * t;
    f.hx = h;
    f.hy = h + n;
    f.hz = h + 2 * n;
    f.split = static_cast<std::uint32_t>(range(t).second);
  }
  return {f, in_place};
}

void ForcePhases::contacts(const ForceKernelInput& in, std::size_t t, Part part,
                           bool set_damping) const {
  const auto [lo, hi] = range(t);
  if (set_damping) {
    for (std::size_t i = lo; i < hi; ++i) {
      p.fx[i] = -damping * p.vx[i];
      p.fy[i] = -damping * p.vy[i];
      p.fz[i] = -damping * p.vz[i];
    }
  }
  // Every reaction in place for the last range and for the halo-free runs of the others (their
  // pairs without the partner test).
  const std::pair<ForceTargets, ForceTargets> both = targets(t);
  const ForceTargets& f = both.first;
  const ForceTargets& in_place = both.second;
  // The sums without the branch for all parts of a long range, or for none.
  ForceKernelInput whole = in;
  whole.masked_from_pairs = in.offsets[hi] - in.offsets[lo] >= in.masked_from_pairs
                                ? 0
                                : std::numeric_limits<std::uint32_t>::max();
  const auto& free_runs = schedule.halo_free_runs(t);  // none for the last range
  auto kernel = [&](std::size_t u, std::size_t v, const ForceTargets& to) {
    if (u < v) {
      add_contact_forces(whole, law, static_cast<std::uint32_t>(u), static_cast<std::uint32_t>(v),
                         to);
    }
  };
  auto add = [&](std::size_t a, std::size_t b) {
    for (const auto& [r0, r1] : free_runs) {
      if (r1 <= a) {
        continue;
      }
      if (r0 >= b) {
        break;
      }
      const std::size_t u = std::max(a, r0), v = std::min(b, r1);
      kernel(a, u, f);
      kernel(u, v, in_place);
      a = v;
    }
    kernel(a, b, f);
  };
  const auto [e0, e1] = schedule.early_range(t);
  if (part != Part::kRest) {
    add(e0, e1);
  }
  if (part != Part::kEarly) {
    add(lo, e0);
    add(e1, hi);
  }
}

void ForcePhases::halo_sums(std::size_t t, bool then_kick, bool zero) const {
  const auto [lo, hi] = range(t);
  const std::size_t n = p.size();
  // What the kick-drift writes of the particles that the earlier threads read: their lines are
  // asked for in the exclusive state before the stores.
  double* const written[] = {p.x.data(),  p.y.data(),  p.z.data(),
                             p.vx.data(), p.vy.data(), p.vz.data()};
  for (std::size_t s = 0; s < t; ++s) {
    double* hx = halo.data() + 3 * n * s;
    double* hy = hx + n;
    double* hz = hy + n;
    // Only the partners thread s wrote to, not the whole range: the rest are zero.
    const std::vector<std::uint32_t>& touched = schedule.halo_partners(s);
    const auto first = std::lower_bound(touched.begin(), touched.end(), lo);
    for (auto q = first; q != touched.end() && *q < hi; ++q) {
      const std::uint32_t i = *q;
      for (double* a : written) {
        prefetch_for_write(a + i);
      }
      p.fx[i] += hx[i];
      p.fy[i] += hy[i];
      p.fz[i] += hz[i];
      if (zero) {
        hx[i] = hy[i] = hz[i] = 0.0;
      }
    }
  }
  if (then_kick) {
    kick(motion_arrays(p), lo, hi, dt);
  }
}

void ForcePhases::clear_halo(std::size_t s) const {
  const std::size_t n = p.size();
  double* h = halo.data() + 3 * n * s;
  for (const std::uint32_t j : schedule.halo_partners(s)) {
    h[j] = h[n + j] = h[2 * n + j] = 0.0;
  }
}

void ForcePhases::clear_halos() const {
  for (std::size_t s = 0; s + 1 < schedule.threads(); ++s) {
    clear_halo(s);
  }
}

// ---- Waiting on the other threads

void wait_until(const Progress* progress, std::atomic<std::int64_t> Progress::*c, std::size_t from,
                std::size_t to, std::int64_t k, bool oversubscribed) {
  const int spin_limit = oversubscribed ? 0 : 2048;
  for (std::size_t u = from; u < to; ++u) {
    for (int spins = 0; (progress[u].*c).load(std::memory_order_acquire) < k; ++spins) {
      if (spins < spin_limit) {
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
        __builtin_ia32_pause();
#endif
      } else {
        std::this_thread::yield();
      }
    }
  }
}

// ---- ThreadStep

ThreadStep::ThreadStep(const Engine& e)
    : e_(e),
      phases_{e.p, e.schedule, e.law, e.halo, e.damping, e.dt},
      nt_(static_cast<std::size_t>(e.threads)),
      team_(e.threads > 1),
      oversubscribed_(e.threads > omp_get_num_procs()),
      progress_(team_ ? new Progress[nt_] : nullptr),
      moved_(2 * nt_) {}

StretchEnd ThreadStep::run(std::int64_t n, std::int64_t steps, const PeriodicCell& cell,
                           bool pending) {
  // Per stretch: a sort before it moves the particle arrays.
  a_ = motion_arrays(e_.p);
  s0_ = {e_.list.build_fractions(0).data(), e_.list.build_fractions(1).data(),
         e_.list.build_fractions(2).data(), e_.list.extra_skins().data()};
  n_ = n;
  steps_ = steps;
  pending_ = pending;
  start_ = cell;
  end_ = StretchEnd{0, false, 0.0, cell};
  for (std::size_t t = 0; team_ && t < nt_; ++t) {
    progress_[t].bounded.store(-1, std::memory_order_relaxed);
    progress_[t].drifted.store(-1, std::memory_order_relaxed);
    progress_[t].forced.store(-1, std::memory_order_relaxed);
  }
  on_threads(e_.threads, [this](std::size_t t) { thread_steps(t); });
  return end_;
}

void ThreadStep::drop_forces() const {
  if (team_) {
    phases_.clear_halos();
  }
}

void ThreadStep::thread_steps(std::size_t t) {
  Thread th{t, 0, start_, pending_};
  for (;; ++th.k) {
    halo_sums(th);
    kick_drift_boundary(th);
    kick_drift_rest(th);
    if (!team_ && decide_rebuild(th)) {
      return;
    }
    // A team computes the contact forces ahead of the decision, while the other threads finish
    // their kick-drift; if the step needs a new list, they are dropped.
    const ForceKernelInput in = kernel_input(e_.p, th.cell, e_.list, e_.masked_from_pairs);
    contacts_early(th, in);
    contacts_rest(th, in);
    if (team_ && decide_rebuild(th)) {
      return;
    }
    if (team_) {
      progress_[t].forced.store(th.k, std::memory_order_release);
    }
    if (th.k + 1 == n_) {
      last_kick(th);
      return;
    }
    th.finish = true;
  }
}

void ThreadStep::halo_sums(const Thread& th) const {
  if (!team_ || th.k == 0 || th.t == 0) {
    return;
  }
  // The earlier threads have written their buffers of step k - 1 and are done reading this
  // thread's positions and velocities of that step.
  wait_until(progress_.get(), &Progress::forced, 0, th.t, th.k - 1, oversubscribed_);
  phases_.halo_sums(th.t, false, false);
}

void ThreadStep::kick_drift(Thread& th, std::size_t from, std::size_t to) const {
  if (from < to) {
    th.moved = std::max(th.moved, detail::kick_drift(a_, from, to, e_.dt, th.stretch, th.lengths,
                                                     s0_, th.allowance, e_.damping, th.finish));
  }
}

void ThreadStep::kick_drift_boundary(Thread& th) const {
  const Vec3 stretch = th.cell.advance(e_.dt);
  const Vec3 L = th.cell.lengths();
  for (int d = 0; d < 3; ++d) {
    th.stretch[d] = stretch[d];
    th.lengths[d] = L[d];
  }
  th.allowance = e_.list.displacement_allowance(th.cell);
  th.moved = -std::numeric_limits<double>::infinity();
  for (const auto& [b0, b1] : e_.schedule.boundary_runs(th.t)) {
    kick_drift(th, b0, b1);
  }
  if (team_) {
    progress_[th.t].bounded.store(th.k, std::memory_order_release);
  }
}

void ThreadStep::kick_drift_rest(Thread& th) {
  std::size_t from = e_.schedule.range(th.t).first;
  for (const auto& [b0, b1] : e_.schedule.boundary_runs(th.t)) {
    kick_drift(th, from, b0);
    from = b1;
  }
  kick_drift(th, from, e_.schedule.range(th.t).second);
  moved_[2 * th.t + (th.k & 1)] = th.moved;
  if (team_) {
    progress_[th.t].drifted.store(th.k, std::memory_order_release);
  }
}

void ThreadStep::contacts_early(const Thread& th, const ForceKernelInput& in) const {
  phases_.contacts(in, th.t, ForcePhases::Part::kEarly);
}

void ThreadStep::contacts_rest(const Thread& th, const ForceKernelInput& in) const {
  if (team_) {
    wait_until(progress_.get(), &Progress::bounded, th.t + 1, nt_, th.k, oversubscribed_);
    // The later threads have summed this thread's halo of step k - 1 (before moving their
    // boundary runs): the owner zeroes it, so that its lines stay in the owner's cache.
    if (th.k > 0 && th.t + 1 < nt_) {
      phases_.clear_halo(th.t);
    }
  }
  phases_.contacts(in, th.t, ForcePhases::Part::kRest);
}

bool ThreadStep::decide_rebuild(const Thread& th) {
  if (team_) {
    wait_until(progress_.get(), &Progress::drifted, 0, nt_, th.k, oversubscribed_);
  }
  double m2 = -std::numeric_limits<double>::infinity();
  for (std::size_t u = 0; u < nt_; ++u) {
    m2 = std::max(m2, moved_[2 * u + (th.k & 1)]);
  }
  if (!sort_due(e_.sort_every, steps_ + th.k + 1) &&
      !NeighborList::needs_rebuild(th.allowance, m2)) {
    return false;
  }
  if (th.t == 0) {
    end_ = StretchEnd{th.k, true, m2, th.cell};
  }
  return true;
}

void ThreadStep::last_kick(const Thread& th) {
  if (team_) {
    wait_until(progress_.get(), &Progress::forced, 0, th.t, th.k, oversubscribed_);
  }
  phases_.halo_sums(th.t, true, true);
  if (th.t == 0) {
    end_ = StretchEnd{n_, false, 0.0, th.cell};
  }
}

}  // namespace demcal::dem::detail
