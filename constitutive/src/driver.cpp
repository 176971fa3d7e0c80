#include "demcal/constitutive/driver.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <ostream>
#include <stdexcept>

#include "demcal/common/number_format.hpp"
#include "demcal/constitutive/forms.hpp"
#include "demcal/constitutive/laws.hpp"

namespace demcal::constitutive {

namespace {

using common::shortest_number;  // the CSV's numbers, and the messages' (the value as given)

constexpr std::array<std::string_view, 17> kColumns = {"step",
                                                       "segment",
                                                       "nu",
                                                       "eps_xx",
                                                       "eps_yy",
                                                       "eps_zz",
                                                       "eps_v",
                                                       "eps_dev",
                                                       "eps_dev_signed",
                                                       "p_star",
                                                       "sigma_dev_star",
                                                       "s",
                                                       "C_star",
                                                       "phi_r",
                                                       "C",
                                                       "F_d",
                                                       "nu_c"};

Vector3 deviator(const Vector3& a) {
  const double m = (a[0] + a[1] + a[2]) / 3.0;
  return {a[0] - m, a[1] - m, a[2] - m};
}

// <a, b>_dev = (3/2) dev(a) . dev(b); <a, a>_dev is the square of the eq. 7 invariant.
double dev_dot(const Vector3& a, const Vector3& b) {
  const Vector3 da = deviator(a);
  const Vector3 db = deviator(b);
  return 1.5 * (da[0] * db[0] + da[1] * db[1] + da[2] * db[2]);
}

bool all_finite(const Vector3& v) {
  return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]);
}

}  // namespace

Vector3 mode_direction(Mode mode) {
  switch (mode) {
    case Mode::kIso:
      return {1.0, 1.0, 1.0};
    case Mode::kUni:
      return {0.0, 0.0, 1.0};
    case Mode::kD2:
      return {-1.0, 0.0, 1.0};
    case Mode::kD3:
      return {-0.5, -0.5, 1.0};
  }
  return {0.0, 0.0, 0.0};
}

std::optional<Mode> parse_mode(std::string_view name) {
  std::string lower(name);
  std::transform(lower.begin(), lower.end(), lower.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (lower == "iso") {
    return Mode::kIso;
  }
  if (lower == "uni") {
    return Mode::kUni;
  }
  if (lower == "d2") {
    return Mode::kD2;
  }
  if (lower == "d3") {
    return Mode::kD3;
  }
  return std::nullopt;
}

std::string_view mode_name(Mode mode) {
  switch (mode) {
    case Mode::kIso:
      return "iso";
    case Mode::kUni:
      return "uni";
    case Mode::kD2:
      return "d2";
    case Mode::kD3:
      return "d3";
  }
  return "iso";
}

double volumetric_rate(const Vector3& d) {
  return -(d[0] + d[1] + d[2]);
}

double deviatoric_norm(const Vector3& d) {
  return std::sqrt(std::max(0.0, dev_dot(d, d)));
}

StrainSegment segment_to_volume_fraction(const Vector3& d, double nu_from, double nu_to,
                                         std::string label) {
  if (!all_finite(d)) {
    throw std::invalid_argument("segment direction must be finite");
  }
  if (!(nu_from > 0.0 && nu_from < 1.0)) {
    throw std::invalid_argument("start volume fraction " + shortest_number(nu_from) +
                                " must lie in (0, 1)");
  }
  if (!(nu_to > 0.0 && nu_to < 1.0)) {
    throw std::invalid_argument("target volume fraction " + shortest_number(nu_to) +
                                " must lie in (0, 1)");
  }
  const double sum = d[0] + d[1] + d[2];
  if (std::abs(sum) < 1e-12 * std::max(1.0, deviatoric_norm(d))) {
    throw std::invalid_argument(
        "a volume-conserving direction cannot reach a target volume fraction");
  }
  // nu = nu_from exp(-d eps_v) = nu_from exp(sum e)
  return StrainSegment{d, std::log(nu_to / nu_from) / sum, std::move(label)};
}

StrainSegment segment_by_deviatoric_strain(const Vector3& d, double eps_dev, std::string label) {
  if (!all_finite(d) || !std::isfinite(eps_dev)) {
    throw std::invalid_argument("segment direction and deviatoric strain must be finite");
  }
  const double n = deviatoric_norm(d);
  if (!(n > 1e-12)) {
    throw std::invalid_argument(
        "a direction without deviatoric part cannot reach a target eps_dev");
  }
  return StrainSegment{d, eps_dev / n, std::move(label)};
}

bool DriverOptions::is_valid(std::string* error) const {
  auto fail = [error](const std::string& msg) {
    if (error != nullptr) {
      *error = msg;
    }
    return false;
  };
  if (!(nu0 > 0.0 && nu0 < 1.0)) {
    return fail("nu0 = " + shortest_number(nu0) + ": must lie in (0, 1)");
  }
  if (!(max_strain_increment > 0.0 && max_strain_increment <= 0.1)) {
    return fail("max_strain_increment = " + shortest_number(max_strain_increment) +
                ": must lie in (0, 0.1]");
  }
  if (!all_finite(reference_direction)) {
    return fail("reference_direction must be finite");
  }
  const bool zero = reference_direction == Vector3{0.0, 0.0, 0.0};
  if (!zero && !(deviatoric_norm(reference_direction) > 0.0)) {
    return fail("reference_direction has no deviatoric part (it must not be isotropic)");
  }
  if (!std::isfinite(s0)) {
    return fail("s0 must be finite");
  }
  if (!std::isfinite(F0)) {
    return fail("F0 must be finite");
  }
  if (nu_c0 && !(*nu_c0 > 0.0 && *nu_c0 < 1.0)) {
    return fail("nu_c0 = " + shortest_number(*nu_c0) + ": must lie in (0, 1)");
  }
  return true;
}

namespace {

// The variables integrated along the path (constant under the constant law: nu_c).
struct PathState {
  Vector3 eps{0.0, 0.0, 0.0};
  double eps_dev_signed = 0.0;
  double s = 0.0;
  double F = 0.0;
  // Deviatoric strain accumulated since the contact network formed: the softening variable of
  // the overshoot law (overshoot_step), reset with s and F_d below jamming.
  double w = 0.0;
  double nu_c = 0.0;  // the jamming density, a state variable
};

// Throws std::invalid_argument for parameters, options or a segment that the driver refuses.
void check_inputs(const ModelParameters& params, std::span<const StrainSegment> path,
                  const DriverOptions& options) {
  std::string error;
  if (!params.is_valid(&error)) {
    throw std::invalid_argument(error);
  }
  if (!options.is_valid(&error)) {
    throw std::invalid_argument(error);
  }
  for (std::size_t i = 0; i < path.size(); ++i) {
    if (!all_finite(path[i].direction) || !std::isfinite(path[i].magnitude)) {
      throw std::invalid_argument("segment " + std::to_string(i) +
                                  ": direction and magnitude must be finite");
    }
  }
}

// The unit deviatoric reference direction: the given one, or the first segment with a
// deviatoric part, signed by its magnitude, or (a purely isotropic path) the D3 direction, which
// then never matters.
Vector3 unit_reference_direction(const Vector3& given, std::span<const StrainSegment> path) {
  Vector3 ref = given;
  if (ref == Vector3{0.0, 0.0, 0.0}) {
    ref = mode_direction(Mode::kD3);
    for (const auto& seg : path) {
      if (seg.magnitude != 0.0 && deviatoric_norm(seg.direction) > 1e-12) {
        const double sign = seg.magnitude > 0.0 ? 1.0 : -1.0;
        ref = {sign * seg.direction[0], sign * seg.direction[1], sign * seg.direction[2]};
        break;
      }
    }
  }
  const Vector3 dref = deviator(ref);
  const double nref = deviatoric_norm(ref);
  return {dref[0] / nref, dref[1] / nref, dref[2] / nref};
}

// The sample of the state after `step` steps (segment -1 for the start).
PointSample sample_of(const PathState& st, const ModelCoefficients<double>& m, double nu0, int step,
                      int segment) {
  PointSample p;
  p.step = step;
  p.segment = segment;
  p.eps = st.eps;
  p.eps_v = st.eps[0] + st.eps[1] + st.eps[2];
  p.nu = nu0 * std::exp(-p.eps_v);
  p.eps_dev = deviatoric_norm(st.eps);
  p.eps_dev_signed = st.eps_dev_signed;
  IsotropicCoefficients<double> c = m.iso;
  c.nu_c = st.nu_c;
  const IsotropicState<double> iso = evaluate_isotropic(p.nu, c);
  p.nu_c = st.nu_c;
  p.p_star = iso.p_star;
  p.C_star = iso.C_star;
  p.phi_r = iso.phi_r;
  p.C = iso.C;
  p.s = st.s;
  p.F_d = st.F;
  p.sigma_dev_star = std::abs(st.s) * iso.p_star;
  return p;
}

// The anisotropy laws over one step of deviatoric increment de_dev at x = nu_mid / nu_c - 1:
// the saturation law unless the parameters set the overshoot law (then dy = 0 would agree with
// it to rounding; the branch keeps old parameter sets bit for bit).
void advance_anisotropy(PathState& st, const AnisotropyCoefficients<double>& a, double x,
                        double de_dev) {
  auto advance = [&](double y, bool overshoot, const Form<double>& beta, const Form<double>& y_max,
                     const Form<double>& dy, const Form<double>& softening) {
    return overshoot
               ? overshoot_step(y, st.w, de_dev, evaluate_form(beta, x), evaluate_form(y_max, x),
                                evaluate_form(dy, x), evaluate_form(softening, x))
               : saturation_step(y, de_dev, evaluate_form(beta, x), evaluate_form(y_max, x));
  };
  st.s = advance(st.s, a.stress_overshoot, a.beta_s, a.s_max, a.s_overshoot, a.s_softening);
  st.F = advance(st.F, a.fabric_overshoot, a.beta_F, a.F_max, a.F_overshoot, a.F_softening);
  st.w += std::abs(de_dev);
}

// Integrates segment `si` in steps of at most max_strain_increment, one sample per step.
void integrate_segment(const StrainSegment& seg, std::size_t si, const ModelCoefficients<double>& m,
                       const DriverOptions& options, PathState& st, int& step, Prediction& out) {
  const Vector3& n = out.reference_direction;
  const Vector3& d = seg.direction;
  const double dmax = std::max({std::abs(d[0]), std::abs(d[1]), std::abs(d[2])});
  if (seg.magnitude == 0.0 || dmax == 0.0) {
    return;
  }
  const double total = std::abs(seg.magnitude) * dmax;
  const auto nsteps =
      static_cast<long>(std::max(1.0, std::ceil(total / options.max_strain_increment - 1e-9)));
  if (nsteps > 10000000L) {
    throw std::invalid_argument("segment " + std::to_string(si) + " needs " +
                                std::to_string(nsteps) +
                                " steps; raise max_strain_increment or shorten the segment");
  }
  const double de = seg.magnitude / static_cast<double>(nsteps);
  // Compression-positive increment per step, and its deviatoric projection on n_ref.
  const Vector3 inc = {d[0] * de, d[1] * de, d[2] * de};
  const double de_dev = dev_dot(inc, n);
  const double inc_norm = deviatoric_norm(inc);
  if (inc_norm > 0.0) {
    // Orthogonal part computed directly (not as sqrt(|inc|^2 - de_dev^2), which cancels).
    const Vector3 off = {inc[0] - de_dev * n[0], inc[1] - de_dev * n[1], inc[2] - de_dev * n[2]};
    out.max_off_axis_fraction =
        std::max(out.max_off_axis_fraction, deviatoric_norm(off) / inc_norm);
  }
  auto reduced = [&st](double nu) { return reduced_volume_fraction(nu, st.nu_c); };
  const Vector3 eps_start = st.eps;
  const double eps_dev_signed_start = st.eps_dev_signed;
  for (long k = 0; k < nsteps; ++k) {
    const double eps_v_old = st.eps[0] + st.eps[1] + st.eps[2];
    // Strains from the segment start plus (k + 1) increments, so long segments do not drift.
    const auto kk = static_cast<double>(k + 1);
    for (int i = 0; i < 3; ++i) {
      st.eps[i] = eps_start[i] - kk * inc[i];
    }
    const double eps_v_new = st.eps[0] + st.eps[1] + st.eps[2];
    const double nu_new = options.nu0 * std::exp(-eps_v_new);
    if (!(nu_new < 1.0)) {
      throw std::invalid_argument("segment " + std::to_string(si) +
                                  (seg.label.empty() ? "" : " (" + seg.label + ")") +
                                  ": the volume fraction reaches " + shortest_number(nu_new) +
                                  " >= 1; the laws are defined for nu < 1");
    }
    const double nu_mid = options.nu0 * std::exp(-0.5 * (eps_v_old + eps_v_new));
    st.eps_dev_signed = eps_dev_signed_start + kk * de_dev;
    st.nu_c = jamming_step(st.nu_c, eps_v_new - eps_v_old, inc_norm, nu_mid, m.jamming);
    if (!(reduced(nu_new) > 0.0)) {
      st.s = 0.0;
      st.F = 0.0;
      st.w = 0.0;
    } else {
      advance_anisotropy(st, m.aniso, std::max(0.0, reduced(nu_mid)), de_dev);
    }
    ++step;
    out.samples.push_back(sample_of(st, m, options.nu0, step, static_cast<int>(si)));
  }
}

}  // namespace

Prediction predict(const ModelParameters& params, std::span<const StrainSegment> path,
                   const DriverOptions& options) {
  check_inputs(params, path, options);
  const ModelCoefficients<double> m = params.coefficients();
  PathState st;
  st.nu_c = options.nu_c0.value_or(m.iso.nu_c);
  Prediction out;
  out.reference_direction = unit_reference_direction(options.reference_direction, path);
  const bool jammed0 = reduced_volume_fraction(options.nu0, st.nu_c) > 0.0;
  st.s = jammed0 ? options.s0 : 0.0;
  st.F = jammed0 ? options.F0 : 0.0;
  int step = 0;
  out.samples.push_back(sample_of(st, m, options.nu0, step, -1));
  for (std::size_t si = 0; si < path.size(); ++si) {
    out.segment_labels.push_back(path[si].label);
    integrate_segment(path[si], si, m, options, st, step, out);
  }
  return out;
}

std::span<const std::string_view> csv_columns() {
  return kColumns;
}

void write_csv(std::ostream& os, const Prediction& prediction) {
  for (std::size_t i = 0; i < kColumns.size(); ++i) {
    os << (i ? "," : "") << kColumns[i];
  }
  os << "\n";
  for (const PointSample& p : prediction.samples) {
    os << p.step << ',' << p.segment << ',' << shortest_number(p.nu) << ','
       << shortest_number(p.eps[0]) << ',' << shortest_number(p.eps[1]) << ','
       << shortest_number(p.eps[2]) << ',' << shortest_number(p.eps_v) << ','
       << shortest_number(p.eps_dev) << ',' << shortest_number(p.eps_dev_signed) << ','
       << shortest_number(p.p_star) << ',' << shortest_number(p.sigma_dev_star) << ','
       << shortest_number(p.s) << ',' << shortest_number(p.C_star) << ','
       << shortest_number(p.phi_r) << ',' << shortest_number(p.C) << ',' << shortest_number(p.F_d)
       << ',' << shortest_number(p.nu_c) << '\n';
  }
}

}  // namespace demcal::constitutive
