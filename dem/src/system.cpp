#include "demcal/dem/system.hpp"

#include <algorithm>
#include <cmath>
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
  if (forces) compute_forces();
}

void System::refresh() {
  neighbors_.build(particles_, cell_, options_.threads);
  compute_forces();
}

namespace {

detail::ForceKernelInput kernel_input(const Particles& p, const PeriodicCell& cell,
                                      const NeighborList& nl, const Material& m) {
  const Vec3 L = cell.lengths();
  const Vec3 rate = cell.strain_rates();
  return {p.x.data(),
          p.y.data(),
          p.z.data(),
          p.vx.data(),
          p.vy.data(),
          p.vz.data(),
          p.radius.data(),
          nl.offsets().data(),
          nl.neighbors().data(),
          nl.firsts().data(),
          L.x(),
          L.y(),
          L.z(),
          rate.x(),
          rate.y(),
          rate.z(),
          m.stiffness,
          m.damping,
          m.clip_attraction};
}

}  // namespace

void System::compute_forces() {
  Particles& p = particles_;
  const double gb = options_.material.background_damping;
  const std::size_t n = p.size();
  const detail::ForceKernelInput in = kernel_input(p, cell_, neighbors_, options_.material);
  const auto un = static_cast<std::uint32_t>(n);
  const int nt = options_.threads;
  auto damping_into_forces = [&p, gb, n] {
    for (std::size_t i = 0; i < n; ++i) {
      p.fx[i] = -gb * p.vx[i];
      p.fy[i] = -gb * p.vy[i];
      p.fz[i] = -gb * p.vz[i];
    }
  };
  if (nt == 1) {
    damping_into_forces();
    detail::add_contact_forces(in, 0, un, p.fx.data(), p.fy.data(), p.fz.data());
    return;
  }
  // Thread 0 adds the contacts of the first index range onto the damping forces; thread t > 0
  // sums those of range t into its own buffer. The buffers are then added in the order
  // t = 1, 2, ... for every particle, so the result depends only on the thread count.
  const auto unt = static_cast<std::size_t>(nt);
  buffer_.resize(3 * n * (unt - 1));
#pragma omp parallel num_threads(nt)
  {
#pragma omp for schedule(static)
    for (std::size_t t = 0; t < unt; ++t) {
      const auto lo = static_cast<std::uint32_t>(n * t / unt);
      const auto hi = static_cast<std::uint32_t>(n * (t + 1) / unt);
      if (t == 0) {
        damping_into_forces();
        detail::add_contact_forces(in, lo, hi, p.fx.data(), p.fy.data(), p.fz.data());
      } else {
        double* b = buffer_.data() + 3 * n * (t - 1);
        std::fill(b, b + 3 * n, 0.0);
        detail::add_contact_forces(in, lo, hi, b, b + n, b + 2 * n);
      }
    }
#pragma omp for schedule(static)
    for (std::size_t i = 0; i < n; ++i) {
      double gx = p.fx[i], gy = p.fy[i], gz = p.fz[i];
      for (std::size_t t = 1; t < unt; ++t) {
        const double* b = buffer_.data() + 3 * n * (t - 1);
        gx += b[i];
        gy += b[n + i];
        gz += b[2 * n + i];
      }
      p.fx[i] = gx;
      p.fy[i] = gy;
      p.fz[i] = gz;
    }
  }
}

void System::update_neighbors() {
  if (neighbors_.needs_rebuild(particles_, cell_, options_.threads))
    neighbors_.build(particles_, cell_, options_.threads);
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
  const auto motion = [&p] {
    return detail::MotionArrays{p.x.data(),  p.y.data(),       p.z.data(),  p.vx.data(),
                                p.vy.data(), p.vz.data(),      p.fx.data(), p.fy.data(),
                                p.fz.data(), p.inv_mass.data()};
  };
  const detail::MotionArrays a = motion();
  const double outside = detail::max_over_ranges(nt, n, [&](std::size_t lo, std::size_t hi) {
    return detail::kick_drift(a, lo, hi, dt_, s, l) ? 0.0 : 1.0;
  });
  if (outside > 0.0) {  // some particle moved by more than a box length, or is not finite
    for (std::size_t i = 0; i < n; ++i) {
      p.x[i] = cell_.wrap(p.x[i], 0);
      p.y[i] = cell_.wrap(p.y[i], 1);
      p.z[i] = cell_.wrap(p.z[i], 2);
    }
  }
  if (options_.sort_every > 0 && (steps_ + 1) % options_.sort_every == 0) {
    sort_spatially();
  } else {
    update_neighbors();
  }
  compute_forces();
  // Sorting may have moved the arrays: take the pointers afresh.
  const detail::MotionArrays b = motion();
  detail::for_ranges(nt, n, [&](std::size_t lo, std::size_t hi) { detail::kick(b, lo, hi, dt_); });
  time_ += dt_;
  ++steps_;
}

std::size_t System::state_bytes() const {
  const Particles& p = particles_;
  std::size_t b = buffer_.capacity() * sizeof(double) + neighbors_.other_bytes();
  for (const auto* a : {&p.x, &p.y, &p.z, &p.vx, &p.vy, &p.vz, &p.fx, &p.fy, &p.fz, &p.radius,
                        &p.mass, &p.inv_mass})
    b += a->capacity() * sizeof(double);
  return b;
}

void System::run(std::int64_t n) {
  for (std::int64_t k = 0; k < n; ++k) step();
}

}  // namespace demcal::dem
