#include "demcal/dem/system.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <sstream>
#include <stdexcept>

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
    : particles_(std::move(particles)), cell_(std::move(cell)), options_(options) {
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
  for (std::size_t i = 0; i < particles_.size(); ++i) {
    particles_.x[i] = cell_.wrap(particles_.x[i], 0);
    particles_.y[i] = cell_.wrap(particles_.y[i], 1);
    particles_.z[i] = cell_.wrap(particles_.z[i], 2);
  }
  neighbors_.build(particles_, cell_, options_.threads);
  if (forces) compute_forces(false);
}

void System::refresh() {
  neighbors_.build(particles_, cell_, options_.threads);
  compute_forces(false);
}

namespace {

detail::ForceKernelInput kernel_input(const Particles& p, const PeriodicCell& cell,
                                      const NeighborList& nl, const SystemOptions& o) {
  const Material& m = o.material;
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
          m.stiffness,
          m.damping,
          m.clip_attraction,
          o.masked_sums_from_pairs};
}

detail::MotionArrays motion_arrays(Particles& p) {
  return {p.x.data(),  p.y.data(),  p.z.data(),  p.vx.data(), p.vy.data(),
          p.vz.data(), p.fx.data(), p.fy.data(), p.fz.data(), p.inv_mass.data()};
}

}  // namespace

void System::compute_forces(bool in_step) {
  Particles& p = particles_;
  const double gb = options_.material.background_damping;
  const std::size_t n = p.size();
  const detail::ForceKernelInput in = kernel_input(p, cell_, neighbors_, options_);
  const detail::MotionArrays m = motion_arrays(p);
  const auto un = static_cast<std::uint32_t>(n);
  const int nt = options_.threads;
  // In a step, kick_drift() has already set f to the damping forces of the half-step velocities.
  auto damping_into_forces = [&p, gb, in_step](std::size_t lo, std::size_t hi) {
    if (in_step) return;
    for (std::size_t i = lo; i < hi; ++i) {
      p.fx[i] = -gb * p.vx[i];
      p.fy[i] = -gb * p.vy[i];
      p.fz[i] = -gb * p.vz[i];
    }
  };
  if (nt == 1) {
    damping_into_forces(0, n);
    const detail::ForceTargets f{p.fx.data(), p.fy.data(), p.fz.data(), nullptr,
                                 nullptr,     nullptr,     un};
    detail::add_contact_forces(in, 0, un, f);
    if (in_step) detail::kick(m, 0, n, dt_);
    return;
  }
  // Thread t owns the particles of index range t, for every array: it writes their damping
  // forces (outside a step; in a step kick_drift() of the same range has), adds the contacts of
  // its pairs (i in its range) in place, and puts the reactions on partners j beyond its range
  // (j > i, so only in later ranges) into its halo buffer. After a barrier each thread adds the
  // halo buffers of the earlier threads to its own particles in the order 0, 1, ..., zeroes what
  // it read, and kicks them. The ranges are the list's thread ranges, balanced by their work and
  // a function of the list alone, so the forces depend only on the thread count, and only the
  // particles near a range boundary move between the threads' caches. The earlier threads read
  // the velocities of these partners in their contact loops; before the kick writes them, their
  // lines are requested for writing at once (docs/benchmarks.md, "Velocity lines of the halo
  // partners"): the kick of the second of two threads took 12 us instead of 4 without.
  const auto unt = static_cast<std::size_t>(nt);
  halo_.resize(3 * n * (unt - 1), 0.0);  // zero, and left zero by the threads that read it
  const std::vector<std::size_t>& bounds = neighbors_.thread_bounds();
  auto range = [&bounds](std::size_t t) { return std::pair{bounds[t], bounds[t + 1]}; };
#pragma omp parallel num_threads(nt)
  {
    // Both loops give thread t the iteration t (static schedule, equal counts).
#pragma omp for schedule(static)
    for (std::size_t t = 0; t < unt; ++t) {
      const auto [lo, hi] = range(t);
      damping_into_forces(lo, hi);
      detail::ForceTargets f{p.fx.data(), p.fy.data(), p.fz.data(), nullptr, nullptr, nullptr, un};
      if (t + 1 < unt) {
        double* h = halo_.data() + 3 * n * t;
        f.hx = h;
        f.hy = h + n;
        f.hz = h + 2 * n;
        f.split = static_cast<std::uint32_t>(hi);
      }
      detail::add_contact_forces(in, static_cast<std::uint32_t>(lo), static_cast<std::uint32_t>(hi),
                                 f);
    }
#pragma omp for schedule(static)
    for (std::size_t t = 0; t < unt; ++t) {
      const auto [lo, hi] = range(t);
      for (std::size_t s = 0; s < t; ++s) {
        double* hx = halo_.data() + 3 * n * s;
        double* hy = hx + n;
        double* hz = hy + n;
        // Only the partners thread s wrote to, not the whole range: the rest are zero.
        const std::vector<std::uint32_t>& touched = neighbors_.halo_partners(s);
        const auto first = std::lower_bound(touched.begin(), touched.end(), lo);
        for (auto q = first; q != touched.end() && *q < hi; ++q) {
          const std::uint32_t i = *q;
          detail::prefetch_for_write(&p.vx[i]);
          detail::prefetch_for_write(&p.vy[i]);
          detail::prefetch_for_write(&p.vz[i]);
          p.fx[i] += hx[i];
          p.fy[i] += hy[i];
          p.fz[i] += hz[i];
          hx[i] = hy[i] = hz[i] = 0.0;
        }
      }
      if (in_step) detail::kick(m, lo, hi, dt_);
    }
  }
}

void System::sort_spatially() {
  particles_.permute(neighbors_.spatial_order(particles_, cell_));
  neighbors_.build(particles_, cell_, options_.threads);
}

void System::step() {
  Particles& p = particles_;
  const std::size_t n = p.size();
  const int nt = options_.threads;
  const Vec3 stretch = cell_.advance(dt_);
  const double s[3] = {stretch.x(), stretch.y(), stretch.z()};
  const double l[3] = {cell_.lengths().x(), cell_.lengths().y(), cell_.lengths().z()};
  const detail::MotionArrays a = motion_arrays(p);
  const detail::BuildFractions s0{neighbors_.build_fractions(0).data(),
                                  neighbors_.build_fractions(1).data(),
                                  neighbors_.build_fractions(2).data()};
  // Over the thread ranges of the forces that follow, so each thread moves its own particles.
  double moved2 =
      detail::max_over_ranges(neighbors_.thread_bounds(), [&](std::size_t lo, std::size_t hi) {
        return detail::kick_drift(a, lo, hi, dt_, s, l, s0, options_.material.background_damping);
      });
  if (!(moved2 < std::numeric_limits<double>::infinity())) {
    // Some particle moved by more than a box length, or is not finite: wrap exactly, measure again.
    for (std::size_t i = 0; i < n; ++i) {
      p.x[i] = cell_.wrap(p.x[i], 0);
      p.y[i] = cell_.wrap(p.y[i], 1);
      p.z[i] = cell_.wrap(p.z[i], 2);
    }
    moved2 = neighbors_.max_displacement2(p, cell_);
  }
  if (options_.sort_every > 0 && (steps_ + 1) % options_.sort_every == 0) {
    sort_spatially();
  } else if (!(moved2 < neighbors_.displacement_limit2(cell_))) {
    neighbors_.build(p, cell_, nt);
  }
  compute_forces(true);  // onto the damping forces kick_drift set, and the second half kick
  time_ += dt_;
  ++steps_;
}

std::size_t System::state_bytes() const {
  const Particles& p = particles_;
  std::size_t b = halo_.capacity() * sizeof(double) + neighbors_.other_bytes();
  for (const auto* a : {&p.x, &p.y, &p.z, &p.vx, &p.vy, &p.vz, &p.fx, &p.fy, &p.fz, &p.radius,
                        &p.mass, &p.inv_mass})
    b += a->capacity() * sizeof(double);
  return b;
}

void System::run(std::int64_t n) {
  for (std::int64_t k = 0; k < n; ++k) step();
}

}  // namespace demcal::dem
