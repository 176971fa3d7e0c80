// Automatic derivatives (ceres::Jet) of every law with respect to every argument, against central
// finite differences; finiteness of the derivatives at and below jamming.
#include <array>
#include <cmath>
#include <string>
#include <vector>

#include <ceres/jet.h>
#include <gtest/gtest.h>

#include "demcal/constitutive/forms.hpp"
#include "demcal/constitutive/laws.hpp"
#include "demcal/constitutive/parameters.hpp"

namespace dc = demcal::constitutive;

namespace {

// Compares the Jet gradient of f at x with central differences, argument by argument.
template <int N, typename F>
void check_gradient(const F& f, const std::array<double, N>& x, const std::string& what) {
  using J = ceres::Jet<double, N>;
  std::array<J, N> xj;
  for (int i = 0; i < N; ++i) xj[i] = J(x[i], i);
  const J y = f(xj);
  EXPECT_NEAR(y.a, f(x), 1e-14 * (1.0 + std::abs(y.a))) << what << ": value";
  for (int i = 0; i < N; ++i) {
    const double h = 1e-6 * std::max(1.0, std::abs(x[i]));
    std::array<double, N> xp = x;
    std::array<double, N> xm = x;
    xp[i] += h;
    xm[i] -= h;
    const double fd = (f(xp) - f(xm)) / (2.0 * h);
    ASSERT_TRUE(std::isfinite(y.v[i])) << what << ": d/dx" << i;
    EXPECT_NEAR(y.v[i], fd, 1e-6 * (1.0 + std::abs(fd))) << what << ": d/dx" << i;
  }
}

// Volume fractions above jamming (nu_c = 0.665) at which derivatives are checked.
constexpr std::array<double, 4> kNu = {0.67, 0.70, 0.75, 0.85};

}  // namespace

TEST(JetDerivatives, CorrectedCoordination) {
  const auto f = [](const auto& a) {
    return dc::corrected_coordination(a[0], a[1], a[2], a[3], a[4]);
  };
  for (const double nu : kNu) {
    check_gradient<5>(f, {nu, 6.0, 8.164, 0.57, 0.665}, "C* at nu = " + std::to_string(nu));
    check_gradient<5>(f, {nu, 5.5, 4.0, 1.3, 0.66}, "C* (alpha > 1) at nu = " + std::to_string(nu));
  }
}

TEST(JetDerivatives, RattlerFraction) {
  const auto f = [](const auto& a) { return dc::rattler_fraction(a[0], a[1], a[2], a[3]); };
  for (const double nu : kNu) {
    check_gradient<4>(f, {nu, 0.13, 15.0, 0.665}, "phi_r at nu = " + std::to_string(nu));
  }
}

TEST(JetDerivatives, Coordination) {
  const auto f = [](const auto& a) { return dc::coordination(a[0], a[1]); };
  check_gradient<2>(f, {8.0, 0.02}, "C");
}

TEST(JetDerivatives, PressureGivenC) {
  const auto f = [](const auto& a) { return dc::pressure(a[0], a[1], a[2], a[3], a[4]); };
  for (const double nu : kNu) {
    check_gradient<5>(f, {nu, 0.039, 0.011, 0.665, 8.0}, "p*(C) at nu = " + std::to_string(nu));
  }
}

TEST(JetDerivatives, PressureComposedEveryIsotropicParameter) {
  const auto f = [](const auto& a) {
    using T = typename std::decay_t<decltype(a)>::value_type;
    const dc::IsotropicCoefficients<T> c{a[1], a[2], a[3], a[4], a[5], a[6], a[7], a[8]};
    return dc::pressure(a[0], c);
  };
  for (const double nu : kNu) {
    check_gradient<9>(f, {nu, 6.0, 8.164, 0.57, 0.665, 0.13, 15.0, 0.039, 0.011},
                      "p* composed at nu = " + std::to_string(nu));
  }
}

TEST(JetDerivatives, Forms) {
  const auto constant = [](const auto& a) {
    using T = typename std::decay_t<decltype(a)>::value_type;
    return dc::evaluate_form<T>(dc::FormKind::kConstant, {a[1], T(0.0), T(0.0)}, a[0]);
  };
  const auto linear = [](const auto& a) {
    using T = typename std::decay_t<decltype(a)>::value_type;
    return dc::evaluate_form<T>(dc::FormKind::kLinear, {a[1], a[2], T(0.0)}, a[0]);
  };
  const auto power = [](const auto& a) {
    using T = typename std::decay_t<decltype(a)>::value_type;
    return dc::evaluate_form<T>(dc::FormKind::kPower, {a[1], a[2], a[3]}, a[0]);
  };
  const auto exponential = [](const auto& a) {
    using T = typename std::decay_t<decltype(a)>::value_type;
    return dc::evaluate_form<T>(dc::FormKind::kExponential, {a[1], a[2], T(0.0)}, a[0]);
  };
  for (const double x : {0.01, 0.15, 0.3}) {
    check_gradient<3>(exponential, {x, 0.25, -3.0}, "exponential form");
    check_gradient<2>(constant, {x, 15.0}, "constant form");
    check_gradient<3>(linear, {x, 0.3, -0.4}, "linear form");
    check_gradient<4>(power, {x, 2.0, 0.6, 0.0}, "power form x0 = 0");
    check_gradient<4>(power, {x, 2.0, -0.5, 0.02}, "power form x0 > 0");
  }
}

TEST(JetDerivatives, EvolutionLaw) {
  const auto rate = [](const auto& a) { return dc::saturation_rate(a[0], a[1], a[2]); };
  const auto closed = [](const auto& a) {
    return dc::saturation_closed_form(a[0], a[1], a[2], a[3]);
  };
  const auto step = [](const auto& a) { return dc::saturation_step(a[0], a[1], a[2], a[3]); };
  check_gradient<3>(rate, {0.1, 15.0, 0.25}, "rate");
  check_gradient<4>(closed, {0.2, 0.0, 15.0, 0.25}, "closed form");
  check_gradient<4>(closed, {0.05, -0.1, 8.0, 0.3}, "closed form from negative y0");
  check_gradient<4>(step, {0.1, 0.01, 15.0, 0.25}, "step, loading");
  check_gradient<4>(step, {0.1, -0.01, 15.0, 0.25}, "step, reversal");
}

TEST(JetDerivatives, AllParametersThroughUnpack) {
  // The value vector of ModelParameters as Jets: the derivative of p* and of the closed-form
  // stress ratio at nu (with nu-dependent forms) with respect to every parameter, against finite
  // differences of the double path through set_values.
  dc::ModelParameters mp;
  mp.set_form(dc::AnisotropyQuantity::kBetaS, dc::FormKind::kLinear, std::vector{20.0, -30.0});
  mp.set_form(dc::AnisotropyQuantity::kSMax, dc::FormKind::kPower, std::vector{0.3, 0.2, 0.01});
  constexpr int kN = 15;  // 8 isotropic + 2 (beta_s) + 3 (s_max) + 1 (beta_F) + 1 (F_max)
  ASSERT_EQ(mp.size(), kN);
  const double nu = 0.74;
  const double e = 0.12;
  const auto eval = [&mp, nu, e](const auto& a) {
    using T = typename std::decay_t<decltype(a)>::value_type;
    const dc::ModelCoefficients<T> m = mp.unpack(a.data());
    const T x = dc::reduced_volume_fraction(T(nu), m.iso.nu_c);
    const T s = dc::saturation_closed_form(T(e), T(0.0), dc::evaluate_form(m.aniso.beta_s, x),
                                           dc::evaluate_form(m.aniso.s_max, x));
    return dc::pressure(T(nu), m.iso) + s;
  };
  std::array<double, kN> x{};
  const auto values = mp.values();
  std::copy(values.begin(), values.end(), x.begin());
  check_gradient<kN>(eval, x, "p* + s through unpack");
}

TEST(JetDerivatives, FiniteAtAndBelowJamming) {
  using J = ceres::Jet<double, 9>;
  const std::array<double, 8> c = {6.0, 8.164, 0.57, 0.665, 0.13, 15.0, 0.039, 0.011};
  for (const double nu : {0.5, 0.665, 0.665 * (1.0 + 1e-15)}) {
    std::array<J, 9> a;
    a[0] = J(nu, 0);
    for (int i = 0; i < 8; ++i) a[i + 1] = J(c[i], i + 1);
    const dc::IsotropicCoefficients<J> co{a[1], a[2], a[3], a[4], a[5], a[6], a[7], a[8]};
    const auto s = dc::evaluate_isotropic(a[0], co);
    for (const J& v : {s.C_star, s.phi_r, s.C, s.p_star}) {
      EXPECT_TRUE(std::isfinite(v.a)) << nu;
      for (int i = 0; i < 9; ++i) EXPECT_TRUE(std::isfinite(v.v[i])) << nu << " d" << i;
    }
  }
  // The power form at base 0 with a fractional exponent.
  using J4 = ceres::Jet<double, 4>;
  const J4 y =
      dc::evaluate_form<J4>(dc::FormKind::kPower, {J4(2.0, 1), J4(0.5, 2), J4(0.0, 3)}, J4(0.0, 0));
  EXPECT_EQ(y.a, 0.0);
  for (int i = 0; i < 4; ++i) EXPECT_TRUE(std::isfinite(y.v[i]));
}
