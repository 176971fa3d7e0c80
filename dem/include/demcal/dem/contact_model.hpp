#pragma once
// The options of the frictional contact model (docs/theory.md, "Contact laws"): which normal,
// tangential, rolling and twisting law, their parameters, their names for configs and provenance,
// the LAMMPS `pair_style granular` coefficients they correspond to, and the time-step limit they
// set. The normal stiffness k, the normal damping gamma and the clipping of the linear law are
// the Material's; the laws themselves are evaluated in contact_laws.hpp.
#include <string>
#include <string_view>

#include "demcal/dem/material.hpp"

namespace demcal::dem {

enum class NormalLaw { kLinear, kHertz };
enum class TangentialLaw { kNone, kLinearHistory };
enum class RollingLaw { kNone, kSds };
enum class TwistingLaw { kNone, kSds };

// Names for configs and provenance: "linear" | "hertz"; "none" | "linear_history"; "none" |
// "sds" (rolling and twisting). parse_* sets *law and returns true for a known name; otherwise it
// leaves *law alone, fills *error with the name and the list of known ones, and returns false.
[[nodiscard]] std::string_view law_name(NormalLaw law);
[[nodiscard]] std::string_view law_name(TangentialLaw law);
[[nodiscard]] std::string_view law_name(RollingLaw law);
[[nodiscard]] std::string_view law_name(TwistingLaw law);
bool parse_law(std::string_view name, NormalLaw* law, std::string* error);
bool parse_law(std::string_view name, TangentialLaw* law, std::string* error);
bool parse_law(std::string_view name, RollingLaw* law, std::string* error);
bool parse_law(std::string_view name, TwistingLaw* law, std::string* error);

struct ContactModel {
  NormalLaw normal = NormalLaw::kLinear;
  // Hertz: f_n = k_h sqrt(a_ij delta) delta + gamma d(delta)/dt, k_h = (4/3) E_eff (force per
  // length^2; hertz_modulus() below from Young's modulus and Poisson's ratio).
  double hertz_modulus = 0.0;
  // Hertz: the largest overlap expected, as a fraction of the reduced radius a_ij; it sets the
  // stiffness dF/d(delta) = (3/2) k_h a_ij sqrt(fraction) that the time-step limit uses.
  double hertz_overlap_limit = 0.01;

  TangentialLaw tangential = TangentialLaw::kNone;
  double tangential_stiffness_ratio = 2.0 / 7.0;  // k_t / k (k = Material::stiffness)
  double tangential_damping_ratio = 0.5;          // gamma_t / gamma (LAMMPS x_gamma_t)
  double friction = 0.5;                          // mu: |f_t| <= mu |f_n|

  RollingLaw rolling = RollingLaw::kNone;
  double rolling_stiffness = 0.0;  // k_r, force / length
  double rolling_damping = 0.0;    // gamma_r, force time / length
  double rolling_friction = 0.0;   // mu_r: |f_r| <= mu_r |f_n|

  TwistingLaw twisting = TwistingLaw::kNone;
  double twisting_stiffness = 0.0;  // k_tw, torque / radian
  double twisting_damping = 0.0;    // gamma_tw, torque time / radian
  double twisting_friction = 0.0;   // mu_tw, a length: |M_tw| <= mu_tw |f_n|

  // Every parameter of a chosen law finite, stiffnesses of history laws > 0 (the Coulomb reset
  // divides by them), the rest >= 0. The error names the key ("contact.friction = -1: ...").
  bool is_valid(std::string* error) const;

  // Whether the particles need rotational degrees of freedom (any law besides the normal one).
  [[nodiscard]] bool needs_rotation() const {
    return tangential != TangentialLaw::kNone || rolling != RollingLaw::kNone ||
           twisting != TwistingLaw::kNone;
  }
  // The default model: the linear normal law alone (the frictionless engine's).
  [[nodiscard]] bool is_linear_frictionless() const {
    return normal == NormalLaw::kLinear && !needs_rotation();
  }
};

// The normal stiffness k_n of the model's normal law for the reduced radius a_ij: k (linear), or
// the Hertz tangent stiffness dF/d(delta) = (3/2) k_h sqrt(a_ij delta) at the reference overlap
// delta = hertz_overlap_limit a_ij, (3/2) k_h a_ij sqrt(hertz_overlap_limit).
[[nodiscard]] double normal_stiffness(const Material& material, const ContactModel& model,
                                      double a_ij);

// k_h = (4/3) E_eff with E_eff = 1 / (2 (1 - nu^2) / E) for two spheres of one material (LAMMPS
// `hertz/material E gamma nu` evaluates the same expression).
[[nodiscard]] double hertz_modulus(double youngs_modulus, double poisson_ratio);

// One line naming every law and parameter of the model, for provenance ("normal=linear
// tangential=linear_history(k_t/k=0.285714...,gamma_t/gamma=0.5,mu=0.5) rolling=none ...").
[[nodiscard]] std::string describe(const ContactModel& model);

// The LAMMPS `pair_coeff * *` arguments of the same model (docs/theory.md, "Contact laws"), e.g.
// "hooke 100000 1 tangential linear_history 28571.4... 0.5 0.5 damping velocity".
[[nodiscard]] std::string lammps_pair_coeff(const Material& material, const ContactModel& model);

// The time-step limit of the model (docs/theory.md, "Contact laws", time step): the undamped
// angular frequencies of the normal, the coupled tangential-rolling and the twisting modes of the
// pairs (r_min, r) for r from r_min to r_max, and the largest rate 2/dt of the explicit dashpots.
// Its contact_time is the model's t_c: that of dt / t_c and rate * t_c in dimensionless_groups()
// and the protocol's diagnostics (docs/theory.md, "Pair oscillator and dimensionless groups").
// For the frictionless linear law (is_linear_frictionless()) every field is time_step_limits()'
// of the smallest pair, bit for bit (the scan gives the same numbers to round-off).
struct ContactTimeStep {
  double omega_max;          // largest undamped angular frequency
  std::string fastest_mode;  // "normal", "tangential", "rolling" or "twisting"
  double contact_time;       // t_c = pi / omega_max
  double default_dt;         // contact_time / 50
  double stability_limit;    // 2 / omega_max (velocity Verlet)
  double damping_limit;      // 2 / (largest dashpot rate); infinity without damping
};

[[nodiscard]] ContactTimeStep contact_time_step(const Material& material, const ContactModel& model,
                                                double r_min, double r_max);
// False with *error filled when dt is not finite and positive or lies above either limit.
bool check_contact_time_step(const Material& material, const ContactModel& model, double r_min,
                             double r_max, double dt, std::string* error);

}  // namespace demcal::dem
