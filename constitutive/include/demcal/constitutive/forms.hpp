#pragma once
// Volume-fraction dependence of the anisotropy coefficients beta_s, s_max, beta_F, F_max (and of
// the overshoot law's s_overshoot, s_softening, F_overshoot, F_softening): a small
// family of named forms in the reduced volume fraction x = nu / nu_c - 1 (docs/theory.md,
// "Volume-fraction dependence"), chosen by name in the parameter file:
//   "constant":  f(x) = a
//   "linear":    f(x) = a + b x
//   "power":     f(x) = a (x + x0)^b      (x0 >= 0; x0 = 0 is the plain power law a x^b, which
//                                          needs b >= 0; with x0 > 0 any b, so b < 0 is a
//                                          power law that falls with nu, finite at jamming)
//   "exponential": f(x) = a exp(b x)      (keeps the sign of a at every nu: a coefficient that
//                                          falls with nu without crossing zero)
// Forms are evaluated at max(x, 0): below jamming the driver carries no anisotropy, and a form
// never sees a negative argument. The power form with base x + x0 == 0 returns its limit (0 for
// b > 0, a for b == 0) without evaluating pow(0, b), so Jet derivatives stay finite.
#include <array>
#include <cmath>
#include <optional>
#include <span>
#include <string_view>

namespace demcal::constitutive {

enum class FormKind { kConstant, kLinear, kPower, kExponential };

// The most coefficients any form has.
inline constexpr int kMaxFormCoefficients = 3;

// "constant", "linear", "power", "exponential".
std::string_view form_name(FormKind kind);

// The form of that name, or nullopt.
std::optional<FormKind> parse_form_kind(std::string_view name);

// Number of coefficients of a form: constant 1 (a), linear 2 (a, b), power 3 (a, b, x0),
// exponential 2 (a, b).
int form_coefficient_count(FormKind kind);

// Names of the coefficients of a form, in storage order: {"a"}, {"a", "b"}, {"a", "b", "x0"},
// {"a", "b"}.
std::span<const std::string_view> form_coefficient_names(FormKind kind);

// A form with its coefficients; unused coefficients are ignored.
template <typename T>
struct Form {
  FormKind kind = FormKind::kConstant;
  std::array<T, kMaxFormCoefficients> c{};
};

// f(x) for the form `kind` with coefficients c[0..count).
template <typename T>
T evaluate_form(FormKind kind, const std::array<T, kMaxFormCoefficients>& c, const T& x) {
  using std::exp;
  using std::pow;
  const T xc = x < T(0.0) ? T(0.0) : x;
  switch (kind) {
    case FormKind::kConstant:
      return c[0];
    case FormKind::kLinear:
      return c[0] + c[1] * xc;
    case FormKind::kPower: {
      const T base = xc + c[2];
      if (base == T(0.0)) {
        if (c[1] > T(0.0)) {
          return T(0.0) * c[0];
        }
        if (c[1] == T(0.0)) {
          return c[0];
        }
      }
      return c[0] * pow(base, c[1]);
    }
    case FormKind::kExponential:
      return c[0] * exp(c[1] * xc);
  }
  return c[0];
}

template <typename T>
T evaluate_form(const Form<T>& form, const T& x) {
  return evaluate_form(form.kind, form.c, x);
}

// The four nu-dependent coefficients of the anisotropy evolution laws.
template <typename T>
struct AnisotropyCoefficients {
  Form<T> beta_s;  // rate of the stress-ratio law
  Form<T> s_max;   // saturated stress ratio sigma_dev / P
  Form<T> beta_F;  // rate of the fabric law
  Form<T> F_max;   // saturated fabric anisotropy F_dev / tr F
  // The overshoot law of laws.hpp (docs/theory.md, "Overshoot near jamming"), per variable: with
  // stress_overshoot false the stress ratio follows the saturation law and s_overshoot,
  // s_softening are unused (constant 0); likewise for the fabric.
  bool stress_overshoot = false;
  bool fabric_overshoot = false;
  Form<T> s_overshoot;  // excess dy of the target over s_max at the start of shear
  Form<T> s_softening;  // rate k of the target's softening per unit deviatoric strain
  Form<T> F_overshoot;  // the same for the fabric anisotropy
  Form<T> F_softening;
};

}  // namespace demcal::constitutive
