#include "demcal/dem/system.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <sstream>
#include <stdexcept>
#include <type_traits>
#include <utility>

#include "demcal/dem/contact_loop.hpp"
#include "huge_pages.hpp"
#include "step_phases.hpp"

namespace demcal::dem {

bool SystemOptions::is_valid(std::string* error) const {
  if (!material.is_valid(error) || !contact.is_valid(error)) {
    return false;
  }
  if (frictional() && threads > 1) {
    if (error) {
      *error = "contact model " + describe(contact) +
               ": threads > 1 is not yet supported with friction; use threads = 1";
    }
    return false;
  }
  if (!(std::isfinite(dt) && dt >= 0.0)) {
    if (error) {
      *error = "dt must be finite and >= 0 (0 selects t_c/50 of the smallest pair)";
    }
    return false;
  }
  if (threads < 1 || threads > 1024) {
    if (error) {
      *error = "threads must be in [1, 1024]";
    }
    return false;
  }
  if (sort_every < 0) {
    if (error) {
      *error = "sort_every must be >= 0 (0: never sort)";
    }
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

bool SystemOptions::frictional() const {
  return contact.normal != NormalLaw::kLinear || contact.needs_rotation();
}

System::System(Particles particles, PeriodicCell cell, const SystemOptions& options)
    : System(std::move(particles), std::move(cell), options, true) {}

System System::restore(Particles particles, PeriodicCell cell, const SystemOptions& options,
                       double time, std::int64_t steps, const SavedContactHistory& history) {
  if (options.contact.needs_rotation() && !particles.rotates()) {
    throw std::invalid_argument("restore: contact model " + describe(options.contact) +
                                " needs the angular velocities and torques of the particles");
  }
  System s(std::move(particles), std::move(cell), options, false);
  if (s.history_.width() > 0 || !history.i.empty()) {  // a frictionless engine holds none
    s.history_.restore(history, s.neighbors_);
  }
  s.set_time(time, steps);
  return s;
}

System::System(Particles particles, PeriodicCell cell, const SystemOptions& options, bool forces)
    : particles_(std::move(particles)),
      cell_(std::move(cell)),
      options_(options),
      law_(options.material),
      frictional_(options.frictional()) {
  std::string error;
  if (!options_.is_valid(&error)) {
    throw std::invalid_argument(error);
  }
  if (!cell_.is_valid(&error)) {
    throw std::invalid_argument(error);
  }
  if (particles_.size() == 0) {
    throw std::invalid_argument("system: no particles");
  }
  const auto& r = particles_.radius;
  const auto [lo, hi] = std::minmax_element(r.begin(), r.end());
  r_min_ = *lo;
  r_max_ = *hi;
  // Summed in sorted order so that the mean (and everything scaled by it, e.g. p*) does not
  // depend on the particle order, which spatial sorting changes.
  std::vector<double> sorted(r.begin(), r.end());
  std::sort(sorted.begin(), sorted.end());
  r_mean_ = std::accumulate(sorted.begin(), sorted.end(), 0.0) / static_cast<double>(r.size());
  if (!(r_min_ > 0.0)) {
    throw std::invalid_argument("system: every radius must be > 0");
  }

  if (frictional_) {
    // The rotational arrays, unless restored ones came with the particles.
    if (options_.contact.needs_rotation()) {
      particles_.enable_rotation();
      for (std::size_t i = 0; i < particles_.size(); ++i) {
        particles_.inv_inertia[i] =
            solid_sphere_inverse_inertia(particles_.mass[i], particles_.radius[i]);
      }
    }
    with_contact_law(options_.material, options_.contact, [this](const auto& law) {
      using Law = std::decay_t<decltype(law)>;
      history_ = ContactHistory(
          Law::kHistory, std::vector<double>(Law::kSwapSigns.begin(), Law::kSwapSigns.end()));
    });
    const ContactModel& c = options_.contact;
    dt_ = options_.dt > 0.0 ? options_.dt
                            : contact_time_step(options_.material, c, r_min_, r_max_).default_dt;
    if (!check_contact_time_step(options_.material, c, r_min_, r_max_, dt_, &error)) {
      throw std::invalid_argument(error);
    }
  } else {
    dt_ = options_.dt > 0.0 ? options_.dt : time_step_limits(options_.material, r_min_).default_dt;
    if (!check_time_step(options_.material, r_min_, dt_, &error)) {
      throw std::invalid_argument(error);
    }
  }

  neighbors_.set_skin(options_.skin_fraction * r_mean_);
  neighbors_.set_skin_growth(options_.skin_growth);
  for (std::size_t i = 0; i < particles_.size(); ++i) {
    particles_.x[i] = cell_.wrap(particles_.x[i], 0);
    particles_.y[i] = cell_.wrap(particles_.y[i], 1);
    particles_.z[i] = cell_.wrap(particles_.z[i], 2);
  }
  build_list();
  use_huge_pages();
  if (forces) {
    if (frictional_) {
      frictional_forces();
    } else {
      compute_forces(false);
    }
  }
}

void System::use_huge_pages() {
  for (const auto* a : std::as_const(particles_).arrays()) {
    detail::advise_huge_pages(*a);
  }
  for (const auto* a : std::as_const(particles_).rotational_arrays()) {
    detail::advise_huge_pages(*a);
  }
}

void System::build_list(const std::vector<std::size_t>* order) {
  neighbors_.build(particles_, cell_, options_.threads, schedule_.bounds());
  schedule_.build(neighbors_, static_cast<std::size_t>(options_.threads));
  if (history_.width() > 0) {
    if (order) {
      history_.permute_rebuild(*order, neighbors_);
    } else {
      history_.rebuild(neighbors_);
    }
  }
}

void System::refresh() {
  build_list();
  if (frictional_) {
    frictional_forces();
  } else {
    compute_forces(false);
  }
}

void System::frictional_forces() {
  Particles& p = particles_;
  const double damping = options_.material.background_damping;
  for (std::size_t i = 0; i < p.size(); ++i) {
    p.fx[i] = -damping * p.vx[i];
    p.fy[i] = -damping * p.vy[i];
    p.fz[i] = -damping * p.vz[i];
  }
  std::fill(p.tx.begin(), p.tx.end(), 0.0);
  std::fill(p.ty.begin(), p.ty.end(), 0.0);
  std::fill(p.tz.begin(), p.tz.end(), 0.0);
  with_contact_law(options_.material, options_.contact, [&](const auto& law) {
    sliding_ = add_frictional_contacts(p, cell_, neighbors_, law, std::as_const(history_), 0.0);
  });
}

void System::run_frictional(std::int64_t n) {
  with_contact_law(options_.material, options_.contact, [&](const auto& law) {
    for (std::int64_t k = 0; k < n; ++k) {
      if (ledger_on_) {
        frictional_step<true>(law);
      } else {
        frictional_step<false>(law);
      }
    }
  });
}

void System::enable_energy_ledger(bool on) {
  if (!frictional_) {
    throw std::logic_error("the energy ledger is kept by the frictional path only");
  }
  ledger_on_ = on;
  ledger_ = EnergyLedger{};
}

// One whole step of the frictional path, in the order of the frictionless one (system.hpp): the
// first half kicks, the drift and the affine motion with the damping forces of the half-step
// velocities (detail::kick_drift), a new list or a sort when due (the history carried), the
// contact forces and torques at the half-step velocities, the second half kicks.
template <bool kLedger, class Law>
void System::frictional_step(const Law& law) {
  Particles& p = particles_;
  const std::size_t n = p.size();
  const double h = 0.5 * dt_;
  p.kick_rotation(h);
  const Vec3 stretch = cell_.advance(dt_);
  const Vec3 L = cell_.lengths();
  const double st[3] = {stretch.x(), stretch.y(), stretch.z()};
  const double lengths[3] = {L.x(), L.y(), L.z()};
  const detail::BuildFractions s0{
      neighbors_.build_fractions(0).data(), neighbors_.build_fractions(1).data(),
      neighbors_.build_fractions(2).data(), neighbors_.extra_skins().data()};
  const double moved = detail::kick_drift(detail::motion_arrays(p), 0, n, dt_, st, lengths, s0,
                                          neighbors_.displacement_allowance(cell_),
                                          options_.material.background_damping, false);
  renew_list(moved);
  if constexpr (kLedger) {
    // The forces are the damping forces -gamma_b v of the half-step velocities so far.
    double b = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      b -= p.fx[i] * p.vx[i] + p.fy[i] * p.vy[i] + p.fz[i] * p.vz[i];
    }
    ledger_.background += dt_ * b;
  }
  if constexpr (Law::kTorques) {
    std::fill(p.tx.begin(), p.tx.end(), 0.0);
    std::fill(p.ty.begin(), p.ty.end(), 0.0);
    std::fill(p.tz.begin(), p.tz.end(), 0.0);
  }
  if constexpr (kLedger) {
    const Vec3 rate = cell_.strain_rates();
    EnergyLedger& e = ledger_;
    const double dt = dt_;
    sliding_ = add_frictional_contacts(p, cell_, neighbors_, law, history_, dt_,
                                       [&e, &rate, dt](const Contact& c, const ContactOutput& o) {
                                         const Vec3 d = c.distance * Vec3(c.nx, c.ny, c.nz);
                                         e.box_work -= dt * o.force.dot(rate.cwiseProduct(d));
                                         e.dashpot += dt * o.dashpot_power;
                                         e.slip += o.slip_energy;
                                       });
  } else {
    // The vector kernel: bitwise the loop above without the ledger.
    const bool spins = p.rotates();
    const detail::FrictionalKernelInput in{
        detail::kernel_input(p, cell_, neighbors_, options_.masked_sums_from_pairs),
        spins ? p.wx.data() : nullptr,
        spins ? p.wy.data() : nullptr,
        spins ? p.wz.data() : nullptr,
        p.radius.data(),
        history_.values().data(),
        dt_};
    const detail::FrictionalTargets out{p.fx.data(),
                                        p.fy.data(),
                                        p.fz.data(),
                                        Law::kTorques ? p.tx.data() : nullptr,
                                        Law::kTorques ? p.ty.data() : nullptr,
                                        Law::kTorques ? p.tz.data() : nullptr};
    sliding_ = detail::add_frictional_forces(in, law, 0, static_cast<std::uint32_t>(n), out);
  }
  detail::kick(detail::motion_arrays(p), 0, n, dt_);
  p.kick_rotation(h);
  advance_clock(1, cell_);
}

void System::compute_forces(bool kick) {
  const auto nt = static_cast<std::size_t>(options_.threads);
  halo_.resize(3 * particles_.size() * (nt - 1), 0.0);
  const detail::ForcePhases phases{
      particles_, schedule_, law_, halo_, options_.material.background_damping, dt_};
  const detail::ForceKernelInput in =
      detail::kernel_input(particles_, cell_, neighbors_, options_.masked_sums_from_pairs);
  detail::on_threads(options_.threads, [&](std::size_t t) {
    phases.contacts(in, t, detail::ForcePhases::Part::kAll, true);
#pragma omp barrier
    phases.halo_sums(t, kick, true);
  });
}

void System::sort_spatially() {
  const std::vector<std::size_t> order = neighbors_.spatial_order(particles_, cell_);
  particles_.permute(order);
  use_huge_pages();  // the permutation moved the arrays
  build_list(&order);
}

void System::step() {
  run(1);
}

// Stretches of steps with one list (detail::ThreadStep), each ended by the step that needs a new
// list or a sort, or by the last step of the call. The second half kick of each step but the last
// is given in the next step's kick-drift pass, so the state between calls does not depend on how
// the steps were grouped into calls.
void System::run(std::int64_t n) {
  if (frictional_) {
    run_frictional(n);
    return;
  }
  const auto nt = static_cast<std::size_t>(options_.threads);
  halo_.resize(3 * particles_.size() * (nt - 1), 0.0);
  detail::ThreadStep stepper(
      {particles_, neighbors_, schedule_, law_, halo_, options_.material.background_damping, dt_,
       options_.masked_sums_from_pairs, options_.sort_every, options_.threads});
  bool pending = false;  // the last step's second half kick is still to be given
  while (n > 0) {
    const detail::StretchEnd end = stepper.run(n, steps_, cell_, pending);
    advance_clock(end.done, end.cell);
    n -= end.done;
    pending = pending || end.done > 0;
    if (!end.stopped) {
      continue;
    }
    // The stopped step: its contact forces are dropped; after the new list, the forces afresh
    // from the damping forces of the same velocities (bitwise what its kick-drift set).
    stepper.drop_forces();
    renew_list(end.moved2);
    compute_forces(n == 1);
    advance_clock(1, cell_);
    --n;
    pending = true;
  }
}

void System::advance_clock(std::int64_t steps, const PeriodicCell& cell) {
  cell_ = cell;
  for (std::int64_t k = 0; k < steps; ++k) {
    time_ += dt_;
  }
  steps_ += steps;
}

void System::renew_list(double moved2) {
  if (!(moved2 < std::numeric_limits<double>::infinity())) {
    // Some particle moved by more than a box length, or is not finite: wrap exactly, measure
    // again.
    Particles& p = particles_;
    for (std::size_t i = 0; i < p.size(); ++i) {
      p.x[i] = cell_.wrap(p.x[i], 0);
      p.y[i] = cell_.wrap(p.y[i], 1);
      p.z[i] = cell_.wrap(p.z[i], 2);
    }
    moved2 = neighbors_.max_excess2(p, cell_, schedule_.bounds());
  }
  if (detail::sort_due(options_.sort_every, steps_ + 1)) {
    sort_spatially();
  } else if (NeighborList::needs_rebuild(neighbors_.displacement_allowance(cell_), moved2)) {
    build_list();
  }
}

std::size_t System::state_bytes() const {
  std::size_t b = halo_.capacity() * sizeof(double) + neighbors_.other_bytes() + schedule_.bytes() +
                  history_.bytes();
  for (const auto* a : particles_.arrays()) {
    b += a->capacity() * sizeof(double);
  }
  for (const auto* a : particles_.rotational_arrays()) {
    b += a->capacity() * sizeof(double);
  }
  return b;
}

}  // namespace demcal::dem
