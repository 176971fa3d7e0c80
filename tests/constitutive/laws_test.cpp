// The isotropic laws and the nu-dependent forms against values computed independently, their
// limits at and below jamming, and their monotonicity above jamming.
#include <array>
#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "demcal/constitutive/forms.hpp"
#include "demcal/constitutive/laws.hpp"
#include "demcal/constitutive/parameters.hpp"

namespace dc = demcal::constitutive;

namespace {

// The paper's coefficients (eqs. 2, 4) with phi_c = 0.13, phi_v = 15.
dc::IsotropicCoefficients<double> paper() {
  return {6.0, 8.164, 0.57, 0.665, 0.13, 15.0, 0.039, 0.011};
}

struct Row {
  double nu, C_star, phi_r, C, p_star;
};

// Computed with Python 3 (float = IEEE double), independently of this code:
//   import math
//   C0,C1,al,nc,pc,pv,p0,gp = 6.0,8.164,0.57,0.665,0.13,15.0,0.039,0.011
//   x = nu/nc - 1;  Cs = C0 + C1*x**al;  pr = pc*math.exp(-pv*x);  C = Cs*(1-pr)
//   e = math.log(nu/nc);  p = p0*(nu*C/nc)*e*(1-gp*e)
//   print(f"{nu}, {Cs:.17g}, {pr:.17g}, {C:.17g}, {p:.17g}")
constexpr std::array<Row, 5> kTable = {{
    {0.666, 6.2008605549349154, 0.12710049331199219, 5.4127281194438144, 0.000317671495391635},
    {0.70, 7.5240999312829961, 0.059030884098485406, 7.0799456602940074, 0.014900004851832505},
    {0.75, 8.5273386901413222, 0.01911056297208874, 8.3643764471190476, 0.044195541684235645},
    {0.82, 9.5594567980978962, 0.0039404457402412588, 9.5217882772788105, 0.095717898065827506},
    {0.90, 10.5123558332389, 0.00064841949111716431, 10.505539416819069, 0.16723831918178658},
}};

void expect_rel(double actual, double expected, double rel) {
  EXPECT_NEAR(actual, expected, rel * std::abs(expected)) << "expected " << expected;
}

}  // namespace

TEST(IsotropicLaws, MatchIndependentTable) {
  const auto c = paper();
  for (const Row& r : kTable) {
    SCOPED_TRACE(r.nu);
    expect_rel(dc::corrected_coordination(r.nu, c.C0, c.C1, c.alpha, c.nu_c), r.C_star, 1e-13);
    expect_rel(dc::rattler_fraction(r.nu, c.phi_c, c.phi_v, c.nu_c), r.phi_r, 1e-13);
    const auto s = dc::evaluate_isotropic(r.nu, c);
    expect_rel(s.C_star, r.C_star, 1e-13);
    expect_rel(s.phi_r, r.phi_r, 1e-13);
    expect_rel(s.C, r.C, 1e-13);
    expect_rel(s.p_star, r.p_star, 1e-12);
    expect_rel(dc::pressure(r.nu, c), r.p_star, 1e-12);
    expect_rel(dc::pressure(r.nu, c.p0, c.gamma_p, c.nu_c, r.C), r.p_star, 1e-12);
  }
}

TEST(IsotropicLaws, DefaultsAreThePaperValues) {
  const dc::ModelParameters p;
  EXPECT_EQ(p.value("C0"), 6.0);
  EXPECT_TRUE(p.at("C0").fixed);
  EXPECT_EQ(p.value("C1"), 8.164);
  EXPECT_EQ(p.value("alpha"), 0.57);
  EXPECT_EQ(p.value("nu_c"), 0.665);
  EXPECT_EQ(p.value("p0"), 0.039);
  EXPECT_EQ(p.value("gamma_p"), 0.011);
  EXPECT_EQ(p.value("phi_c"), 0.13);
  EXPECT_EQ(p.value("phi_v"), 15.0);
  std::string error;
  EXPECT_TRUE(p.is_valid(&error)) << error;
}

TEST(IsotropicLaws, LimitsAtJamming) {
  const auto c = paper();
  const auto s = dc::evaluate_isotropic(c.nu_c, c);
  EXPECT_EQ(s.C_star, c.C0);
  EXPECT_EQ(s.phi_r, c.phi_c);
  EXPECT_DOUBLE_EQ(s.C, c.C0 * (1.0 - c.phi_c));
  EXPECT_EQ(s.p_star, 0.0);
}

TEST(IsotropicLaws, LimitsBelowJamming) {
  const auto c = paper();
  for (const double nu : {0.3, 0.6, 0.66, std::nextafter(0.665, 0.0)}) {
    SCOPED_TRACE(nu);
    const auto s = dc::evaluate_isotropic(nu, c);
    EXPECT_EQ(s.C_star, 0.0);
    EXPECT_EQ(s.phi_r, 1.0);
    EXPECT_EQ(s.C, 0.0);
    EXPECT_EQ(s.p_star, 0.0);
  }
}

TEST(IsotropicLaws, JustAboveJammingIsContinuousFromAbove) {
  const auto c = paper();
  const double nu = c.nu_c * (1.0 + 1e-12);
  const auto s = dc::evaluate_isotropic(nu, c);
  EXPECT_NEAR(s.C_star, c.C0, 1e-5);  // C1 x^alpha with x = 1e-12
  EXPECT_NEAR(s.phi_r, c.phi_c, 1e-10);
  EXPECT_GT(s.p_star, 0.0);
  EXPECT_LT(s.p_star, 1e-11);
}

TEST(IsotropicLaws, MonotonicAboveJamming) {
  const auto c = paper();
  auto prev = dc::evaluate_isotropic(c.nu_c, c);
  for (int i = 1; i <= 400; ++i) {
    const double nu = c.nu_c + (0.95 - c.nu_c) * i / 400.0;
    const auto s = dc::evaluate_isotropic(nu, c);
    EXPECT_GT(s.C_star, prev.C_star) << nu;
    EXPECT_LT(s.phi_r, prev.phi_r) << nu;
    EXPECT_GT(s.C, prev.C) << nu;
    EXPECT_GT(s.p_star, prev.p_star) << nu;
    prev = s;
  }
}

TEST(IsotropicLaws, CompressiveVolumetricStrainSign) {
  EXPECT_GT(dc::compressive_volumetric_strain(0.7, 0.665), 0.0);
  EXPECT_LT(dc::compressive_volumetric_strain(0.6, 0.665), 0.0);
  EXPECT_NEAR(dc::compressive_volumetric_strain(0.665 * std::exp(0.1), 0.665), 0.1, 1e-15);
}

TEST(Forms, MatchIndependentValues) {
  // Python: 0.3-0.5*0.2, 1.5*(0.2)**0.7, 2*(0.21)**-0.5, 0.2*math.exp(-3.0*0.25)
  EXPECT_DOUBLE_EQ(dc::evaluate_form<double>(dc::FormKind::kConstant, {0.25, 0.0, 0.0}, 0.2), 0.25);
  EXPECT_DOUBLE_EQ(dc::evaluate_form<double>(dc::FormKind::kLinear, {0.3, -0.5, 0.0}, 0.2),
                   0.19999999999999998);
  EXPECT_DOUBLE_EQ(dc::evaluate_form<double>(dc::FormKind::kPower, {1.5, 0.7, 0.0}, 0.2),
                   0.4861969790078288);
  EXPECT_DOUBLE_EQ(dc::evaluate_form<double>(dc::FormKind::kPower, {2.0, -0.5, 0.01}, 0.2),
                   4.364357804719848);
  EXPECT_DOUBLE_EQ(dc::evaluate_form<double>(dc::FormKind::kExponential, {0.2, -3.0, 0.0}, 0.25),
                   0.09447331054820295);
}

TEST(Forms, ClampBelowJammingAndPowerLimitAtZero) {
  // Negative x is evaluated at x = 0.
  EXPECT_EQ(dc::evaluate_form<double>(dc::FormKind::kLinear, {0.3, -0.5, 0.0}, -0.1), 0.3);
  EXPECT_EQ(dc::evaluate_form<double>(dc::FormKind::kPower, {1.5, 0.7, 0.0}, 0.0), 0.0);
  EXPECT_EQ(dc::evaluate_form<double>(dc::FormKind::kPower, {1.5, 0.0, 0.0}, 0.0), 1.5);
  EXPECT_EQ(dc::evaluate_form<double>(dc::FormKind::kPower, {1.5, 0.7, 0.0}, -0.3), 0.0);
  EXPECT_EQ(dc::evaluate_form<double>(dc::FormKind::kExponential, {0.2, -3.0, 0.0}, -0.3), 0.2);
}

TEST(Forms, Names) {
  for (const auto kind : {dc::FormKind::kConstant, dc::FormKind::kLinear, dc::FormKind::kPower,
                          dc::FormKind::kExponential}) {
    EXPECT_EQ(dc::parse_form_kind(dc::form_name(kind)), kind);
  }
  EXPECT_EQ(dc::form_name(dc::FormKind::kExponential), "exponential");
  EXPECT_FALSE(dc::parse_form_kind("logistic").has_value());
  EXPECT_EQ(dc::form_coefficient_count(dc::FormKind::kExponential), 2);
  EXPECT_EQ(dc::form_coefficient_count(dc::FormKind::kConstant), 1);
  EXPECT_EQ(dc::form_coefficient_count(dc::FormKind::kLinear), 2);
  EXPECT_EQ(dc::form_coefficient_count(dc::FormKind::kPower), 3);
}

// A power form falls with nu when b < 0; it is admissible exactly where it is finite on the whole
// jammed domain x in [0, 1/nu_c - 1]: x0 > 0 and no overflow at jamming.
TEST(Forms, AFallingPowerLawIsAdmissibleWhereItIsFinite) {
  const auto valid = [](double a, double b, double x0, std::string* why) {
    dc::ModelParameters mp;
    mp.set_form(dc::AnisotropyQuantity::kBetaS, dc::FormKind::kPower, std::vector{a, b, x0});
    return mp.is_valid(why);
  };
  std::string why;
  EXPECT_TRUE(valid(4.0, -0.8, 0.05, &why)) << why;
  // Python: 4 * 0.05**-0.8, 4 * (1/0.665 - 1 + 0.05)**-0.8
  EXPECT_DOUBLE_EQ(dc::evaluate_form<double>(dc::FormKind::kPower, {4.0, -0.8, 0.05}, 0.0),
                   43.94242173224471);
  EXPECT_NEAR(dc::evaluate_form<double>(dc::FormKind::kPower, {4.0, -0.8, 0.05}, 1 / 0.665 - 1),
              6.41805010348525, 1e-12);
  EXPECT_TRUE(valid(4.0, -40.0, 1e-3, &why)) << why;  // 4e120 at jamming: large, finite
  EXPECT_FALSE(valid(4.0, -0.8, 0.0, &why));          // infinite at jamming
  EXPECT_NE(why.find("beta_s.b"), std::string::npos) << why;
  EXPECT_FALSE(valid(4.0, -40.0, 1e-10, &why));  // 4e400 overflows
  EXPECT_NE(why.find("beta_s.b"), std::string::npos) << why;
  EXPECT_NE(why.find("must be finite"), std::string::npos) << why;
  EXPECT_FALSE(valid(4.0, 0.5, -0.01, &why));  // a negative offset
  EXPECT_NE(why.find("beta_s.x0"), std::string::npos) << why;
}
