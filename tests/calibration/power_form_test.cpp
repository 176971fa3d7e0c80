// The power form a (x + x0)^b of the anisotropy coefficients: shear records whose beta_s falls as
// a power of x = nu / nu_c - 1 give back a, b (and x0 when fitted) within three standard errors,
// BIC chooses the power form over the other forms, and the parameter file it writes reads back
// valid and drives a D2 path; a rising power law (x0 = 0, the default) still does.
#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "demcal/calibration/calibrate.hpp"
#include "demcal/constitutive/driver.hpp"
#include "demcal/constitutive/laws.hpp"
#include "shear_laws.hpp"

namespace dcal = demcal::calibration;
namespace dc = demcal::constitutive;

namespace {

const std::vector<double> kNus = {0.68, 0.69, 0.70, 0.72, 0.74, 0.76, 0.78};

// beta_s = 4 (x + 0.05)^-0.8: from about 33 just above jamming down to 13 at nu = 0.78.
constexpr double kA = 4.0, kB = -0.8, kX0 = 0.05;

shear_laws::Laws falling_power() {
  shear_laws::Laws laws;
  laws.beta_s = [](double x) { return kA * std::pow(x + kX0, kB); };
  return laws;
}

const dcal::FormFit* chosen_fit(const dcal::CalibrationReport& r, const std::string& quantity) {
  for (const auto& f : r.forms) {
    if (f.chosen && f.quantity == quantity) {
      return &f;
    }
  }
  return nullptr;
}

// Every other form tried for beta_s was fitted and has a larger BIC than the chosen power form.
void expect_power_chosen_by_bic(const dcal::CalibrationReport& r) {
  const dcal::FormFit* chosen = chosen_fit(r, "beta_s");
  ASSERT_NE(chosen, nullptr);
  EXPECT_EQ(chosen->kind, dc::FormKind::kPower);
  for (const auto& f : r.forms) {
    if (f.quantity == "beta_s" && &f != chosen) {
      EXPECT_TRUE(f.fitted) << dc::form_name(f.kind) << ": " << f.note;
      EXPECT_GT(f.bic, chosen->bic) << dc::form_name(f.kind);
    }
  }
}

void expect_within_three_errors(const dc::ModelParameters& p, const std::string& name,
                                double truth) {
  const dc::Parameter& c = p.at(name);
  ASSERT_TRUE(c.std_error.has_value()) << name;
  EXPECT_GT(*c.std_error, 0.0) << name;
  EXPECT_LE(std::abs(c.value - truth), 3.0 * *c.std_error)
      << name << " = " << c.value << " +- " << *c.std_error << ", truth " << truth;
}

// The parameter file of a fit reads back valid (as `demcal predict` reads it), and D2 paths at
// constant volume, from just above jamming (where a falling power law is largest) and from
// nu = 0.75, follow the closed-form saturation law with the file's beta_s and s_max at that nu.
void expect_predictable(const dcal::CalibrationResult& r, const dcal::CalibrationOptions& o) {
  const dc::ModelParameters back = dc::ModelParameters::from_toml(dcal::parameter_file_text(r, o));
  std::string why;
  EXPECT_TRUE(back.is_valid(&why)) << why;
  EXPECT_EQ(back.form(dc::AnisotropyQuantity::kBetaS), dc::FormKind::kPower);
  const dc::ModelCoefficients<double> m = back.coefficients();
  for (const double nu0 : {m.iso.nu_c * 1.001, 0.75}) {
    dc::DriverOptions opt;
    opt.nu0 = nu0;
    const std::vector<dc::StrainSegment> path = {
        dc::segment_by_deviatoric_strain(dc::mode_direction(dc::Mode::kD2), 0.3)};
    const dc::Prediction pred = dc::predict(back, path, opt);
    ASSERT_FALSE(pred.samples.empty());
    const double x = nu0 / m.iso.nu_c - 1.0;
    const double beta = dc::evaluate_form(m.aniso.beta_s, x);
    const double s_max = dc::evaluate_form(m.aniso.s_max, x);
    ASSERT_TRUE(std::isfinite(beta) && beta > 0.0) << beta;
    for (const auto& p : pred.samples) {
      EXPECT_NEAR(p.s, dc::saturation_closed_form(p.eps_dev, 0.0, beta, s_max), 1e-9)
          << "nu0 = " << nu0 << ", eps_dev = " << p.eps_dev;
    }
  }
}

TEST(PowerForm, AFallingPowerLawWithAGivenOffsetIsRecoveredAndChosen) {
  dcal::CalibrationOptions o;
  o.anisotropy.power_x0 = kX0;
  const dcal::CalibrationResult r =
      dcal::calibrate(shear_laws::make_run(1e-3, 1e-4, 31, falling_power(), kNus), o);
  expect_power_chosen_by_bic(r.report);
  expect_within_three_errors(r.parameters, "beta_s.a", kA);
  expect_within_three_errors(r.parameters, "beta_s.b", kB);
  EXPECT_EQ(r.parameters.value("beta_s.x0"), kX0);
  EXPECT_TRUE(r.parameters.at("beta_s.x0").fixed);
  expect_predictable(r, o);
}

TEST(PowerForm, AFallingPowerLawWithAFittedOffsetIsRecoveredAndChosen) {
  dcal::CalibrationOptions o;
  o.anisotropy.fit_power_x0 = true;
  const dcal::CalibrationResult r =
      dcal::calibrate(shear_laws::make_run(1e-3, 1e-4, 32, falling_power(), kNus), o);
  expect_power_chosen_by_bic(r.report);
  const dcal::FormFit* chosen = chosen_fit(r.report, "beta_s");
  ASSERT_NE(chosen, nullptr);
  EXPECT_EQ(chosen->k, 3);
  EXPECT_FALSE(r.parameters.at("beta_s.x0").fixed);
  expect_within_three_errors(r.parameters, "beta_s.a", kA);
  expect_within_three_errors(r.parameters, "beta_s.b", kB);
  expect_within_three_errors(r.parameters, "beta_s.x0", kX0);
  expect_predictable(r, o);
}

// Without an offset the power form cannot fall (b >= 0): it does not win on falling data.
TEST(PowerForm, WithoutAnOffsetAFallingLawIsNotAPowerLaw) {
  const dcal::CalibrationOptions o;
  const dcal::CalibrationResult r =
      dcal::calibrate(shear_laws::make_run(1e-3, 1e-4, 31, falling_power(), kNus), o);
  const dcal::FormFit* chosen = chosen_fit(r.report, "beta_s");
  ASSERT_NE(chosen, nullptr);
  EXPECT_NE(chosen->kind, dc::FormKind::kPower);
}

// beta_s = 30 x^0.5, rising from jamming: the default power form (x0 = 0, b >= 0) is chosen.
TEST(PowerForm, ARisingPowerLawIsRecoveredAndChosen) {
  shear_laws::Laws laws;
  laws.beta_s = [](double x) { return 30.0 * std::sqrt(x); };
  const dcal::CalibrationOptions o;
  const dcal::CalibrationResult r =
      dcal::calibrate(shear_laws::make_run(1e-3, 1e-4, 33, laws, kNus), o);
  expect_power_chosen_by_bic(r.report);
  expect_within_three_errors(r.parameters, "beta_s.a", 30.0);
  expect_within_three_errors(r.parameters, "beta_s.b", 0.5);
  EXPECT_EQ(r.parameters.value("beta_s.x0"), 0.0);
  expect_predictable(r, o);
}

}  // namespace
