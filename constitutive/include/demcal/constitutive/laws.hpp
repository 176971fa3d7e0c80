#pragma once
// The constitutive laws of frictionless polydisperse sphere packings above jamming, as pure
// functions templated on the scalar type. They work with double and with ceres::Jet (automatic
// differentiation for calibration): every elementary function is called unqualified after a
// `using std::...` declaration, so argument-dependent lookup finds the Jet overloads, and every
// branch that would evaluate pow(0, alpha) or log(0) is guarded.
//
// Sources: Kumar, Imole, Magnanimo, Luding, "Deformation modes for assemblies of frictionless
// polydisperse spheres" (eqs. 2 and 4), docs/theory.md. Equations, sign conventions and
// limits are written out in docs/theory.md ("Constitutive laws").
//
// Conventions:
// - Compression is positive for stresses and pressures.
// - eps_v = ln(V / V_ref) is negative in compression; the isotropic laws use the volumetric strain
//   measured from the jamming point, -eps_v = ln(nu / nu_c) (positive above jamming).
// - x = nu / nu_c - 1 is the reduced volume fraction. "Jammed" means x > 0; "at jamming" x == 0;
//   "below jamming" x < 0. All tests of the branch are on x as computed in floating point, so the
//   laws agree with each other about which side of jamming a state lies.
//
// Limits below and at jamming (documented in docs/theory.md):
// - Below jamming there is no contact network: C* = 0, phi_r = 1, C = 0, p* = 0.
// - At jamming (x == 0) the laws take their limits from above: C* = C0, phi_r = phi_c,
//   C = C0 (1 - phi_c), p* = 0. For alpha < 1 the derivative of C* with respect to nu and nu_c is
//   infinite from above; the value returned at x == 0 carries zero derivative in those directions
//   (and in alpha and C1, whose derivatives vanish in the limit), never NaN or Inf.
#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>

namespace demcal::constitutive {

// Reduced volume fraction x = nu / nu_c - 1 (x > 0 above jamming).
template <typename T>
T reduced_volume_fraction(const T& nu, const T& nu_c) {
  return nu / nu_c - T(1.0);
}

// Volumetric strain measured from jamming, counted positive in compression:
// -eps_v = ln(nu / nu_c) (docs/theory.md, "Coordination number"; below paper eq. 4). Defined for
// every nu > 0; negative below jamming.
template <typename T>
T compressive_volumetric_strain(const T& nu, const T& nu_c) {
  using std::log;
  return log(nu / nu_c);
}

// Corrected coordination number C* = M4 / N4 (paper eq. 2):
//   C*(nu) = C0 + C1 (nu / nu_c - 1)^alpha        for nu > nu_c,
//   C*(nu_c) = C0 (isostatic limit from above),   C*(nu < nu_c) = 0 (no contacts).
template <typename T>
T corrected_coordination(const T& nu, const T& C0, const T& C1, const T& alpha, const T& nu_c) {
  using std::pow;
  const T x = reduced_volume_fraction(nu, nu_c);
  if (x < T(0.0)) {
    return T(0.0);
  }
  if (x == T(0.0)) {
    return C0;
  }
  return C0 + C1 * pow(x, alpha);
}

// Rattler fraction phi_r = (N - N4) / N (docs/theory.md, "Rattler fraction"; the form of Goncu,
// Duran and Luding, the paper's ref. [2]):
//   phi_r(nu) = phi_c exp(-phi_v (nu / nu_c - 1))  for nu >= nu_c,   phi_r(nu < nu_c) = 1.
template <typename T>
T rattler_fraction(const T& nu, const T& phi_c, const T& phi_v, const T& nu_c) {
  using std::exp;
  const T x = reduced_volume_fraction(nu, nu_c);
  if (x < T(0.0)) {
    return T(1.0);
  }
  return phi_c * exp(-phi_v * x);
}

// Coordination number of the whole packing, C = M4 / N = C* (1 - phi_r) (below paper eq. 4).
// Zero below jamming (C* = 0 there).
template <typename T>
T coordination(const T& C_star, const T& phi_r) {
  return C_star * (T(1.0) - phi_r);
}

// Non-dimensional pressure p* = 2<r>/(3k) tr(sigma) (paper eq. 3) as a function of the volume
// fraction (paper eq. 4), given the coordination number C at that volume fraction:
//   p*(nu) = p0 (nu C / nu_c) (-eps_v) [1 - gamma_p (-eps_v)],   -eps_v = ln(nu / nu_c),
// for nu >= nu_c; p* = 0 below jamming. At nu = nu_c the formula itself gives 0 (and the
// derivatives from above), so only x < 0 is branched.
template <typename T>
T pressure(const T& nu, const T& p0, const T& gamma_p, const T& nu_c, const T& C) {
  const T x = reduced_volume_fraction(nu, nu_c);
  if (x < T(0.0)) {
    return T(0.0);
  }
  const T e = compressive_volumetric_strain(nu, nu_c);
  return p0 * (nu * C / nu_c) * e * (T(1.0) - gamma_p * e);
}

// The coefficients of the isotropic laws (eqs. 2 and 4 and the rattler fraction).
template <typename T>
struct IsotropicCoefficients {
  T C0;       // isostatic coordination number (paper: 6, normally fixed)
  T C1;       // prefactor of the coordination power law (paper: 8.164)
  T alpha;    // exponent of the coordination power law (paper: 0.57)
  T nu_c;     // jamming volume fraction (paper: 0.665)
  T phi_c;    // rattler fraction at jamming (not given in the paper)
  T phi_v;    // decay rate of the rattler fraction (not given in the paper)
  T p0;       // pressure prefactor (paper: 0.039)
  T gamma_p;  // softening coefficient of the pressure law (paper: 0.011)
};

// The isotropic state at one volume fraction: every law evaluated once, consistently.
template <typename T>
struct IsotropicState {
  T C_star;  // corrected coordination number C*
  T phi_r;   // rattler fraction
  T C;       // coordination number C = C* (1 - phi_r)
  T p_star;  // non-dimensional pressure p*
};

template <typename T>
T corrected_coordination(const T& nu, const IsotropicCoefficients<T>& c) {
  return corrected_coordination(nu, c.C0, c.C1, c.alpha, c.nu_c);
}

template <typename T>
T rattler_fraction(const T& nu, const IsotropicCoefficients<T>& c) {
  return rattler_fraction(nu, c.phi_c, c.phi_v, c.nu_c);
}

// p*(nu) with C = C*(nu) (1 - phi_r(nu)) from the same coefficients.
template <typename T>
T pressure(const T& nu, const IsotropicCoefficients<T>& c) {
  const T C = coordination(corrected_coordination(nu, c), rattler_fraction(nu, c));
  return pressure(nu, c.p0, c.gamma_p, c.nu_c, C);
}

template <typename T>
IsotropicState<T> evaluate_isotropic(const T& nu, const IsotropicCoefficients<T>& c) {
  IsotropicState<T> s;
  s.C_star = corrected_coordination(nu, c);
  s.phi_r = rattler_fraction(nu, c);
  s.C = coordination(s.C_star, s.phi_r);
  s.p_star = pressure(nu, c.p0, c.gamma_p, c.nu_c, s.C);
  return s;
}

// ---------------------------------------------------------------------------------------------
// The jamming density of a state (docs/theory.md, "The jamming density of each state"): the nu_c
// at which the fitted law, with every other coefficient of c held, passes through the measured
// value at the state's nu. nullopt where that nu_c is not defined.

// From C* (eq. 2), closed form: nu_c = nu / (1 + ((C* - C0) / C1)^(1/alpha)). Defined for
// C* > C0, C1 > 0, alpha > 0 and finite inputs.
inline std::optional<double> jamming_density_from_coordination(
    double nu, double C_star, const IsotropicCoefficients<double>& c) {
  if (!(std::isfinite(nu) && std::isfinite(C_star) && nu > 0.0 && C_star > c.C0 && c.C1 > 0.0 &&
        c.alpha > 0.0)) {
    return std::nullopt;
  }
  const double x = std::pow((C_star - c.C0) / c.C1, 1.0 / c.alpha);
  return std::isfinite(x) ? std::optional<double>(nu / (1.0 + x)) : std::nullopt;
}

// From p* (eq. 4 with C = C*(1 - phi_r)), by bisection. On the bracket nu_c in [L, nu), with
// L = nu max(1/2, exp(-1 / (2 gamma_p))) (the second term for gamma_p > 0 only), p*(nu; nu_c)
// falls strictly from p*(nu; L) to 0 as nu_c rises (-eps_v = ln(nu / nu_c) stays below the
// maximum of e (1 - gamma_p e), at e = 1 / (2 gamma_p), and C*, 1 - phi_r and 1 / nu_c all fall),
// so the root is unique when 0 < p* < p*(nu; L); otherwise nullopt. Accurate to a few ulp of nu.
inline std::optional<double> jamming_density_from_pressure(double nu, double p_star,
                                                           const IsotropicCoefficients<double>& c) {
  if (!(std::isfinite(nu) && std::isfinite(p_star) && nu > 0.0 && nu < 1.0 && p_star > 0.0)) {
    return std::nullopt;
  }
  double lo = 0.5 * nu;
  if (c.gamma_p > 0.0) {
    lo = std::max(lo, nu * std::exp(-0.5 / c.gamma_p));
  }
  auto p_at = [&](double nu_c) {
    IsotropicCoefficients<double> k = c;
    k.nu_c = nu_c;
    return pressure(nu, k);
  };
  if (!(p_star < p_at(lo))) {
    return std::nullopt;
  }
  double hi = nu;  // p*(nu; nu) = 0 < p_star
  for (int i = 0; i < 200 && hi - lo > 4.0 * std::numeric_limits<double>::epsilon() * nu; ++i) {
    const double mid = 0.5 * (lo + hi);
    (p_at(mid) > p_star ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

// ---------------------------------------------------------------------------------------------
// The jamming density as a state variable (docs/theory.md, "Evolution of the jamming density").
// Over a strain increment with volumetric part d eps_v (negative in compression) and deviatoric
// magnitude |d eps_dev| (eq. 7 of the increment),
//   d nu_c = beta_v (nu_v - nu_c) |d eps_v| + beta_d (nu_d(nu) - nu_c) |d eps_dev|,
//   nu_v = nu_c_compression for d eps_v < 0, nu_c_decompression for d eps_v > 0,
//   nu_d(nu) = nu_c_shear - delta_shear exp(-k_shear x0),  x0 = max(nu / nu_c0 - 1, 0),
// with nu_c0 the jamming density at the start of a path (isotropic nu_c).
template <typename T>
struct JammingCoefficients {
  T nu_c0;               // start of a path (the isotropic nu_c)
  T nu_c_compression;    // target under isotropic compression
  T nu_c_decompression;  // target under isotropic decompression
  T beta_v;              // rate per unit volumetric strain
  T beta_d;              // rate per unit deviatoric strain
  T nu_c_shear;          // shear target far above jamming
  T delta_shear;         // how far below nu_c_shear the shear target lies at x0 = 0
  T k_shear;             // decay of that offset with x0
};

// The shear target nu_d(nu).
template <typename T>
T jamming_shear_target(const T& nu, const JammingCoefficients<T>& c) {
  using std::exp;
  using std::max;
  const T x0 = max(nu / c.nu_c0 - T(1.0), T(0.0));
  return c.nu_c_shear - c.delta_shear * exp(-c.k_shear * x0);
}

// Exact update of nu_c over one increment at targets frozen at nu_mid (the law is linear in
// nu_c): with k = beta_v |d eps_v| + beta_d |d eps_dev| and the weighted target
// t = (beta_v |d eps_v| nu_v + beta_d |d eps_dev| nu_d) / k,  nu_c_new = t + (nu_c - t) exp(-k).
// No change when k = 0. Composing steps of one kind reproduces the closed form
// nu_c = t + (nu_c0 - t) exp(-beta e) of a monotonic path exactly.
template <typename T>
T jamming_step(const T& nu_c, const T& d_eps_v, const T& d_eps_dev_abs, const T& nu_mid,
               const JammingCoefficients<T>& c) {
  using std::abs;
  using std::exp;
  const T wv = c.beta_v * abs(d_eps_v);
  const T wd = c.beta_d * abs(d_eps_dev_abs);
  const T k = wv + wd;
  if (!(k > T(0.0))) {
    return nu_c;
  }
  const T nu_v = d_eps_v < T(0.0) ? c.nu_c_compression : c.nu_c_decompression;
  const T target = (wv * nu_v + wd * jamming_shear_target(nu_mid, c)) / k;
  return target + (nu_c - target) * exp(-k);
}

// ---------------------------------------------------------------------------------------------
// Evolution of the deviatoric anisotropies under deviatoric strain (docs/theory.md, "Default
// parameters"). One saturation law serves the stress ratio s = sigma_dev / P and the fabric
// anisotropy F_d = F_dev / tr F:
//   dy/d(eps_dev) = beta (y_max - y),   y(e) = y_max - (y_max - y0) exp(-beta e),
// with y = s (beta = beta_s, y_max = s_max) or y = F_d (beta = beta_F, y_max = F_max). Both are
// signed: positive along the reference loading direction. A deviatoric strain increment of the
// opposite sign (a reversal) drives y toward -y_max.

// Right-hand side of the saturation law for loading along the reference direction.
template <typename T>
T saturation_rate(const T& y, const T& beta, const T& y_max) {
  return beta * (y_max - y);
}

// Closed-form solution for monotonic loading by a deviatoric strain e >= 0 from y0.
template <typename T>
T saturation_closed_form(const T& e, const T& y0, const T& beta, const T& y_max) {
  using std::exp;
  return y_max - (y_max - y0) * exp(-beta * e);
}

// Exact update of y over a signed deviatoric strain increment de at fixed beta, y_max: the
// target is +y_max for de >= 0 and -y_max for de < 0, and
//   y_new = target + (y - target) exp(-beta |de|).
// For de >= 0 this is saturation_closed_form(de, y, beta, y_max); composing steps of one sign at
// fixed coefficients reproduces the closed form exactly.
template <typename T>
T saturation_step(const T& y, const T& de, const T& beta, const T& y_max) {
  using std::exp;
  if (de < T(0.0)) {
    const T target = -y_max;
    return target + (y - target) * exp(beta * de);
  }
  return y_max + (y - y_max) * exp(-beta * de);
}

// ---------------------------------------------------------------------------------------------
// The overshoot law (docs/theory.md, "Overshoot near jamming"): the same rate equation with a
// target that softens with the accumulated deviatoric strain w (w = e on a monotonic path),
//   dy/d(eps_dev) = beta (y_t(w) - y),   y_t(w) = y_max + dy exp(-k w),
// so y rises toward y_max + dy, peaks and settles at y_max (for dy > 0). dy = 0 is the saturation
// law. Closed form from y0 at w = 0 (any beta, k; the bracket is finite at beta == k):
//   y(e) = y_max + (y0 - y_max) exp(-beta e) + beta dy e exp(-k e) Phi((beta - k) e),
//   Phi(z) = (1 - exp(-z)) / z,   Phi(0) = 1.

// Phi(z) = (1 - exp(-z)) / z, by its series near z = 0 (error below 1e-18 for |z| < 1e-3).
template <typename T>
T overshoot_phi(const T& z) {
  using std::abs;
  using std::expm1;
  if (abs(z) < T(1e-3)) {
    return T(1.0) - z * (T(0.5) - z * (T(1.0 / 6.0) - z * (T(1.0 / 24.0) - z * T(1.0 / 120.0))));
  }
  return -expm1(-z) / z;
}

// Closed-form solution of the overshoot law for monotonic loading by e >= 0 from y0 at w = 0.
template <typename T>
T overshoot_closed_form(const T& e, const T& y0, const T& beta, const T& y_max, const T& dy,
                        const T& k) {
  using std::exp;
  return y_max + (y0 - y_max) * exp(-beta * e) +
         beta * dy * e * exp(-k * e) * overshoot_phi((beta - k) * e);
}

// Exact update of y over a signed deviatoric strain increment de from the state (y, w) at fixed
// coefficients; the caller advances w by |de|. The target's softening part is
// h = dy exp(-k w) at the start of the step. The target is +(y_max + h exp(-k w')) for de >= 0 and
// -(y_max + h exp(-k w')) for de < 0 (w' the strain since the step's start): a reversal drives y
// toward the opposite target with the softening already accumulated, it does not restart it.
// Composing steps at fixed coefficients reproduces overshoot_closed_form exactly (the law is
// autonomous in (y, w)).
template <typename T>
T overshoot_step(const T& y, const T& w, const T& de, const T& beta, const T& y_max, const T& dy,
                 const T& k) {
  using std::exp;
  const T h = dy * exp(-k * w);
  if (de < T(0.0)) {
    return -overshoot_closed_form(-de, -y, beta, y_max, h, k);
  }
  return overshoot_closed_form(de, y, beta, y_max, h, k);
}

}  // namespace demcal::constitutive
