// The overshoot law of the anisotropies (docs/theory.md, "Overshoot near jamming"): its closed
// form against an RK4 integration of the rate equation (also at beta = k and beta near k, where
// the closed form takes its series), dy = 0 as the saturation law, the driver's steps against the
// closed form, and the parameter file: the overshoot tables read and written, and a file without
// them loading with the saturation law and predicting exactly as the saturation law's steps.
#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "demcal/constitutive/driver.hpp"
#include "demcal/constitutive/laws.hpp"
#include "demcal/constitutive/parameters.hpp"
#include "rk4.hpp"

namespace dc = demcal::constitutive;

namespace {

// RK4 of dy/de = beta (y_max + dy exp(-k e) - y) from y0 to e, n steps.
double rk4(double e, double y0, double beta, double y_max, double dy, double k, int n) {
  return ::rk4([&](double ee, double y) { return beta * (y_max + dy * std::exp(-k * ee) - y); }, y0,
               e, n);
}

TEST(OvershootLaw, ClosedFormSolvesTheRateEquation) {
  for (const auto& [beta, k] : {std::pair{50.0, 8.0}, std::pair{8.0, 50.0}, std::pair{20.0, 20.0},
                                std::pair{20.0, 20.0 + 1e-6}, std::pair{20.0, 19.99}}) {
    for (const double e : {0.0, 0.01, 0.05, 0.2, 0.4}) {
      const double closed = dc::overshoot_closed_form(e, 0.01, beta, 0.2, 0.15, k);
      EXPECT_NEAR(closed, rk4(e, 0.01, beta, 0.2, 0.15, k, 20000), 1e-10)
          << "beta " << beta << " k " << k << " e " << e;
    }
  }
}

TEST(OvershootLaw, PeaksAboveThePlateauAndSettlesOnIt) {
  double peak = 0.0;
  for (int i = 0; i <= 400; ++i) {
    peak = std::max(peak, dc::overshoot_closed_form(i * 1e-3, 0.0, 50.0, 0.24, 0.15, 8.0));
  }
  EXPECT_GT(peak, 0.30);
  EXPECT_NEAR(dc::overshoot_closed_form(5.0, 0.0, 50.0, 0.24, 0.15, 8.0), 0.24, 1e-12);
}

TEST(OvershootLaw, NoOvershootIsTheSaturationLaw) {
  for (const double e : {0.0, 0.03, 0.3}) {
    EXPECT_NEAR(dc::overshoot_closed_form(e, 0.01, 30.0, 0.2, 0.0, 8.0),
                dc::saturation_closed_form(e, 0.01, 30.0, 0.2), 1e-15);
  }
}

TEST(OvershootLaw, StepsComposeToTheClosedFormAndReverseSymmetrically) {
  double y = 0.01, w = 0.0;
  for (int i = 0; i < 100; ++i) {
    y = dc::overshoot_step(y, w, 0.003, 50.0, 0.2, 0.15, 8.0);
    w += 0.003;
  }
  EXPECT_NEAR(y, dc::overshoot_closed_form(0.3, 0.01, 50.0, 0.2, 0.15, 8.0), 1e-13);
  // A reversal is the mirror image of loading from -y with the softening already accumulated.
  const double back = dc::overshoot_step(y, w, -0.05, 50.0, 0.2, 0.15, 8.0);
  EXPECT_NEAR(back, -dc::overshoot_step(-y, w, 0.05, 50.0, 0.2, 0.15, 8.0), 1e-15);
  EXPECT_LT(back, y);
}

dc::ModelParameters with_overshoot() {
  dc::ModelParameters mp;
  mp.set_overshoot(dc::AnisotropyVariable::kStress, true);
  mp.set_form(dc::AnisotropyQuantity::kBetaS, dc::FormKind::kConstant, std::vector{50.0});
  mp.set_form(dc::AnisotropyQuantity::kSMax, dc::FormKind::kLinear, std::vector{0.22, -0.2});
  mp.set_form(dc::AnisotropyQuantity::kSOvershoot, dc::FormKind::kExponential,
              std::vector{0.15, -12.0});
  mp.set_form(dc::AnisotropyQuantity::kSSoftening, dc::FormKind::kConstant, std::vector{8.0});
  return mp;
}

TEST(OvershootLaw, TheDriverFollowsTheClosedFormAtConstantVolume) {
  const dc::ModelParameters mp = with_overshoot();
  const dc::ModelCoefficients<double> m = mp.coefficients();
  dc::DriverOptions opt;
  opt.nu0 = 0.69;
  opt.s0 = 0.01;
  opt.F0 = -0.005;
  const std::vector<dc::StrainSegment> path = {
      dc::segment_by_deviatoric_strain(dc::mode_direction(dc::Mode::kD3), 0.4)};
  const dc::Prediction pred = dc::predict(mp, path, opt);
  const double x = 0.69 / m.iso.nu_c - 1.0;
  ASSERT_GT(pred.samples.size(), 100u);
  for (const auto& p : pred.samples) {
    EXPECT_NEAR(p.s,
                dc::overshoot_closed_form(p.eps_dev_signed, 0.01, 50.0, 0.22 - 0.2 * x,
                                          0.15 * std::exp(-12.0 * x), 8.0),
                1e-12)
        << p.eps_dev_signed;
    // F_d keeps the saturation law.
    EXPECT_NEAR(p.F_d, dc::saturation_closed_form(p.eps_dev_signed, -0.005, 10.0, 0.05), 1e-12);
  }
}

TEST(OvershootLaw, TheParameterFileCarriesTheOvershootTables) {
  const dc::ModelParameters mp = with_overshoot();
  const std::string text = mp.to_toml();
  EXPECT_NE(text.find("[anisotropy.s_overshoot]"), std::string::npos);
  EXPECT_NE(text.find("[anisotropy.s_softening]"), std::string::npos);
  EXPECT_EQ(text.find("[anisotropy.F_overshoot]"), std::string::npos);
  const dc::ModelParameters back = dc::ModelParameters::from_toml(text);
  EXPECT_EQ(back, mp);
  EXPECT_TRUE(back.overshoot(dc::AnisotropyVariable::kStress));
  EXPECT_FALSE(back.overshoot(dc::AnisotropyVariable::kFabric));
  // The order of parameters(): the saturation quantities, then the overshoot ones.
  EXPECT_LT(mp.index("F_max.a"), mp.index("s_overshoot.a"));
  EXPECT_LT(mp.index("s_overshoot.b"), mp.index("s_softening.a"));

  // One table of the pair alone: an error naming the missing one.
  const std::size_t at = text.find("[anisotropy.s_softening]");
  const std::string half = text.substr(0, at);
  try {
    dc::ModelParameters::from_toml(half, "half.toml");
    ADD_FAILURE() << "a lone s_overshoot table was accepted";
  } catch (const dc::ParameterError& e) {
    EXPECT_EQ(e.key(), "anisotropy.s_softening");
  }
  // An overshoot form below zero, or a softening rate of zero: invalid, naming the key.
  dc::ModelParameters bad = mp;
  bad.set_form(dc::AnisotropyQuantity::kSOvershoot, dc::FormKind::kConstant, std::vector{-0.1});
  std::string why;
  EXPECT_FALSE(bad.is_valid(&why));
  EXPECT_NE(why.find("s_overshoot.a"), std::string::npos) << why;
  bad = mp;
  bad.set_form(dc::AnisotropyQuantity::kSSoftening, dc::FormKind::kConstant, std::vector{0.0});
  EXPECT_FALSE(bad.is_valid(&why));
  EXPECT_NE(why.find("s_softening.a"), std::string::npos) << why;
  // Without the law its quantities cannot be set, and switching it off removes them.
  dc::ModelParameters plain;
  EXPECT_THROW(plain.set_form(dc::AnisotropyQuantity::kFOvershoot, dc::FormKind::kConstant,
                              std::vector{0.1}),
               std::invalid_argument);
  dc::ModelParameters off = mp;
  off.set_overshoot(dc::AnisotropyVariable::kStress, false);
  EXPECT_LT(off.index("s_overshoot.a"), 0);
  EXPECT_EQ(off.size(), plain.size() + 1);  // s_max linear: one coefficient more
}

// A parameter file without the overshoot tables (every file written before the law) loads with
// the saturation law and predicts exactly, bit for bit, the saturation law's steps.
TEST(OvershootLaw, OldParameterFilesPredictAsTheSaturationLaw) {
  dc::ModelParameters mp;
  mp.set_form(dc::AnisotropyQuantity::kBetaS, dc::FormKind::kLinear, std::vector{25.0, -30.0});
  const dc::ModelParameters back = dc::ModelParameters::from_toml(mp.to_toml());
  EXPECT_FALSE(back.overshoot(dc::AnisotropyVariable::kStress));
  EXPECT_FALSE(back.overshoot(dc::AnisotropyVariable::kFabric));
  EXPECT_EQ(back.size(), mp.size());
  const dc::ModelCoefficients<double> m = back.coefficients();
  dc::DriverOptions opt;
  opt.nu0 = 0.70;
  const std::vector<dc::StrainSegment> path = {
      dc::segment_by_deviatoric_strain(dc::mode_direction(dc::Mode::kD2), 0.1),
      dc::segment_by_deviatoric_strain(dc::mode_direction(dc::Mode::kD2), -0.05)};
  const dc::Prediction pred = dc::predict(back, path, opt);
  const double x = 0.70 / m.iso.nu_c - 1.0;
  const double beta = dc::evaluate_form(m.aniso.beta_s, x);
  const double s_max = dc::evaluate_form(m.aniso.s_max, x);
  double s = 0.0;
  for (std::size_t i = 1; i < pred.samples.size(); ++i) {
    const double de = pred.samples[i].eps_dev_signed - pred.samples[i - 1].eps_dev_signed;
    s = dc::saturation_step(s, de, beta, s_max);
    EXPECT_NEAR(pred.samples[i].s, s, 1e-15) << i;
  }
}

}  // namespace
