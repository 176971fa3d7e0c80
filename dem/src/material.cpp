#include "demcal/dem/material.hpp"

#include <cmath>
#include <limits>
#include <numbers>
#include <sstream>

#include "demcal/dem/contact_model.hpp"
#include "demcal/dem/particles.hpp"

namespace demcal::dem {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();

bool positive(double v) {
  return std::isfinite(v) && v > 0.0;
}
bool non_negative(double v) {
  return std::isfinite(v) && v >= 0.0;
}
}  // namespace

bool Material::is_valid(std::string* error) const {
  auto fail = [error](const char* key, double v, const char* expected) {
    if (error) {
      std::ostringstream os;
      os << "material." << key << " = " << v << ": expected " << expected;
      *error = os.str();
    }
    return false;
  };
  if (!positive(density)) {
    return fail("density", density, "a finite value > 0");
  }
  if (!positive(stiffness)) {
    return fail("stiffness", stiffness, "a finite value > 0");
  }
  if (!non_negative(damping)) {
    return fail("damping", damping, "a finite value >= 0");
  }
  if (!non_negative(background_damping)) {
    return fail("background_damping", background_damping, "a finite value >= 0");
  }
  return true;
}

namespace {

// The pair oscillator with normal stiffness k.
PairOscillator oscillator(const Material& m, double k, double r1, double r2) {
  const double m1 = m.density * sphere_volume(r1);
  const double m2 = m.density * sphere_volume(r2);
  PairOscillator o{};
  o.reduced_mass = m1 * m2 / (m1 + m2);
  o.omega0 = std::sqrt(k / o.reduced_mass);
  o.eta = m.damping / (2.0 * o.reduced_mass);
  o.damping_ratio = o.eta / o.omega0;
  o.contact_time = std::numbers::pi / o.omega0;
  if (o.damping_ratio < 1.0) {
    o.damped_contact_time = std::numbers::pi / std::sqrt(o.omega0 * o.omega0 - o.eta * o.eta);
    o.restitution = std::exp(-o.eta * o.damped_contact_time);
  } else {
    o.damped_contact_time = kInf;
    o.restitution = 0.0;
  }
  return o;
}

}  // namespace

PairOscillator pair_oscillator(const Material& m, double r1, double r2) {
  return oscillator(m, m.stiffness, r1, r2);
}

PairOscillator pair_oscillator(const Material& m, const ContactModel& model, double r1, double r2) {
  return oscillator(m, normal_stiffness(m, model, r1 * r2 / (r1 + r2)), r1, r2);
}

TimeStepLimits time_step_limits(const Material& m, double r_min) {
  const PairOscillator o = pair_oscillator(m, r_min, r_min);
  TimeStepLimits t{};
  t.contact_time_smallest = o.contact_time;
  t.default_dt = o.contact_time / 50.0;
  t.damping_limit = m.damping > 0.0 ? 2.0 * o.reduced_mass / m.damping : kInf;
  t.stability_limit = 2.0 / o.omega0;
  return t;
}

bool check_time_step(const Material& m, double r_min, double dt, std::string* error) {
  const TimeStepLimits t = time_step_limits(m, r_min);
  std::ostringstream os;
  if (!positive(dt)) {
    os << "time step dt = " << dt << ": expected a finite value > 0";
  } else if (dt > t.damping_limit) {
    os << "time step dt = " << dt
       << " is above the explicit-damping limit 2 m_red / gamma = " << t.damping_limit
       << " of the smallest pair; use dt <= " << t.damping_limit
       << " (default t_c/50 = " << t.default_dt << ")";
  } else if (dt > t.stability_limit) {
    os << "time step dt = " << dt
       << " is above the Verlet stability limit 2 / omega0 = " << t.stability_limit
       << " of the smallest pair (default t_c/50 = " << t.default_dt << ")";
  } else {
    return true;
  }
  if (error) {
    *error = os.str();
  }
  return false;
}

double inertial_number(double strain_rate, double r_mean, double density, double pressure) {
  if (!(pressure > 0.0)) {
    return kInf;
  }
  return std::abs(strain_rate) * 2.0 * r_mean * std::sqrt(density / pressure);
}

DimensionlessGroups dimensionless_groups(const Material& m, const ContactModel& model, double r_min,
                                         double r_mean, double r_max, double dt, double strain_rate,
                                         double pressure) {
  DimensionlessGroups g{};
  g.smallest = pair_oscillator(m, model, r_min, r_min);
  g.mean = pair_oscillator(m, model, r_mean, r_mean);
  g.largest = pair_oscillator(m, model, r_max, r_max);
  const ContactTimeStep fastest = contact_time_step(m, model, r_min, r_max);
  g.contact_time = fastest.contact_time;
  g.fastest_mode = fastest.fastest_mode;
  const double tc_mean = contact_time_step(m, model, r_mean, r_mean).contact_time;
  const double mass_mean = m.density * sphere_volume(r_mean);
  g.background_relaxation_over_tc =
      m.background_damping > 0.0 ? (mass_mean / m.background_damping) / tc_mean : kInf;
  g.dt_over_tc = dt / g.contact_time;
  g.rate_times_tc = std::abs(strain_rate) * g.contact_time;
  g.inertial_number = inertial_number(strain_rate, r_mean, m.density, pressure);
  return g;
}

DimensionlessGroups dimensionless_groups(const Material& m, double r_min, double r_mean,
                                         double r_max, double dt, double strain_rate,
                                         double pressure) {
  return dimensionless_groups(m, ContactModel{}, r_min, r_mean, r_max, dt, strain_rate, pressure);
}

}  // namespace demcal::dem
