#include "demcal/dem/system.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>
#include <stdexcept>

#include "demcal/dem/contact_loop.hpp"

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
  neighbors_.build(particles_, cell_);
  if (forces) compute_forces();
}

void System::refresh() {
  neighbors_.build(particles_, cell_);
  compute_forces();
}

namespace {

// Contact forces: the force on i from its own list is summed in registers and added once; the
// reaction on each j goes straight to memory.
struct ForceKernel {
  LinearSpringDashpot law;
  double* fx;
  double* fy;
  double* fz;
  double gx = 0.0, gy = 0.0, gz = 0.0;
  void begin(std::uint32_t) { gx = gy = gz = 0.0; }
  void operator()(const Contact& c) {
    const double f = law(c.overlap, c.overlap_rate);
    const double ax = f * c.nx, ay = f * c.ny, az = f * c.nz;
    gx += ax;
    gy += ay;
    gz += az;
    fx[c.j] -= ax;
    fy[c.j] -= ay;
    fz[c.j] -= az;
  }
  void end(std::uint32_t i) {
    fx[i] += gx;
    fy[i] += gy;
    fz[i] += gz;
  }
};

}  // namespace

void System::compute_forces() {
  Particles& p = particles_;
  const double gb = options_.material.background_damping;
  const std::size_t n = p.size();
  const LinearSpringDashpot law(options_.material);
  const int nt = options_.threads;
  if (nt == 1) {
    for (std::size_t i = 0; i < n; ++i) {
      p.fx[i] = -gb * p.vx[i];
      p.fy[i] = -gb * p.vy[i];
      p.fz[i] = -gb * p.vz[i];
    }
    for_each_contact(p, cell_, neighbors_, ForceKernel{law, p.fx.data(), p.fy.data(), p.fz.data()});
    return;
  }
  // Thread t sums the contacts of its index range into buffer t; the buffers are then added in
  // the order t = 0, 1, ... for every particle, so the result depends only on the thread count.
  buffer_.resize(3 * n * static_cast<std::size_t>(nt));
  const auto un = static_cast<std::uint32_t>(n);
#pragma omp parallel num_threads(nt)
  {
#pragma omp for schedule(static)
    for (int t = 0; t < nt; ++t) {
      double* b = buffer_.data() + 3 * n * static_cast<std::size_t>(t);
      std::fill(b, b + 3 * n, 0.0);
      const auto lo = static_cast<std::uint32_t>(static_cast<std::uint64_t>(un) * t / nt);
      const auto hi = static_cast<std::uint32_t>(static_cast<std::uint64_t>(un) * (t + 1) / nt);
      for_each_contact(p, cell_, neighbors_, lo, hi, ForceKernel{law, b, b + n, b + 2 * n});
    }
#pragma omp for schedule(static)
    for (std::size_t i = 0; i < n; ++i) {
      double gx = -gb * p.vx[i], gy = -gb * p.vy[i], gz = -gb * p.vz[i];
      for (int t = 0; t < nt; ++t) {
        const double* b = buffer_.data() + 3 * n * static_cast<std::size_t>(t);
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
    neighbors_.build(particles_, cell_);
}

void System::sort_spatially() {
  particles_.permute(neighbors_.spatial_order(particles_, cell_));
  neighbors_.build(particles_, cell_);
}

void System::step() {
  Particles& p = particles_;
  const std::size_t n = p.size();
  const double h = 0.5 * dt_;
  const int nt = options_.threads;
#pragma omp parallel for schedule(static) num_threads(nt) if (nt > 1)
  for (std::size_t i = 0; i < n; ++i) {
    const double a = h * p.inv_mass[i];
    p.vx[i] += a * p.fx[i];
    p.vy[i] += a * p.fy[i];
    p.vz[i] += a * p.fz[i];
  }
  const Vec3 stretch = cell_.advance(dt_);
  const Vec3 L = cell_.lengths();
  auto move = [nt](std::vector<double>& x, const std::vector<double>& v, double dt, double s,
                   double l) {
    const std::size_t m = x.size();
#pragma omp parallel for schedule(static) num_threads(nt) if (nt > 1)
    for (std::size_t i = 0; i < m; ++i) {
      double xi = (x[i] + v[i] * dt) * s;
      if (xi < 0.0) {
        xi += l;
      } else if (xi >= l) {
        xi -= l;
      }
      if (!(xi >= 0.0 && xi < l)) xi = l * (xi / l - std::floor(xi / l));  // far outside: rare
      x[i] = xi < l ? xi : 0.0;
    }
  };
  move(p.x, p.vx, dt_, stretch.x(), L.x());
  move(p.y, p.vy, dt_, stretch.y(), L.y());
  move(p.z, p.vz, dt_, stretch.z(), L.z());
  if (options_.sort_every > 0 && (steps_ + 1) % options_.sort_every == 0) {
    sort_spatially();
  } else {
    update_neighbors();
  }
  compute_forces();
#pragma omp parallel for schedule(static) num_threads(nt) if (nt > 1)
  for (std::size_t i = 0; i < n; ++i) {
    const double a = h * p.inv_mass[i];
    p.vx[i] += a * p.fx[i];
    p.vy[i] += a * p.fy[i];
    p.vz[i] += a * p.fz[i];
  }
  time_ += dt_;
  ++steps_;
}

void System::run(std::int64_t n) {
  for (std::int64_t k = 0; k < n; ++k) step();
}

}  // namespace demcal::dem
