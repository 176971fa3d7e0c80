#pragma once
// The DEM system: particles in a periodic strain-controlled cell, the contact law, the neighbour
// list and the velocity-Verlet integrator.
//
// One step of length dt:
//   1. half kick     v += dt/2 f/m
//   2. drift         x += v dt                        (non-affine motion)
//   3. affine motion L_k *= exp(rate_k dt), x_k *= exp(rate_k dt), positions wrapped into the box
//   4. neighbour list rebuilt when its criterion fails, or the particles sorted spatially and the
//      list rebuilt when a sort is due
//   5. forces        contacts at the half-step velocities, background damping -gamma_b v
//   6. half kick     v += dt/2 f/m
// With a frictional contact model (any ContactModel but the frictionless linear default) the
// particles rotate as solid spheres and the angular velocities get their half kicks w += dt/2 t/I
// in steps 1 and 6; the contact forces and torques of step 5 come from the model's law with its
// per-contact history (ContactHistory), carried across list builds and spatial sorts. That path
// is serial and takes every step on its own (docs/engine.md, "Frictional contacts").
// Velocities are fluctuations about the affine flow; the overlap rate of a contact includes the
// affine relative velocity rate (*) branch, so the dashpot sees the true d(delta)/dt.
#include <cstdint>
#include <string>
#include <vector>

#include "demcal/dem/cell.hpp"
#include "demcal/dem/contact_history.hpp"
#include "demcal/dem/contact_law.hpp"
#include "demcal/dem/contact_model.hpp"
#include "demcal/dem/material.hpp"
#include "demcal/dem/neighbor_list.hpp"
#include "demcal/dem/particles.hpp"
#include "demcal/dem/thread_schedule.hpp"

namespace demcal::dem {

struct SystemOptions {
  Material material;
  // The normal, tangential, rolling and twisting laws (docs/theory.md, "Contact laws"). The
  // default is the frictionless linear spring-dashpot of the material alone.
  ContactModel contact;
  // Time step; 0 picks the default t_c/50 of the smallest pair (for a frictional model, of its
  // fastest mode: contact_time_step()). Refused above the limits of check_time_step() (of
  // check_contact_time_step() for a frictional model).
  double dt = 0.0;
  // Verlet skin as a fraction of the mean radius.
  double skin_fraction = 0.2;
  // Extra skin for the fast particles (NeighborList::set_skin_growth()): at each build, a
  // particle that moved more than 0.3 skin/2 since the last one gets the half skin
  // skin_growth times that displacement (capped), the others skin/2, so that a few rattlers no
  // longer set the interval between builds. Only the speed of a serial engine depends on it (the
  // forces do not depend on which non-touching pairs are listed); with threads > 1 the thread
  // ranges follow the list, so the rounding does too. 0 gives every particle skin/2. The default
  // 4 is the measured best on a jammed packing (docs/benchmarks.md, "Extra skins").
  double skin_growth = 4.0;
  // Steps between spatial sorts of the particles into cell order (keeps neighbours close in
  // memory); 0 never sorts. Sorts happen at step counts that are multiples of this, so a resumed
  // run sorts at the same steps as an uninterrupted one. Sorting permutes particle indices.
  std::int64_t sort_every = 1000;
  // The force kernel sums the forces on each pair's first particle with a branch at each new
  // first particle, which the CPU predicts well for a short list (the pattern repeats every step
  // between rebuilds) and badly for a long one; a thread's share of the list with at least this
  // many pairs is summed without the branch instead. Both give bitwise the same forces: this
  // only tunes speed (the default is the measured crossover, docs/benchmarks.md). 0: always
  // without the branch.
  std::uint32_t masked_sums_from_pairs = 20000;
  // OpenMP threads of the engine. 1 (default) is the deterministic serial engine; a frictional
  // contact model runs only serially so far. With T > 1 the
  // particles are split into the T index ranges of a ThreadSchedule, each thread owning one for
  // the whole step; the reactions on partners in later ranges go through per-thread halo buffers
  // added in a fixed order: trajectories are bitwise reproducible for a given T but differ in
  // rounding from those of another T. run() keeps the threads in one parallel region between
  // list builds, where they wait for each other's progress on per-thread step counters (spinning
  // briefly, then yielding) instead of OpenMP barriers (docs/engine.md).
  int threads = 1;

  bool is_valid(std::string* error) const;
  // Whether the contact model is other than the frictionless linear default, so that the engine
  // takes its frictional path.
  [[nodiscard]] bool frictional() const;
};

// What the steps of the frictional path put into and took out of the system, summed step by step
// from each step's force computation (half-step velocities; System::enable_energy_ledger()). With
// E = E_kin + E_rot + E_el (measure()), E(t) - E(0) = box_work - dashpot - slip - background up
// to the integrator's O((omega dt)^2) error (docs/theory.md, "Contact laws").
struct EnergyLedger {
  double box_work = 0.0;    // -dt sum_c f . (rate (*) d): the cell's affine motion on the contacts
  double dashpot = 0.0;     // dt sum_c ContactOutput::dashpot_power (every dashpot that sticks)
  double slip = 0.0;        // sum_c ContactOutput::slip_energy (the sliders' truncations)
  double background = 0.0;  // dt sum_i gamma_b |v_i|^2, the background damping
};

class System {
 public:
  // Takes the particles and the cell; validates options and the time step (throws
  // std::invalid_argument with the reason) and builds the neighbour list and the first forces.
  System(Particles particles, PeriodicCell cell, const SystemOptions& options);

  // Continues from a saved state: the stored forces are kept (velocity Verlet begins each step with
  // the previous step's forces, whose dashpot part used half-step velocities), only the neighbour
  // list is rebuilt. Bitwise the uninterrupted run for a serial engine; with threads > 1 the
  // rebuilt list can give other thread ranges, and so other rounding.
  // A frictional model also needs the particles' angular velocities and torques (particles that
  // rotate) and the saved contact history (contact_history().saved() of the run saved), which
  // must name pairs of these particles and have the model's width; refused otherwise
  // (std::invalid_argument).
  static System restore(Particles particles, PeriodicCell cell, const SystemOptions& options,
                        double time, std::int64_t steps, const SavedContactHistory& history = {});

  // Advances n steps: bitwise the state of n calls of step(), in fewer passes over the particles
  // (the second half kick of each step but the last shares the next step's kick-drift pass) and,
  // with threads > 1, one parallel region for the steps between two list builds instead of two
  // per step. Callers that need nothing between steps should take them in one call.
  void run(std::int64_t n);
  // One step (run(1)).
  void step();

  // Recomputes the forces for the current state (used after external changes to the state).
  void refresh();

  [[nodiscard]] const Particles& particles() const { return particles_; }
  // Mutable access for initial conditions; call refresh() after changing positions or velocities.
  [[nodiscard]] Particles& mutable_particles() { return particles_; }
  [[nodiscard]] const PeriodicCell& cell() const { return cell_; }
  [[nodiscard]] PeriodicCell& mutable_cell() { return cell_; }
  [[nodiscard]] const NeighborList& neighbor_list() const { return neighbors_; }
  // How the threads share the steps, built with the list (one range for a serial engine).
  [[nodiscard]] const ThreadSchedule& schedule() const { return schedule_; }
  [[nodiscard]] const Material& material() const { return options_.material; }
  // The contact law of the material, the one the engine's forces are computed with.
  [[nodiscard]] const LinearSpringDashpot& law() const { return law_; }
  [[nodiscard]] const SystemOptions& options() const { return options_; }
  [[nodiscard]] const ContactModel& contact_model() const { return options_.contact; }
  // The per-contact history of a frictional model, aligned with the list (width 0 otherwise).
  [[nodiscard]] const ContactHistory& contact_history() const { return history_; }
  // Starts (or stops) the energy ledger of the frictional path, from zero; refused
  // (std::logic_error) for a frictionless model. Off by default: it costs a pass and a few
  // operations per contact.
  void enable_energy_ledger(bool on = true);
  [[nodiscard]] const EnergyLedger& energy_ledger() const { return ledger_; }
  // The contacts whose tangential force was at its Coulomb limit mu |f_n| in the last force
  // computation (0 for a frictionless model; not restored by restore() until the first step).
  [[nodiscard]] std::size_t sliding_contacts() const { return sliding_; }

  [[nodiscard]] double dt() const { return dt_; }
  // Heap bytes held by the engine: particle arrays, neighbour-list bookkeeping and force buffers
  // (everything but the list itself), the contact history, and the neighbour list.
  [[nodiscard]] std::size_t state_bytes() const;
  [[nodiscard]] std::size_t list_bytes() const { return neighbors_.list_bytes(); }
  [[nodiscard]] double time() const { return time_; }
  [[nodiscard]] std::int64_t steps() const { return steps_; }
  void set_time(double t, std::int64_t steps) {
    time_ = t;
    steps_ = steps;
  }

  [[nodiscard]] double r_min() const { return r_min_; }
  [[nodiscard]] double r_max() const { return r_max_; }
  [[nodiscard]] double r_mean() const { return r_mean_; }

 private:
  System(Particles particles, PeriodicCell cell, const SystemOptions& options, bool forces);
  // The forces of the current state, damping forces included. kick: then gives the step's second
  // half kick.
  void compute_forces(bool kick);
  // The frictional path (options_.frictional()): the forces and torques of the present state
  // (the springs as they are, the history left alone), and n steps of the model's law.
  void frictional_forces();
  void run_frictional(std::int64_t n);
  template <bool kLedger, class Law>
  void frictional_step(const Law& law);
  void sort_spatially();
  // Builds the list (its parallel search over the last schedule's ranges), then the schedule,
  // and carries the contact history to it (order: the permutation of a sort that came before).
  void build_list(const std::vector<std::size_t>* order = nullptr);
  // The clock and the cell after `steps` more steps.
  void advance_clock(std::int64_t steps, const PeriodicCell& cell);
  // After a step that stopped for a new list (moved2: its largest excess of a displacement, or
  // +infinity when some particle left the box): wraps if needed, then sorts or builds as due.
  void renew_list(double moved2);
  // Asks for 2 MB pages for the particle arrays (large systems only; dem/src/huge_pages.hpp).
  void use_huge_pages();

  Particles particles_;
  PeriodicCell cell_;
  SystemOptions options_;
  LinearSpringDashpot law_;
  bool frictional_ = false;
  ContactHistory history_;
  std::size_t sliding_ = 0;
  bool ledger_on_ = false;
  EnergyLedger ledger_;
  NeighborList neighbors_;
  ThreadSchedule schedule_;
  double dt_ = 0.0;
  double time_ = 0.0;
  std::int64_t steps_ = 0;
  double r_min_ = 0.0, r_max_ = 0.0, r_mean_ = 0.0;
  // Halo buffers of threads 0 .. T-2 (threads T > 1), 3 N each: forces on partners owned by a
  // later thread. All zero between force computations.
  std::vector<double> halo_;
};

}  // namespace demcal::dem
