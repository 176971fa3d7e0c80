#pragma once
// Frictional contact laws as evaluators (docs/theory.md, "Contact laws"): small inline functors
// that take the state of one contact and its history and give the force and the torques. A force
// loop templated on FrictionalContactLaw<Normal, Tangential, Rolling, Twisting> calls it once per
// touching pair; with_contact_law() picks the instantiation a ContactModel names.
//
// Conventions: n is the unit normal from j to i, delta = a_i + a_j - |r_i - r_j| > 0 the overlap,
// v_rel = v_i - v_j (the affine part of the relative velocity included). The force returned acts
// on i and -force on j. The arithmetic follows LAMMPS `pair_style granular` (GRANULAR package of
// LAMMPS 29 Sep 2021) operation by operation, so that the forces and torques agree bit for bit
// (tested against `lmp`):
//   - the relative velocity at the contact point uses the full radii, v_c = v_rel - (a_i w_i +
//     a_j w_j) x n, while the lever arms of the tangential torques are a - delta/2 (so that
//     tau_i + tau_j + (r_i - r_j) x f = 0 holds exactly);
//   - a spring in the tangent plane (tangential, rolling) is first projected onto the present
//     tangent plane and rescaled to its former length (only when its normal part is above
//     1e-10 of its Coulomb limit, as LAMMPS), then advanced by v dt, then truncated;
//   - the Coulomb limits are mu |f_n| with f_n the total normal force (dashpot and clipping
//     included).
// History: per contact, kHistory doubles ([tangential 3][rolling 3][twisting 1], those of the
// laws present), zero when the contact forms; kSwapSigns[s] is the factor slot s takes when the
// pair is seen from the other particle (i and j exchanged): -1 for the tangential spring (a
// displacement of i relative to j), +1 for the rolling spring and the twisting angle (both are
// even under the exchange, since n and w_i - w_j both change sign).
#include <array>
#include <cmath>
#include <cstddef>
#include <type_traits>

#include "demcal/dem/contact_model.hpp"
#include "demcal/dem/material.hpp"
#include "demcal/dem/types.hpp"

namespace demcal::dem {

// The state of one touching pair.
struct ContactGeometry {
  Vec3 n;          // unit normal from j to i
  double overlap;  // delta > 0
  Vec3 v_rel;      // v_i - v_j, the affine part included
  Vec3 omega_i, omega_j;
  double radius_i, radius_j;
};

// What a law gives for one contact.
struct ContactOutput {
  Vec3 force = Vec3::Zero();  // on i; j gets -force
  Vec3 torque_i = Vec3::Zero();
  Vec3 torque_j = Vec3::Zero();
  double normal_force = 0.0;  // f_n along n (positive = repulsive), dashpot and clipping included
  bool sliding = false;       // the tangential force is at its Coulomb limit
  bool rolling_slips = false;
  bool twisting_slips = false;
  double spring_energy = 0.0;  // energy held by the springs after the step (normal included)
  // Power of the dashpots: (f_n - f_elastic) d(delta)/dt, plus gamma |v|^2 of each tangential,
  // rolling and twisting law, slipping or not (a slipping law's reset spring -(limit f/|f| +
  // gamma v) / k keeps the dashpot's share of the force, so that dashpot_power dt + slip_energy
  // is the energy the contact dissipates in the step, to O(dt^2)).
  double dashpot_power = 0.0;
  // Energy that the Coulomb truncations took out of the springs in this step (1/2 k |xi|^2 before
  // minus after).
  double slip_energy = 0.0;
};

namespace contact_detail {

// LAMMPS' threshold for the frame update of a spring: |xi . n| k > kFrameEpsilon * limit.
inline constexpr double kFrameEpsilon = 1e-10;

// The arithmetic of the laws is written once, over a value type T: double (one contact) or a
// vector of doubles (several contacts side by side, lane by lane the same operations; GCC's
// vector extensions). Choices are selects, both sides computed, so that the lanes need no
// branches; a sum that a choice leaves alone gets -0.0, which leaves every value as it is.
template <class T>
[[gnu::always_inline]] inline T sqrt_of(T v) {
  if constexpr (std::is_same_v<T, double>) {
    return std::sqrt(v);
  } else {
    T r = v;  // every lane overwritten
    for (std::size_t k = 0; k < sizeof(T) / sizeof(double); ++k) {
      r[k] = std::sqrt(v[k]);
    }
    return r;
  }
}
template <class T>
[[gnu::always_inline]] inline T fabs_of(T v) {
  if constexpr (std::is_same_v<T, double>) {
    return std::fabs(v);
  } else {
    T r = v;  // every lane overwritten
    for (std::size_t k = 0; k < sizeof(T) / sizeof(double); ++k) {
      r[k] = std::fabs(v[k]);
    }
    return r;
  }
}

// Whether a flag (bool) or some lane of a mask is set.
template <class M>
[[gnu::always_inline]] inline bool any_lane(M m) {
  if constexpr (std::is_same_v<M, bool>) {
    return m;
  } else {
    bool any = false;
    for (std::size_t k = 0; k < sizeof(M) / sizeof(m[0]); ++k) {
      any = any || m[k] != 0;
    }
    return any;
  }
}

// The per-contact quantities every law reads, computed once.
template <class T>
struct Kinematics {
  T nx, ny, nz;
  T delta;
  T reff;       // a_ij = a_i a_j / (a_i + a_j)
  T vnnr;       // v_rel . n = -d(delta)/dt
  T vtr[3];     // relative velocity of the contact points, tangential
  T relrot[3];  // omega_i - omega_j
  T fncrit;     // |f_n|
  double dt;
};

// A spring-dashpot-slider in the tangent plane (tangential and rolling laws): project xi onto the
// tangent plane keeping its length, add v dt, f = -k xi - gamma v; above the limit, scale f to the
// limit and reset xi so that -k xi - gamma v is the scaled force. Returns whether it slipped
// (bool, or a lane mask).
template <class T>
[[gnu::always_inline]] inline auto plane_spring(const Kinematics<T>& c, const T v[3], double k,
                                                double gamma, T limit, T* xi, T f[3],
                                                T* slip_energy) {
  const T dot = xi[0] * c.nx + xi[1] * c.ny + xi[2] * c.nz;
  const auto reframe = fabs_of(dot) * k > kFrameEpsilon * limit;
  const T before = sqrt_of(xi[0] * xi[0] + xi[1] * xi[1] + xi[2] * xi[2]);
  const T p0 = xi[0] - dot * c.nx, p1 = xi[1] - dot * c.ny, p2 = xi[2] - dot * c.nz;
  const T after = sqrt_of(p0 * p0 + p1 * p1 + p2 * p2);
  const T scale = after > 0 ? before / after : T{};
  xi[0] = (reframe ? p0 * scale : xi[0]) + v[0] * c.dt;
  xi[1] = (reframe ? p1 * scale : xi[1]) + v[1] * c.dt;
  xi[2] = (reframe ? p2 * scale : xi[2]) + v[2] * c.dt;
  f[0] = -k * xi[0] - gamma * v[0];
  f[1] = -k * xi[1] - gamma * v[1];
  f[2] = -k * xi[2] - gamma * v[2];
  const T fmag = sqrt_of(f[0] * f[0] + f[1] * f[1] + f[2] * f[2]);
  const auto slips = fmag > limit;
  if (!any_lane(slips)) {
    return slips;  // no lane slips: what follows would leave every value as it is
  }
  const T xi2 = xi[0] * xi[0] + xi[1] * xi[1] + xi[2] * xi[2];
  // Slipping with a spring: xi reset, f scaled; with none (xi = 0): f = 0.
  const auto reset = slips & (xi2 != 0.0);
  const auto cut = slips & (xi2 == 0.0);
  const T ratio = limit / fmag;
  for (int d = 0; d < 3; ++d) {
    const T reset_xi = -1.0 / k * (limit * f[d] / fmag + gamma * v[d]);
    xi[d] = reset ? reset_xi : xi[d];
    f[d] = reset ? f[d] * ratio : (cut ? T{} : f[d]);
  }
  const T slipped = 0.5 * k * (xi2 - (xi[0] * xi[0] + xi[1] * xi[1] + xi[2] * xi[2]));
  *slip_energy += slips ? slipped : -T{};
  return slips;
}

// The swap factors of the laws' slots, one after the other.
template <std::size_t A, std::size_t B, std::size_t C>
constexpr std::array<double, A + B + C> concat(const std::array<double, A>& a,
                                               const std::array<double, B>& b,
                                               const std::array<double, C>& c) {
  std::array<double, A + B + C> s{};
  std::size_t at = 0;
  for (double v : a) {
    s[at++] = v;
  }
  for (double v : b) {
    s[at++] = v;
  }
  for (double v : c) {
    s[at++] = v;
  }
  return s;
}

}  // namespace contact_detail

// ---- Normal laws: force(delta, d(delta)/dt, a_ij) is the total normal force (positive =
// repulsive), elastic() its spring part, energy() the spring's energy.

// Linear spring-dashpot: f_n = k delta + gamma d(delta)/dt, optionally clipped at 0 (the same
// expression as the frictionless engine's law; LAMMPS `hooke k gamma damping velocity`, clipping
// = `limit_damping`).
struct LinearNormal {
  double k, gamma;
  bool clip;
  explicit LinearNormal(const Material& m)
      : k(m.stiffness), gamma(m.damping), clip(m.clip_attraction) {}
  template <class T>
  [[nodiscard]] T force(T delta, T rate, T /*reff*/) const {
    const T f = k * delta + gamma * rate;
    return clip ? (f < 0.0 ? T{} : f) : f;
  }
  template <class T>
  [[nodiscard]] T elastic(T delta, T /*reff*/) const {
    return k * delta;
  }
  template <class T>
  [[nodiscard]] T energy(T delta, T /*reff*/) const {
    return 0.5 * k * delta * delta;
  }
};

// Hertz: f_n = k_h delta sqrt(a_ij delta) + gamma d(delta)/dt (LAMMPS `hertz k_h gamma damping
// velocity`, equal to `hertz/material E gamma nu` for k_h = hertz_modulus(E, nu)).
struct HertzNormal {
  double k_h, gamma;
  bool clip;
  HertzNormal(const Material& m, const ContactModel& c)
      : k_h(c.hertz_modulus), gamma(m.damping), clip(m.clip_attraction) {}
  template <class T>
  [[nodiscard]] T elastic(T delta, T reff) const {
    return k_h * delta * contact_detail::sqrt_of(delta * reff);
  }
  template <class T>
  [[nodiscard]] T force(T delta, T rate, T reff) const {
    const T f = elastic(delta, reff) + gamma * rate;
    return clip ? (f < 0.0 ? T{} : f) : f;
  }
  template <class T>
  [[nodiscard]] T energy(T delta, T reff) const {
    return 0.4 * k_h * delta * delta * contact_detail::sqrt_of(delta * reff);
  }
};

// ---- Tangential, rolling and twisting laws.

// No law of this kind: no history, no force.
struct NoLaw {
  static constexpr int kHistory = 0;
  static constexpr std::array<double, 0> kSwapSigns{};
};

// Linear spring xi (the slip of i relative to j since the contact formed), dashpot and Coulomb
// slider: f_t = -k_t xi - gamma_t v_t, |f_t| <= mu |f_n| (LAMMPS `tangential linear_history k_t
// x_gamma_t mu` with `damping velocity`: gamma_t = x_gamma_t gamma).
struct LinearHistoryTangential {
  static constexpr int kHistory = 3;
  static constexpr std::array<double, 3> kSwapSigns{-1.0, -1.0, -1.0};
  double k, gamma, mu;
  LinearHistoryTangential(const Material& m, const ContactModel& c)
      : k(c.tangential_stiffness_ratio * m.stiffness),
        gamma(c.tangential_damping_ratio * m.damping),
        mu(c.friction) {}
};

// Rolling spring-dashpot-slider on the rolling displacement, rate v_r = a_ij (w_i - w_j) x n:
// f_r = -k_r xi_r - gamma_r v_r, |f_r| <= mu_r |f_n|, torque a_ij n x f_r on i and its opposite
// on j (LAMMPS `rolling sds k_r gamma_r mu_r`).
struct SdsRolling {
  static constexpr int kHistory = 3;
  static constexpr std::array<double, 3> kSwapSigns{1.0, 1.0, 1.0};
  double k, gamma, mu;
  explicit SdsRolling(const ContactModel& c)
      : k(c.rolling_stiffness), gamma(c.rolling_damping), mu(c.rolling_friction) {}
};

// Twisting spring-dashpot-slider on the twist angle psi, rate (w_i - w_j) . n: M = -k_tw psi -
// gamma_tw psi', |M| <= mu_tw |f_n|, torque M n on i and -M n on j. At the limit M takes the sign
// opposite to the twist rate and psi is reset to match (LAMMPS `twisting sds k_tw gamma_tw
// mu_tw`).
struct SdsTwisting {
  static constexpr int kHistory = 1;
  static constexpr std::array<double, 1> kSwapSigns{1.0};
  double k, gamma, mu;
  explicit SdsTwisting(const ContactModel& c)
      : k(c.twisting_stiffness), gamma(c.twisting_damping), mu(c.twisting_friction) {}
};

// The state of one contact (T = double) or of several side by side (a vector of doubles, one
// contact a lane), as ContactGeometry: n, overlap, v_rel, omega_i, omega_j, radii.
template <class T>
struct ContactLanes {
  T nx, ny, nz, overlap, vx, vy, vz, wix, wiy, wiz, wjx, wjy, wjz, radius_i, radius_j;
};

// What a law gives for them, as ContactOutput (the flags: bool, or lane masks).
template <class T>
struct LawLanes {
  using Mask = decltype(T{} > 0.0);
  T fx, fy, fz, tix, tiy, tiz, tjx, tjy, tjz;
  T normal_force, spring_energy, dashpot_power, slip_energy;
  Mask sliding, rolling_slips, twisting_slips;
};

template <class Normal, class Tangential, class Rolling, class Twisting>
struct FrictionalContactLaw {
  static constexpr int kTangentialSlot = 0;
  static constexpr int kRollingSlot = Tangential::kHistory;
  static constexpr int kTwistingSlot = kRollingSlot + Rolling::kHistory;
  // Doubles of history per contact.
  static constexpr int kHistory = kTwistingSlot + Twisting::kHistory;
  static constexpr bool kTorques = kHistory > 0;
  static constexpr std::array<double, kHistory> kSwapSigns =
      contact_detail::concat(Tangential::kSwapSigns, Rolling::kSwapSigns, Twisting::kSwapSigns);

  Normal normal;
  Tangential tangential;
  Rolling rolling;
  Twisting twisting;

  // One step of one touching contact: updates its history (kHistory doubles, ignored when 0)
  // over the step dt and returns the force and torques.
  [[nodiscard, gnu::always_inline]] ContactOutput operator()(const ContactGeometry& g,
                                                             double* history, double dt) const {
    const ContactLanes<double> in{g.n.x(),       g.n.y(),       g.n.z(),       g.overlap,
                                  g.v_rel.x(),   g.v_rel.y(),   g.v_rel.z(),   g.omega_i.x(),
                                  g.omega_i.y(), g.omega_i.z(), g.omega_j.x(), g.omega_j.y(),
                                  g.omega_j.z(), g.radius_i,    g.radius_j};
    const LawLanes<double> o = evaluate(in, history, dt);
    ContactOutput out;
    out.force = Vec3(o.fx, o.fy, o.fz);
    if constexpr (kTorques) {
      out.torque_i = Vec3(o.tix, o.tiy, o.tiz);
      out.torque_j = Vec3(o.tjx, o.tjy, o.tjz);
    }
    out.normal_force = o.normal_force;
    out.sliding = o.sliding;
    out.rolling_slips = o.rolling_slips;
    out.twisting_slips = o.twisting_slips;
    out.spring_energy = o.spring_energy;
    out.dashpot_power = o.dashpot_power;
    out.slip_energy = o.slip_energy;
    return out;
  }

  // The same for T = double (one contact) or a vector of doubles (one contact a lane), history
  // slot s at history[s]; the fields of ContactOutput, torques zero without a law that gives any.
  template <class T>
  [[nodiscard, gnu::always_inline]] LawLanes<T> evaluate(const ContactLanes<T>& g, T* history,
                                                         double dt) const {
    contact_detail::Kinematics<T> c;
    c.nx = g.nx;
    c.ny = g.ny;
    c.nz = g.nz;
    c.delta = g.overlap;
    c.dt = dt;
    const T radi = g.radius_i, radj = g.radius_j;
    c.reff = radi * radj / (radi + radj);
    const T vr1 = g.vx, vr2 = g.vy, vr3 = g.vz;
    c.vnnr = vr1 * c.nx + vr2 * c.ny + vr3 * c.nz;
    const T rate = -c.vnnr;  // d(delta)/dt

    LawLanes<T> out;
    out.slip_energy = T{};
    out.sliding = out.rolling_slips = out.twisting_slips = typename LawLanes<T>::Mask{};
    const T fn = normal.force(c.delta, rate, c.reff);
    out.normal_force = fn;
    out.spring_energy = normal.energy(c.delta, c.reff);
    out.dashpot_power = (fn - normal.elastic(c.delta, c.reff)) * rate;
    c.fncrit = contact_detail::fabs_of(fn);

    T fs[3] = {T{}, T{}, T{}};
    if constexpr (Tangential::kHistory > 0) {
      const T vn1 = c.nx * c.vnnr, vn2 = c.ny * c.vnnr, vn3 = c.nz * c.vnnr;
      const T vt1 = vr1 - vn1, vt2 = vr2 - vn2, vt3 = vr3 - vn3;
      const T wr1 = radi * g.wix + radj * g.wjx;
      const T wr2 = radi * g.wiy + radj * g.wjy;
      const T wr3 = radi * g.wiz + radj * g.wjz;
      c.vtr[0] = vt1 - (c.nz * wr2 - c.ny * wr3);
      c.vtr[1] = vt2 - (c.nx * wr3 - c.nz * wr1);
      c.vtr[2] = vt3 - (c.ny * wr1 - c.nx * wr2);
      T* xi = history + kTangentialSlot;
      const auto& t = tangential;
      out.sliding = contact_detail::plane_spring(c, c.vtr, t.k, t.gamma, t.mu * c.fncrit, xi, fs,
                                                 &out.slip_energy);
      out.spring_energy += 0.5 * t.k * (xi[0] * xi[0] + xi[1] * xi[1] + xi[2] * xi[2]);
      out.dashpot_power +=
          t.gamma * (c.vtr[0] * c.vtr[0] + c.vtr[1] * c.vtr[1] + c.vtr[2] * c.vtr[2]);
    }
    if constexpr (Rolling::kHistory > 0 || Twisting::kHistory > 0) {
      c.relrot[0] = g.wix - g.wjx;
      c.relrot[1] = g.wiy - g.wjy;
      c.relrot[2] = g.wiz - g.wjz;
    }
    T torroll[3] = {T{}, T{}, T{}};
    if constexpr (Rolling::kHistory > 0) {
      const T vrl[3] = {c.reff * (c.relrot[1] * c.nz - c.relrot[2] * c.ny),
                        c.reff * (c.relrot[2] * c.nx - c.relrot[0] * c.nz),
                        c.reff * (c.relrot[0] * c.ny - c.relrot[1] * c.nx)};
      T* xi = history + kRollingSlot;
      const auto& r = rolling;
      T fr[3];
      out.rolling_slips = contact_detail::plane_spring(c, vrl, r.k, r.gamma, r.mu * c.fncrit, xi,
                                                       fr, &out.slip_energy);
      out.spring_energy += 0.5 * r.k * (xi[0] * xi[0] + xi[1] * xi[1] + xi[2] * xi[2]);
      out.dashpot_power += r.gamma * (vrl[0] * vrl[0] + vrl[1] * vrl[1] + vrl[2] * vrl[2]);
      torroll[0] = c.reff * (c.ny * fr[2] - c.nz * fr[1]);
      torroll[1] = c.reff * (c.nz * fr[0] - c.nx * fr[2]);
      torroll[2] = c.reff * (c.nx * fr[1] - c.ny * fr[0]);
    }
    T magtortwist = T{};
    if constexpr (Twisting::kHistory > 0) {
      const T magtwist = c.relrot[0] * c.nx + c.relrot[1] * c.ny + c.relrot[2] * c.nz;
      T& psi = history[kTwistingSlot];
      const auto& w = twisting;
      psi += magtwist * dt;
      const T spring = -w.k * psi - w.gamma * magtwist;
      const T one = T{} + 1.0;
      const T sign = magtwist > 0 ? one : (magtwist < 0 ? -one : T{});
      const T limit = w.mu * c.fncrit;
      const auto slips = contact_detail::fabs_of(spring) > limit;
      const T before = psi * psi;
      psi = slips ? 1.0 / w.k * (limit * sign - w.gamma * magtwist) : psi;
      magtortwist = slips ? -limit * sign : spring;
      out.twisting_slips = slips;
      out.slip_energy += slips ? 0.5 * w.k * (before - psi * psi) : -T{};
      out.dashpot_power += w.gamma * magtwist * magtwist;
      out.spring_energy += 0.5 * w.k * psi * psi;
    }

    out.fx = c.nx * fn + fs[0];
    out.fy = c.ny * fn + fs[1];
    out.fz = c.nz * fn + fs[2];
    if constexpr (kTorques) {
      // n x f_t, with lever arms a - delta/2 to the contact point.
      const T tor1 = c.ny * fs[2] - c.nz * fs[1];
      const T tor2 = c.nz * fs[0] - c.nx * fs[2];
      const T tor3 = c.nx * fs[1] - c.ny * fs[0];
      const T di = radi - 0.5 * c.delta, dj = radj - 0.5 * c.delta;
      out.tix = (-(di * tor1) + magtortwist * c.nx) + torroll[0];
      out.tiy = (-(di * tor2) + magtortwist * c.ny) + torroll[1];
      out.tiz = (-(di * tor3) + magtortwist * c.nz) + torroll[2];
      out.tjx = (-(dj * tor1) - magtortwist * c.nx) - torroll[0];
      out.tjy = (-(dj * tor2) - magtortwist * c.ny) - torroll[1];
      out.tjz = (-(dj * tor3) - magtortwist * c.nz) - torroll[2];
    } else {
      out.tix = out.tiy = out.tiz = out.tjx = out.tjy = out.tjz = T{};
    }
    return out;
  }
};

// The laws of a ContactModel: calls f(law) with the FrictionalContactLaw instantiation that the
// model names (16 in all), built from the material's k, gamma and clipping and the model's
// parameters.
template <class F>
void with_contact_law(const Material& m, const ContactModel& c, F&& f) {
  auto with_twisting = [&](auto normal, auto tangential, auto rolling) {
    if (c.twisting == TwistingLaw::kSds) {
      f(FrictionalContactLaw<decltype(normal), decltype(tangential), decltype(rolling),
                             SdsTwisting>{normal, tangential, rolling, SdsTwisting(c)});
    } else {
      f(FrictionalContactLaw<decltype(normal), decltype(tangential), decltype(rolling), NoLaw>{
          normal, tangential, rolling, NoLaw{}});
    }
  };
  auto with_rolling = [&](auto normal, auto tangential) {
    if (c.rolling == RollingLaw::kSds) {
      with_twisting(normal, tangential, SdsRolling(c));
    } else {
      with_twisting(normal, tangential, NoLaw{});
    }
  };
  auto with_tangential = [&](auto normal) {
    if (c.tangential == TangentialLaw::kLinearHistory) {
      with_rolling(normal, LinearHistoryTangential(m, c));
    } else {
      with_rolling(normal, NoLaw{});
    }
  };
  if (c.normal == NormalLaw::kHertz) {
    with_tangential(HertzNormal(m, c));
  } else {
    with_tangential(LinearNormal(m));
  }
}

}  // namespace demcal::dem
