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
  r_mean_ = std::accumulate(r.begin(), r.end(), 0.0) / static_cast<double>(r.size());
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

void System::compute_forces() {
  Particles& p = particles_;
  const double gb = options_.material.background_damping;
  const std::size_t n = p.size();
  for (std::size_t i = 0; i < n; ++i) {
    p.fx[i] = -gb * p.vx[i];
    p.fy[i] = -gb * p.vy[i];
    p.fz[i] = -gb * p.vz[i];
  }
  const LinearSpringDashpot law(options_.material);
  double* fx = p.fx.data();
  double* fy = p.fy.data();
  double* fz = p.fz.data();
  for_each_contact(p, cell_, neighbors_, [&](const Contact& c) {
    const double f = law(c.overlap, c.overlap_rate);
    const double gx = f * c.nx, gy = f * c.ny, gz = f * c.nz;
    fx[c.i] += gx;
    fy[c.i] += gy;
    fz[c.i] += gz;
    fx[c.j] -= gx;
    fy[c.j] -= gy;
    fz[c.j] -= gz;
  });
}

void System::update_neighbors() {
  if (neighbors_.needs_rebuild(particles_, cell_)) neighbors_.build(particles_, cell_);
}

void System::step() {
  Particles& p = particles_;
  const std::size_t n = p.size();
  const double h = 0.5 * dt_;
  for (std::size_t i = 0; i < n; ++i) {
    const double a = h * p.inv_mass[i];
    p.vx[i] += a * p.fx[i];
    p.vy[i] += a * p.fy[i];
    p.vz[i] += a * p.fz[i];
  }
  const Vec3 stretch = cell_.advance(dt_);
  const Vec3 L = cell_.lengths();
  auto move = [](std::vector<double>& x, const std::vector<double>& v, double dt, double s,
                 double l) {
    const std::size_t m = x.size();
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
  update_neighbors();
  compute_forces();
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
