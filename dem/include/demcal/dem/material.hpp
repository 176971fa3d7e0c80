#pragma once
// Material parameters, the time-step policy and the dimensionless groups of a run (docs/theory.md,
// "Pair oscillator and dimensionless groups"). Units are whatever consistent system the user picks.
// The contact law that these parameters define is evaluated in contact_law.hpp.
#include <string>

namespace demcal::dem {

struct ContactModel;  // contact_model.hpp

struct Material {
  double density = 2000.0;          // rho
  double stiffness = 1e5;           // k, linear normal spring
  double damping = 1.0;             // gamma, normal dashpot on d(delta)/dt
  double background_damping = 0.1;  // gamma_b, force -gamma_b v_i on each particle
  bool clip_attraction = false;     // clip the attractive (negative) total normal force to 0

  bool is_valid(std::string* error) const;
};

// The damped linear oscillator of one pair of spheres (radii r1, r2): the reference for contact
// duration and restitution.
struct PairOscillator {
  double reduced_mass;
  double omega0;         // sqrt(k / m_red)
  double eta;            // gamma / (2 m_red)
  double damping_ratio;  // eta / omega0
  // Undamped contact duration pi / omega0 (defined also when overdamped).
  double contact_time;
  // Damped contact duration pi / sqrt(omega0^2 - eta^2); infinity when overdamped (the linear
  // model without clipping never separates, the overlap decays to zero).
  double damped_contact_time;
  // Coefficient of normal restitution exp(-eta * damped_contact_time); 0 when overdamped.
  double restitution;
};

[[nodiscard]] PairOscillator pair_oscillator(const Material& m, double r1, double r2);
// The same oscillator with the normal stiffness of the model's normal law, normal_stiffness()
// (contact_model.hpp): the linear law's exactly; for Hertz the law linearised at its reference
// overlap, whose restitution is that of the linearised law (the Hertz law's own depends on the
// impact velocity).
[[nodiscard]] PairOscillator pair_oscillator(const Material& m, const ContactModel& model,
                                             double r1, double r2);

// Time-step policy. The default is t_c / 50 of the smallest pair. A requested step is refused
// (error message filled, returns false) above the explicit-damping limit 2 m_red / gamma of the
// smallest pair or above the undamped Verlet stability limit 2 / omega0 of that pair.
struct TimeStepLimits {
  double contact_time_smallest;  // t_c of the smallest pair
  double default_dt;             // t_c / 50
  double damping_limit;          // 2 m_red / gamma (infinity for gamma = 0)
  double stability_limit;        // 2 / omega0
};

[[nodiscard]] TimeStepLimits time_step_limits(const Material& m, double r_min);
bool check_time_step(const Material& m, double r_min, double dt, std::string* error);

// The dimensionless groups every run reports (docs/theory.md, "Pair oscillator and dimensionless
// groups"). t_c is the model's contact time, contact_time_step().contact_time (contact_model.hpp):
// pi / omega_max of the fastest mode of the pairs (r_min, r), r_min <= r <= r_max, the time step's
// source; pi sqrt(m_red / k) of the smallest pair for the frictionless linear law. t_c(<r>) is the
// same of the pair (<r>, <r>).
struct DimensionlessGroups {
  // The normal law's oscillators (pair_oscillator(m, model, r, r)) of two equal spheres r_min,
  // <r>, r_max.
  PairOscillator smallest, mean, largest;
  double contact_time;                   // t_c
  std::string fastest_mode;              // the mode that sets t_c ("normal" without friction)
  double background_relaxation_over_tc;  // (m(<r>) / gamma_b) / t_c(<r>); infinity if gamma_b = 0
  double dt_over_tc;                     // dt / t_c
  double rate_times_tc;                  // |strain rate| * t_c
  double inertial_number;                // |rate| * 2<r> * sqrt(rho / P); infinity if P <= 0
};

[[nodiscard]] DimensionlessGroups dimensionless_groups(const Material& m, const ContactModel& model,
                                                       double r_min, double r_mean, double r_max,
                                                       double dt, double strain_rate,
                                                       double pressure);
// The groups of the frictionless linear law (ContactModel{}).
[[nodiscard]] DimensionlessGroups dimensionless_groups(const Material& m, double r_min,
                                                       double r_mean, double r_max, double dt,
                                                       double strain_rate, double pressure);

// Inertial number I = |rate| * 2<r> * sqrt(rho / P).
[[nodiscard]] double inertial_number(double strain_rate, double r_mean, double density,
                                     double pressure);

}  // namespace demcal::dem
