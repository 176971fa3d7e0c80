#pragma once
// Measurements of a state, one routine each, used by every consumer (protocols, output, tests).
// Sign conventions: stress is compression positive; strains eps_k = ln(L_k / L_ref,k) are
// extension positive, so eps_v = ln(V / V_ref) is negative in compression.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "demcal/dem/system.hpp"
#include "demcal/dem/types.hpp"

namespace demcal::dem {

// sqrt(3 J2) of a symmetric tensor; for a diagonal tensor this is the paper's eq. 6/7:
// sqrt(((a_xx - a_yy)^2 + (a_yy - a_zz)^2 + (a_zz - a_xx)^2) / 2).
[[nodiscard]] double deviatoric_invariant(const Mat3& a);
// The same invariant of a diagonal given as a vector (eq. 7 for strains).
[[nodiscard]] double deviatoric_invariant_diagonal(const Vec3& diag);

struct StressTensor {
  // (1/V) sum_contacts f (x) d, f the force on i (normal, and with friction tangential), d the
  // branch vector from j to i; f_n n (x) d, symmetric, for a frictionless model.
  Mat3 contact = Mat3::Zero();
  Mat3 kinetic = Mat3::Zero();  // (1/V) sum_i m_i v_i (x) v_i
  [[nodiscard]] Mat3 total() const { return contact + kinetic; }
  // The antisymmetric part (sigma - sigma^T) / 2 of the contact stress. Contract: its axial
  // vector, eps_kab A_ab, is (1/V) sum_i tau_i, the sum of the particles' contact torques (each
  // contact's torques balance the moment of its force, tau_i + tau_j + d x f = 0), so it is zero
  // to round-off exactly when the contact torques sum to zero, e.g. in static equilibrium; for a
  // single contact with a tangential force it is not zero.
  [[nodiscard]] Mat3 antisymmetric() const { return 0.5 * (contact - contact.transpose()); }
};

// The rattler rule of the paper, for every contact model: a particle with fewer than
// kRattlerContacts = d + 1 = 4 contacts is a rattler (a frictionless sphere needs 4 to be held).
// Frictional spheres can be held by fewer; the recorded rule stays the paper's so that C*, phi_r
// and C of frictional and frictionless records count the same thing (docs/theory.md, "Measured
// series with friction").
inline constexpr std::uint32_t kRattlerContacts = 4;

struct ContactStatistics {
  std::vector<std::uint32_t> per_particle;  // C_i
  std::size_t contacts = 0;                 // number of contacts (pairs)
  std::size_t M = 0;                        // sum_i C_i = 2 * contacts
  std::size_t N4 = 0;                       // particles with at least kRattlerContacts contacts
  std::size_t M4 = 0;                       // sum of C_i over those particles
  std::size_t rattlers_recursive = 0;       // rattlers after recursive removal (logged only)
};

struct Measurements {
  double time = 0.0;
  std::int64_t step = 0;
  Vec3 lengths = Vec3::Zero();
  double volume = 0.0;
  double nu = 0.0;  // volume fraction sum(4/3 pi r^3) / V

  Vec3 strain = Vec3::Zero();  // eps_kk = ln(L_k / L_ref,k)
  double eps_v = 0.0;          // sum eps_kk = ln(V / V_ref)
  double eps_dev = 0.0;        // eq. 7

  StressTensor stress;
  double pressure = 0.0;      // P = tr(sigma) / 3
  double p_star = 0.0;        // 2<r>/(3k) tr(sigma), eq. 3
  double sigma_dev = 0.0;     // eq. 6 (sqrt(3 J2))
  double stress_ratio = 0.0;  // sigma_dev / P (0 when P <= 0)

  std::size_t contacts = 0;
  double coordination = 0.0;  // M / N
  std::size_t N4 = 0, M4 = 0;
  double C_star = 0.0;  // M4 / N4 (0 when N4 = 0)
  double phi_r = 0.0;   // (N - N4) / N
  double C = 0.0;       // M4 / N = C* (1 - phi_r)
  double phi_r_recursive = 0.0;

  Mat3 fabric = Mat3::Zero();  // (1/V) sum_p V_p sum_c n (x) n
  double fabric_trace = 0.0;
  double fabric_dev = 0.0;    // sqrt(3 J2) of F
  double fabric_ratio = 0.0;  // F_dev / tr F

  double kinetic_energy = 0.0;  // sum 1/2 m v^2 (fluctuation velocities)
  // The energy of the contact springs: sum 1/2 k delta^2; with a frictional model every spring
  // of the law (normal, tangential, rolling, twisting; ContactOutput::spring_energy).
  double elastic_energy = 0.0;
  double rotational_kinetic_energy = 0.0;  // sum 1/2 I w^2 (0 without rotation)
  // E_kin + E_rot: the kinetic energy of the quasi-static checks (E_kin, exactly, without
  // rotation).
  [[nodiscard]] double total_kinetic_energy() const {
    return kinetic_energy + rotational_kinetic_energy;
  }
  // Contacts whose tangential force was at its Coulomb limit mu |f_n| in the engine's last force
  // computation (System::sliding_contacts()) over all contacts (0 without contacts or friction),
  // and their number.
  double sliding_fraction = 0.0;
  std::size_t sliding_contacts = 0;
  double mean_overlap = 0.0;  // <delta> / <r> over contacts
  double max_overlap = 0.0;   // max delta / <r>
};

// Total particle volume sum 4/3 pi r^3, independent of the particle order.
[[nodiscard]] double solid_volume(const Particles& p);
[[nodiscard]] double volume_fraction(const Particles& p, const PeriodicCell& cell);
[[nodiscard]] StressTensor stress_tensor(const System& s);
[[nodiscard]] ContactStatistics contact_statistics(const System& s);
[[nodiscard]] Mat3 fabric_tensor(const System& s);
[[nodiscard]] double kinetic_energy(const Particles& p);
[[nodiscard]] double elastic_energy(const System& s);
// sum 1/2 I w^2 of rotating particles (0 when they do not rotate).
[[nodiscard]] double rotational_kinetic_energy(const Particles& p);
// Measurements::sliding_fraction and StressTensor::antisymmetric() of the state.
[[nodiscard]] double sliding_fraction(const System& s);
[[nodiscard]] Mat3 antisymmetric_stress(const System& s);

// The quasi-static ratio (E_kin + E_rot) / E_el of a state, 0 when E_el = 0.
[[nodiscard]] double kinetic_ratio(const Measurements& m);

// Everything above in one pass over the contacts. With a frictional model the contact forces are
// the law's for the present state (the springs as they are: dt = 0, the history left alone).
[[nodiscard]] Measurements measure(const System& s);

}  // namespace demcal::dem
