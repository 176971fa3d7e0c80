#pragma once
// The engine's time step as named phases over a ThreadSchedule: the force phases of one thread
// range (ForcePhases, shared by System::compute_forces() and the step) and the steps between two
// list builds (ThreadStep, System::run()'s stretch of steps with one list).
//
//   NeighborList --> ThreadSchedule --> ThreadStep / ForcePhases --> add_contact_forces<law>
//
// Ownership: thread t owns index range t of the schedule for every particle array. It kicks and
// drifts its particles, writes their damping forces, adds its pairs' contact forces (i in its
// range) in place and the reactions on partners beyond its range (j > i, so in later ranges) to
// its halo buffer, and adds the earlier threads' halo buffers to its particles in the order
// 0, 1, ..., t - 1. For a given list the forces depend only on the thread count: bitwise
// reproducible for a given T.
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <utility>
#include <vector>

#include <omp.h>

#include "demcal/dem/cell.hpp"
#include "demcal/dem/contact_law.hpp"
#include "demcal/dem/neighbor_list.hpp"
#include "demcal/dem/particles.hpp"
#include "demcal/dem/thread_schedule.hpp"
#include "kernels.hpp"

namespace demcal::dem::detail {

// The kernel's view of the particles, the list and the cell.
[[nodiscard]] ForceKernelInput kernel_input(const Particles& p, const PeriodicCell& cell,
                                            const NeighborList& list,
                                            std::uint32_t masked_from_pairs);
[[nodiscard]] MotionArrays motion_arrays(Particles& p);

// Whether the step with this number ends with a sort (every sort_every steps; 0: never).
[[nodiscard]] inline bool sort_due(std::int64_t sort_every, std::int64_t number) {
  return sort_every > 0 && number % sort_every == 0;
}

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

// The force phases of thread t's range (t < T; the one range of a serial engine). The halo
// buffers read by halo_sums() are zeroed by the reader (zero = true) or, inside a stretch of
// steps, by their owner just before it writes them again (clear_halo()).
struct ForcePhases {
  Particles& p;
  const ThreadSchedule& schedule;
  const LinearSpringDashpot& law;
  std::vector<double>& halo;  // T - 1 buffers of 3 N, zero between force computations
  double damping;
  double dt;

  [[nodiscard]] std::pair<std::size_t, std::size_t> range(std::size_t t) const {
    return schedule.range(t);
  }
  // Which of thread t's pairs contacts() adds: those of its early range (read only the thread's
  // own particles), the rest, or all (early first, so in the order of the other two).
  enum class Part { kEarly, kRest, kAll };
  // Adds the contact forces of `part` of range t; set_damping: first sets the range's forces to
  // the damping forces -damping v (outside a step; in a step the kick-drift has).
  void contacts(const ForceKernelInput& in, std::size_t t, Part part,
                bool set_damping = false) const;
  // Adds the halo buffers of threads 0 .. t - 1 to range t's forces; then_kick: then gives the
  // range the second half kick.
  void halo_sums(std::size_t t, bool then_kick, bool zero) const;
  // Zeroes halo buffer s where thread s's pairs write.
  void clear_halo(std::size_t s) const;
  // Zeroes every thread's halo buffer, for forces that are dropped.
  void clear_halos() const;

 private:
  // Where range t's forces go: f (reactions beyond the range into halo t), and all in place.
  [[nodiscard]] std::pair<ForceTargets, ForceTargets> targets(std::size_t t) const;
};

// A thread's progress through the steps of a stretch: the last step whose kick-drift of the
// boundary runs it has finished (the particles that earlier threads read), the last whose whole
// kick-drift it has finished (its largest excess of a displacement published), and the last whose
// contact forces it has finished (its halo buffer written). One writer; a line of its own.
struct alignas(64) Progress {
  std::atomic<std::int64_t> bounded{-1};
  std::atomic<std::int64_t> drifted{-1};
  std::atomic<std::int64_t> forced{-1};
};

// Waits until counter c of threads from .. to - 1 has reached step k: spinning with a pause for a
// while, then yielding the core; yielding at once when there are more threads than cores, where
// the thread waited for may need this core.
void wait_until(const Progress* progress, std::atomic<std::int64_t> Progress::*c, std::size_t from,
                std::size_t to, std::int64_t k, bool oversubscribed);

// How a stretch of steps with one list ended.
struct StretchEnd {
  std::int64_t done = 0;  // steps completed
  // Step done + 1 stopped after its kick-drift: it needs a new list or a sort. Its contact
  // forces, if any, are to be dropped (drop_forces()) and computed afresh after the build.
  bool stopped = false;
  double moved2 = 0.0;  // the stopped step's largest excess of a displacement
  PeriodicCell cell;    // the cell after the last step taken, the stopped one included
};

// The steps between two list builds. Each thread advances its own copy of the cell step by step,
// as a serial loop would, so all use bitwise the same lengths. Thread t's step k:
//   halo_sums            once threads < t have finished the contact forces of step k - 1, add
//                        their halos of them (not at k = 0: those forces are complete);
//   kick_drift_boundary  the kick-drift of its boundary runs, then publish `bounded`;
//   kick_drift_rest      the rest of its range, then publish its largest excess and `drifted`;
//   contacts_early       its early range's contact forces (its own particles only);
//   contacts_rest        once threads > t have moved their boundary runs: zero its halo buffer
//                        (they have summed it) and add the rest of its contact forces;
//   decide_rebuild       once every thread has published its excess, all take the same
//                        decision; a serial engine decides before its contact forces;
//   publish `forced`, and after the last step of the stretch last_kick: the halo sums and the
//   second half kick.
// A thread reads and hands forces only to later threads (j > i), so these waits are all the
// order needs. The first half kick of step k carries the second half kick of step k - 1 (the
// previous call's, with `pending`).
class ThreadStep {
 public:
  struct Engine {
    Particles& p;
    const NeighborList& list;
    const ThreadSchedule& schedule;
    const LinearSpringDashpot& law;
    std::vector<double>& halo;  // (T - 1) 3 N
    double damping;             // background damping gamma_b
    double dt;
    std::uint32_t masked_from_pairs;
    std::int64_t sort_every;
    int threads;
  };
  explicit ThreadStep(const Engine& e);

  // Takes up to n steps from step number `steps` with cell `cell`, stopping at the first step that
  // needs a new list or a sort.
  StretchEnd run(std::int64_t n, std::int64_t steps, const PeriodicCell& cell, bool pending);
  // Zeroes the halo buffers after a stopped step.
  void drop_forces() const;

 private:
  // The state of one thread in the stretch.
  struct Thread {
    std::size_t t;
    std::int64_t k = 0;  // the step of the stretch
    PeriodicCell cell;   // advanced by this thread
    bool finish;         // the kick-drift gives the previous step's second half kick first
    double stretch[3] = {1.0, 1.0, 1.0}, lengths[3] = {1.0, 1.0, 1.0};
    double allowance = 0.0;  // of the list in this step's box
    double moved = 0.0;      // the largest excess of a displacement in this step
  };

  // Thread t's steps of the stretch, phase by phase.
  void thread_steps(std::size_t t);
  void halo_sums(const Thread& th) const;
  void kick_drift_boundary(Thread& th) const;
  void kick_drift_rest(Thread& th);
  void contacts_early(const Thread& th, const ForceKernelInput& in) const;
  void contacts_rest(const Thread& th, const ForceKernelInput& in) const;
  [[nodiscard]] bool decide_rebuild(const Thread& th);
  void last_kick(const Thread& th);
  // The kick-drift of [from, to) into th.moved.
  void kick_drift(Thread& th, std::size_t from, std::size_t to) const;

  Engine e_;
  ForcePhases phases_;
  std::size_t nt_;
  bool team_, oversubscribed_;
  std::unique_ptr<Progress[]> progress_;
  // Each thread's largest excess, two slots per thread by the parity of the step (a thread can be
  // one step ahead of a reader).
  std::vector<double> moved_;
  // The stretch.
  MotionArrays a_{};
  BuildFractions s0_{};
  std::int64_t n_ = 0, steps_ = 0;
  bool pending_ = false;
  PeriodicCell start_;
  StretchEnd end_;
};

}  // namespace demcal::dem::detail
