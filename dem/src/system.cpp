#include "demcal/dem/system.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <memory>
#include <numeric>
#include <sstream>
#include <stdexcept>
#include <thread>
#include <utility>

#include <omp.h>

#include "huge_pages.hpp"
#include "kernels.hpp"

namespace demcal::dem {

bool SystemOptions::IsValid(std::string* error) const {
  if (!material.IsValid(error)) return false;
  if (!(std::isfinite(dt) && dt >= 0.0)) {
    if (error) *error = "dt must be finite and >= 0 (0 selects t_c/50 of the smallest pair)";
    return false;
  }
  if (threads < 1 || threads > 1024) {
    if (error) *error = "threads must be in [1, 1024]";
    return false;
  }
  if (sort_every < 0) {
    if (error) *error = "sort_every must be >= 0 (0: never sort)";
    return false;
  }
  if (!(std::isfinite(skin_growth) && skin_growth >= 0.0 && skin_growth <= 100.0)) {
    if (error) {
      std::ostringstream os;
      os << "skin_growth = " << skin_growth << ": expected a value in [0, 100] (0: one skin)";
      *error = os.str();
    }
    return false;
  }
  if (!(std::isfinite(skin_fraction) && skin_fraction > 0.0 && skin_fraction <= 2.0)) {
    if (error) {
      std::ostringstream os;
      os << "skin_fraction = " << skin_fraction << ": expected a value in (0, 2]";
      *error = os.str();
    }
    return false;
  }
  return true;
}

System::System(Particles particles, PeriodicCell cell, const SystemOptions& options)
    : System(std::move(particles), std::move(cell), options, true) {}

System System::restore(Particles particles, PeriodicCell cell, const SystemOptions& options,
                       double time, std::int64_t steps) {
  System s(std::move(particles), std::move(cell), options, false);
  s.set_time(time, steps);
  return s;
}

System::System(Particles particles, PeriodicCell cell, const SystemOptions& options, bool forces)
    : particles_(std::move(particles)),
      cell_(std::move(cell)),
      options_(options),
      law_(options.material) {
  std::string error;
  if (!options_.IsValid(&error)) throw std::invalid_argument(error);
  if (!cell_.IsValid(&error)) throw std::invalid_argument(error);
  if (particles_.size() == 0) throw std::invalid_argument("system: no particles");
  const auto& r = particles_.radius;
  const auto [lo, hi] = std::minmax_element(r.begin(), r.end());
  r_min_ = *lo;
  r_max_ = *hi;
  // Summed in sorted order so that the mean (and everything scaled by it, e.g. p*) does not
  // depend on the particle order, which spatial sorting changes.
  std::vector<double> sorted(r.begin(), r.end());
  std::sort(sorted.begin(), sorted.end());
  r_mean_ = std::accumulate(sorted.begin(), sorted.end(), 0.0) / static_cast<double>(r.size());
  if (!(r_min_ > 0.0)) throw std::invalid_argument("system: every radius must be > 0");

  dt_ = options_.dt > 0.0 ? options_.dt : time_step_limits(options_.material, r_min_).default_dt;
  if (!check_time_step(options_.material, r_min_, dt_, &error)) throw std::invalid_argument(error);

  neighbors_.set_skin(options_.skin_fraction * r_mean_);
  neighbors_.set_skin_growth(options_.skin_growth);
  for (std::size_t i = 0; i < particles_.size(); ++i) {
    particles_.x[i] = cell_.wrap(particles_.x[i], 0);
    particles_.y[i] = cell_.wrap(particles_.y[i], 1);
    particles_.z[i] = cell_.wrap(particles_.z[i], 2);
  }
  build_list();
  use_huge_pages();
  if (forces) compute_forces(false);
}

void System::use_huge_pages() {
  for (const auto* a : std::as_const(particles_).arrays()) detail::advise_huge_pages(*a);
}

void System::build_list() {
  neighbors_.build(particles_, cell_, options_.threads, schedule_.bounds());
  schedule_.build(neighbors_, static_cast<std::size_t>(options_.threads));
}

void System::refresh() {
  build_list();
  compute_forces(false);
}

namespace {

detail::ForceKernelInput kernel_input(const Particles& p, const PeriodicCell& cell,
                                      const NeighborList& nl, const SystemOptions& o) {
  const Vec3 L = cell.lengths();
  const Vec3 rate = cell.strain_rates();
  return {p.x.data(),
          p.y.data(),
          p.z.data(),
          p.vx.data(),
          p.vy.data(),
          p.vz.data(),
          nl.offsets().data(),
          nl.neighbors().data(),
          nl.firsts().data(),
          nl.contact_distances().data(),
          L.x(),
          L.y(),
          L.z(),
          rate.x(),
          rate.y(),
          rate.z(),
          o.masked_sums_from_pairs};
}

detail::MotionArrays motion_arrays(Particles& p) {
  return {p.x.data(),  p.y.data(),  p.z.data(),  p.vx.data(), p.vy.data(),
          p.vz.data(), p.fx.data(), p.fy.data(), p.fz.data(), p.inv_mass.data()};
}

// The two parts of the forces on thread t's index range (t < T; the one range of a serial
// engine), shared by compute_forces() and run(). Thread t owns the particles of index range t, for
// every array: it writes their damping forces (outside a step; in a step kick_drift() of the same
// range has), adds the contacts of its pairs (i in its range) in place, and puts the reactions on
// partners j beyond its range (j > i, so only in later ranges) into its halo buffer. Once the
// earlier threads are done, each thread adds the halo buffers of the earlier threads to its own
// particles in the order 0, 1, ... and may kick them; the buffers read are zeroed, by the reader
// (halo_sums() with zero) or, inside run(), by their owner before it writes them again. The ranges
// are the list's thread ranges, balanced by their work and a function of the list alone, so for a
// given list the forces depend only on the thread count, and only the particles near a range
// boundary move between the threads' caches. The earlier threads read the positions and velocities
// of these partners in their contact loops; before the kick-drift writes them, their lines are
// requested for writing at once (docs/benchmarks.md, "Velocity lines of the halo partners",
// "Position lines of the halo partners"): the kick of the second of two threads took 12 us instead
// of 4 without the velocity lines, and the two-thread step is 1-4 % faster with the position lines
// as well.
struct ForcePhases {
  Particles& p;
  const ThreadSchedule& schedule;
  const LinearSpringDashpot& law;
  std::vector<double>& halo;  // T - 1 buffers of 3 N, zero between force computations
  double damping;
  double dt;

  [[nodiscard]] std::pair<std::size_t, std::size_t> range(std::size_t t) const {
    return {schedule.bounds()[t], schedule.bounds()[t + 1]};
  }

  // Which of thread t's pairs contacts() adds: those of its early range (ThreadSchedule::
  // early_range(), before its thread waits for the later threads' boundary runs), the rest, or all
  // (early first, so in the order of the other two).
  enum class Part { kEarly, kRest, kAll };

  void contacts(const detail::ForceKernelInput& in, std::size_t t, Part part,
                bool set_damping = false) const {
    const auto [lo, hi] = range(t);
    if (set_damping) {
      for (std::size_t i = lo; i < hi; ++i) {
        p.fx[i] = -damping * p.vx[i];
        p.fy[i] = -damping * p.vy[i];
        p.fz[i] = -damping * p.vz[i];
      }
    }
    const std::size_t n = p.size();
    // Every reaction in place: for the last range, and for the halo-free runs of the others
    // (their pairs without the partner test, which costs 7 % of their time).
    const detail::ForceTargets in_place{p.fx.data(),
                                        p.fy.data(),
                                        p.fz.data(),
                                        nullptr,
                                        nullptr,
                                        nullptr,
                                        static_cast<std::uint32_t>(n)};
    detail::ForceTargets f = in_place;
    if (t + 2 < schedule.bounds().size()) {  // not the last range: reactions beyond go to halo t
      double* h = halo.data() + 3 * n * t;
      f.hx = h;
      f.hy = h + n;
      f.hz = h + 2 * n;
      f.split = static_cast<std::uint32_t>(hi);
    }
    // The sums without the branch for all parts of a long range, or for none (for the parts
    // alone, the rest of the first of two ranges fell below the threshold and was 4 % slower).
    detail::ForceKernelInput whole = in;
    whole.masked_from_pairs = in.offsets[hi] - in.offsets[lo] >= in.masked_from_pairs
                                  ? 0
                                  : std::numeric_limits<std::uint32_t>::max();
    const auto& free_runs = schedule.halo_free_runs(t);  // none for the last range
    const auto [e0, e1] = schedule.early_range(t);
    auto add = [&](std::size_t a, std::size_t b) {
      auto kernel = [&](std::size_t u, std::size_t v, const detail::ForceTargets& to) {
        if (u < v)
          detail::add_contact_forces(whole, law, static_cast<std::uint32_t>(u),
                                     static_cast<std::uint32_t>(v), to);
      };
      for (const auto& [r0, r1] : free_runs) {
        if (r1 <= a) continue;
        if (r0 >= b) break;
        const std::size_t u = std::max(a, r0), v = std::min(b, r1);
        kernel(a, u, f);
        kernel(u, v, in_place);
        a = v;
      }
      kernel(a, b, f);
    };
    if (part != Part::kRest) add(e0, e1);
    if (part != Part::kEarly) {
      add(lo, e0);
      add(e1, hi);
    }
  }

  // zero: leave the buffers read zero (else their owners zero them, clear_halo()).
  void halo_sums(std::size_t t, bool then_kick, bool zero) const {
    const auto [lo, hi] = range(t);
    const std::size_t n = p.size();
    // What the kick-drift writes of the particles that the earlier threads read.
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
        for (double* a : written) detail::prefetch_for_write(a + i);
        p.fx[i] += hx[i];
        p.fy[i] += hy[i];
        p.fz[i] += hz[i];
        if (zero) hx[i] = hy[i] = hz[i] = 0.0;
      }
    }
    if (then_kick) detail::kick(motion_arrays(p), lo, hi, dt);
  }

  // Zeroes halo buffer s where thread s's pairs write.
  void clear_halo(std::size_t s) const {
    const std::size_t n = p.size();
    double* h = halo.data() + 3 * n * s;
    for (const std::uint32_t j : schedule.halo_partners(s)) h[j] = h[n + j] = h[2 * n + j] = 0.0;
  }

  // Zeroes every thread's halo buffer, for forces that are dropped.
  void clear_halos() const {
    for (std::size_t s = 0; s + 2 < schedule.bounds().size(); ++s) clear_halo(s);
  }
};

// Calls part(t) for t = 0 .. nt - 1, one thread each: directly for one thread (no OpenMP team
// to start), else in a parallel region. The barriers in part bind to the region, if any.
template <class Part>
void on_threads(int nt, Part&& part) {
  if (nt == 1) {
    part(std::size_t{0});
    return;
  }
#pragma omp parallel num_threads(nt)
  part(static_cast<std::size_t>(omp_get_thread_num()));
}

// A thread's progress through the steps of run()'s parallel region: the last step whose
// kick-drift of the boundary runs it has finished (the particles that earlier threads read), the
// last whose whole kick-drift it has finished (its largest excess of a displacement published),
// and the last whose contact forces it has finished (its halo buffer written). One writer; a
// line of its own.
struct alignas(64) Progress {
  std::atomic<std::int64_t> bounded{-1};
  std::atomic<std::int64_t> drifted{-1};
  std::atomic<std::int64_t> forced{-1};
};

// Waits until counter c of threads from .. to - 1 has reached step k. Spinning, with a pause, for a
// few tens of microseconds (two threads wait up to about 20 us per step on a busy machine), then
// yielding the core; at once when there are more threads than cores, where the thread waited for
// may be the one that needs this core (spinning there made three threads on two cores 2.3x slower
// than one).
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

}  // namespace

void System::compute_forces(bool kick) {
  const auto nt = static_cast<std::size_t>(options_.threads);
  halo_.resize(3 * particles_.size() * (nt - 1), 0.0);
  const ForcePhases phases{particles_, schedule_, law_, halo_, options_.material.background_damping,
                           dt_};
  const detail::ForceKernelInput in = kernel_input(particles_, cell_, neighbors_, options_);
  on_threads(options_.threads, [&](std::size_t t) {
    phases.contacts(in, t, ForcePhases::Part::kAll, true);
#pragma omp barrier
    phases.halo_sums(t, kick, true);
  });
}

void System::sort_spatially() {
  particles_.permute(neighbors_.spatial_order(particles_, cell_));
  use_huge_pages();  // the permutation moved the arrays
  build_list();
}

void System::step() {
  run(1);
}

// A step: the cell advances, kick-drift, the rebuild test, wrap, sort or build if due, the contact
// forces onto the damping forces kick-drift set, the second half kick. run(n) gives the second
// half kick of a step in the kick-drift pass of the next (detail::kick_drift() with finish_kick),
// and only the last step of the call its own, so the state between calls does not depend on how
// the steps were grouped into calls. The steps between two list builds run in one parallel
// region, one thread per range of the list. Thread t's step k: once the earlier threads have
// finished the contact forces of step k - 1, the halo sums of those forces; the kick-drift of its
// boundary runs (ThreadSchedule::boundary_runs(): the particles the earlier threads read), then of
// the rest of its range; the contact forces of its early range (ThreadSchedule::early_range(): they
// read only the thread's own particles); once the later threads have moved their boundary runs
// (and so summed its halo of step k - 1), the zeroing of its halo buffer and the rest of its
// contact forces; once every thread has finished its kick-drift, the rebuild decision (all read
// the largest excess of a displacement over its allowance of all, so all take the same; a serial
// engine decides right after its kick-drift, before the contact forces). The waits are on
// per-thread step counters (Progress), not barriers: they are all the order needs, since a thread
// reads and hands forces only to particles of later threads (j > i), so the first of two threads
// never waits for the second's contact forces, and waits for its kick-drift only where it reads it.
// A step whose kick-drift finds that the list must be rebuilt (or a sort is due) ends the region;
// its contact forces, if any, are dropped (the halo buffers zeroed), and after the wrap, sort or
// build the forces are computed afresh from the damping forces of the same velocities (bitwise what
// kick-drift set). Each thread advances its own copy of the cell, step by step as the serial loop
// advances cell_, so all use bitwise the same lengths.
void System::run(std::int64_t n) {
  Particles& p = particles_;
  const int nt = options_.threads;
  const auto unt = static_cast<std::size_t>(nt);
  const double gb = options_.material.background_damping;
  halo_.resize(3 * p.size() * (unt - 1), 0.0);
  moved_.resize(2 * unt);
  const bool team = nt > 1;
  const bool oversubscribed = nt > omp_get_num_procs();
  const std::unique_ptr<Progress[]> progress(team ? new Progress[unt] : nullptr);
  const ForcePhases phases{p, schedule_, law_, halo_, gb, dt_};
  // Whether the step with this number (steps_ + 1 for the next) ends with a sort.
  auto sort_due = [this](std::int64_t number) {
    return options_.sort_every > 0 && number % options_.sort_every == 0;
  };
  bool pending = false;  // the last step's second half kick is still to be given
  while (n > 0) {
    // Per stretch of steps with one list: a sort before it moves the particle arrays.
    const detail::MotionArrays a = motion_arrays(p);
    const detail::BuildFractions s0{
        neighbors_.build_fractions(0).data(), neighbors_.build_fractions(1).data(),
        neighbors_.build_fractions(2).data(), neighbors_.extra_skins().data()};
    std::int64_t done = 0;  // steps completed with this list
    bool stopped = false;   // step done + 1 stopped after its kick-drift: it needs a new list
    double moved2 = 0.0;    // its largest excess of a displacement (NeighborList::max_excess2())
    PeriodicCell cell_after = cell_;
    for (std::size_t t = 0; team && t < unt; ++t) {
      progress[t].bounded.store(-1, std::memory_order_relaxed);
      progress[t].drifted.store(-1, std::memory_order_relaxed);
      progress[t].forced.store(-1, std::memory_order_relaxed);
    }
    on_threads(nt, [&](std::size_t t) {
      const auto [lo, hi] = phases.range(t);
      PeriodicCell cell = cell_;
      bool finish = pending;
      for (std::int64_t k = 0;; ++k) {
        if (team && k > 0 && t > 0) {
          // The halo sums of step k - 1, once the earlier threads have written their buffers
          // (and are done reading this thread's positions and velocities of step k - 1).
          wait_until(progress.get(), &Progress::forced, 0, t, k - 1, oversubscribed);
          phases.halo_sums(t, false, false);
        }
        const Vec3 stretch = cell.advance(dt_);
        const double s[3] = {stretch.x(), stretch.y(), stretch.z()};
        const double l[3] = {cell.lengths().x(), cell.lengths().y(), cell.lengths().z()};
        const double allowance = neighbors_.displacement_allowance(cell);
        // The boundary runs first, for the earlier threads, then the rest of the range.
        double m = -std::numeric_limits<double>::infinity();
        auto drift = [&](std::size_t from, std::size_t to) {
          if (from < to)
            m = std::max(m, detail::kick_drift(a, from, to, dt_, s, l, s0, allowance, gb, finish));
        };
        const auto& runs = schedule_.boundary_runs(t);
        for (const auto& [b0, b1] : runs) drift(b0, b1);
        if (team) progress[t].bounded.store(k, std::memory_order_release);
        std::size_t from = lo;
        for (const auto& [b0, b1] : runs) {
          drift(from, b0);
          from = b1;
        }
        drift(from, hi);
        // Two slots per thread, by the parity of k: a thread can be one step ahead of a reader.
        moved_[2 * t + (k & 1)] = m;
        if (team) progress[t].drifted.store(k, std::memory_order_release);
        // The rebuild decision: all threads read the largest excess of all, so all take the same.
        auto stops = [&] {
          double m2 = -std::numeric_limits<double>::infinity();
          for (std::size_t u = 0; u < unt; ++u) m2 = std::max(m2, moved_[2 * u + (k & 1)]);
          if (!sort_due(steps_ + k + 1) && !NeighborList::needs_rebuild(allowance, m2))
            return false;
          if (t == 0) {
            done = k;
            stopped = true;
            moved2 = m2;
            cell_after = cell;
          }
          return true;
        };
        // One thread decides at once. A team computes the contact forces ahead of the decision,
        // while the other threads finish their kick-drift (if the step needs a new list, they are
        // dropped): first those that read only this thread's particles, then, once the later
        // threads have moved their boundary runs, the rest.
        if (!team && stops()) return;
        const detail::ForceKernelInput in = kernel_input(p, cell, neighbors_, options_);
        phases.contacts(in, t, ForcePhases::Part::kEarly);
        if (team) wait_until(progress.get(), &Progress::bounded, t + 1, unt, k, oversubscribed);
        // The later threads have summed this thread's halo of step k - 1 (before moving their
        // boundary runs). The owner zeroes it: its lines are then in the owner's cache, where the
        // rest of its contacts write them again, instead of moving to the reader for the zeroing
        // and back for the writes (docs/benchmarks.md, "Halo buffers zeroed by their owner").
        if (team && k > 0 && t + 1 < unt) phases.clear_halo(t);
        phases.contacts(in, t, ForcePhases::Part::kRest);
        if (team) {
          wait_until(progress.get(), &Progress::drifted, 0, unt, k, oversubscribed);
          if (stops()) return;
        }
        if (team) progress[t].forced.store(k, std::memory_order_release);
        if (k + 1 == n) {
          if (team) wait_until(progress.get(), &Progress::forced, 0, t, k, oversubscribed);
          phases.halo_sums(t, true, true);
          if (t == 0) {
            done = n;
            cell_after = cell;
          }
          return;
        }
        finish = true;
      }
    });
    cell_ = cell_after;
    for (std::int64_t k = 0; k < done; ++k) time_ += dt_;
    steps_ += done;
    n -= done;
    pending = pending || done > 0;
    if (!stopped) continue;
    // The stopped step's contact forces are dropped, the halo buffers' part of them as well.
    if (team) phases.clear_halos();
    if (!(moved2 < std::numeric_limits<double>::infinity())) {
      // Some particle moved by more than a box length, or is not finite: wrap exactly, measure
      // again.
      for (std::size_t i = 0; i < p.size(); ++i) {
        p.x[i] = cell_.wrap(p.x[i], 0);
        p.y[i] = cell_.wrap(p.y[i], 1);
        p.z[i] = cell_.wrap(p.z[i], 2);
      }
      moved2 = neighbors_.max_excess2(p, cell_, schedule_.bounds());
    }
    if (sort_due(steps_ + 1)) {
      sort_spatially();
    } else if (NeighborList::needs_rebuild(neighbors_.displacement_allowance(cell_), moved2)) {
      build_list();
    }
    // Afresh, damping forces included: the stopped step's contacts were added to those kick_drift
    // set (the same damping forces, bitwise: -gamma_b v of the same v).
    compute_forces(n == 1);
    time_ += dt_;
    ++steps_;
    --n;
    pending = true;
  }
}

std::size_t System::state_bytes() const {
  std::size_t b = halo_.capacity() * sizeof(double) + neighbors_.other_bytes() + schedule_.bytes();
  for (const auto* a : particles_.arrays()) b += a->capacity() * sizeof(double);
  return b;
}

}  // namespace demcal::dem
