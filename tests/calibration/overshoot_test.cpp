// The overshoot law of the stress ratio (docs/theory.md, "Overshoot near jamming"): synthetic
// shear curves whose s peaks and softens to its plateau, with an overshoot that fades with nu,
// make the calibration choose the overshoot law for s (and keep the saturation law for the
// monotone F_d); each curve's fitted overshoot dy and softening rate k lie within three standard
// errors of the truth, and the calibrated model, through the driver, follows the true curves.
// Curves without an overshoot keep the saturation law for both variables.
#include <array>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "demcal/calibration/calibrate.hpp"
#include "demcal/constitutive/driver.hpp"
#include "demcal/constitutive/laws.hpp"
#include "synthetic.hpp"

namespace dcal = demcal::calibration;
namespace dc = demcal::constitutive;

namespace {

const std::vector<double> kNus = {0.67, 0.68, 0.69, 0.70, 0.72, 0.74, 0.77};

// s: beta_s = 50, s_max = 0.22 - 0.2 x, dy = 0.15 exp(-12 x), k = 8; F_d: saturation law with
// beta_F = 20, F_max = 0.05 + 0.2 x.
struct Truth {
  double overshoot_scale = 0.15;
  double beta_s = 50.0;
  double k = 8.0;
  double s_max(double x) const { return 0.22 - 0.2 * x; }
  double dy(double x) const { return overshoot_scale * std::exp(-12.0 * x); }
  double beta_F = 20.0;
  double f_max(double x) const { return 0.05 + 0.2 * x; }
};

constexpr double kS0 = 0.01;
constexpr double kF0 = -0.005;

double true_s(const Truth& law, double x, double e) {
  return dc::overshoot_closed_form(e, kS0, law.beta_s, law.s_max(x), law.dy(x), law.k);
}

demcal::records::TestRecord curve(synthetic::Generator& g, const synthetic::Truth& t,
                                  const Truth& law, synthetic::Mode mode, double nu) {
  std::array<char, 32> name{};
  std::snprintf(name.data(), name.size(), "%s_nu%.3f",
                std::string(demcal::records::to_string(mode)).c_str(), nu);
  demcal::records::TestRecord test = synthetic::make_test(name.data(), mode);
  const double x = nu / t.iso.nu_c - 1.0;
  test.series.append_row(g.state_row(t, 0, nu, 0.0, g.abs(kS0), g.abs(kF0), 0.0));
  test.series.append_row(g.state_row(t, 0, nu, 0.0, g.abs(kS0), g.abs(kF0), 0.0));
  const int rows = 60;
  for (int i = 1; i <= rows; ++i) {
    const double e = 0.4 * i / rows;
    const double F = dc::saturation_closed_form(e, kF0, law.beta_F, law.f_max(x));
    test.series.append_row(g.state_row(t, 1, nu, e, g.abs(true_s(law, x, e)), g.abs(F), 1.0));
  }
  return test;
}

demcal::records::RunRecord make_run(const Truth& law, unsigned seed) {
  const synthetic::Truth t;
  synthetic::Generator g(1e-3, 2e-3, seed);
  demcal::records::RunRecord run;
  run.seed = 42;
  run.demcal_version = "synthetic";
  run.tests.push_back(g.volumetric(t, synthetic::Mode::kIso, 0.655, 0.82, 0.64, 60));
  run.tests.push_back(g.volumetric(t, synthetic::Mode::kUni, 0.672, 0.80, 0.67, 30));
  for (const double nu : kNus) {
    run.tests.push_back(curve(g, t, law, synthetic::Mode::kD2, nu));
    run.tests.push_back(curve(g, t, law, synthetic::Mode::kD3, nu));
  }
  return run;
}

TEST(Overshoot, AnOvershootIsRecoveredAndTheOvershootLawChosenForSOnly) {
  const Truth law;
  const dcal::CalibrationOptions o;
  const dcal::CalibrationResult r = dcal::calibrate(make_run(law, 7), o);
  EXPECT_TRUE(r.parameters.overshoot(dc::AnisotropyVariable::kStress));
  EXPECT_FALSE(r.parameters.overshoot(dc::AnisotropyVariable::kFabric));
  const double nu_c = r.parameters.value("nu_c");
  int checked = 0;
  for (const auto& sf : r.report.shear_fits) {
    const double x = sf.nu / synthetic::Truth{}.iso.nu_c - 1.0;
    EXPECT_EQ(sf.fabric_law, "saturation") << sf.test;
    if (law.dy(x) < 0.05) {
      continue;  // a small overshoot: its rate is poorly determined
    }
    EXPECT_EQ(sf.stress_law, "overshoot") << sf.test;
    ASSERT_GE(sf.stress.index("dy"), 0) << sf.test;
    for (const auto& [name, truth] : {std::pair{"dy", law.dy(x)}, std::pair{"k", law.k}}) {
      const auto& se = sf.stress.std_errors[static_cast<std::size_t>(sf.stress.index(name))];
      ASSERT_TRUE(se.has_value()) << sf.test << " " << name;
      EXPECT_LE(std::abs(sf.stress.value(name) - truth), 3.0 * *se)
          << sf.test << " " << name << " = " << sf.stress.value(name) << " +- " << *se << ", truth "
          << truth;
    }
    ++checked;
  }
  EXPECT_GE(checked, 4);
  // The joint fit of the forms reaches its minimum on this data (no shortened step), so every
  // free coefficient of the overshoot law of s has a standard error.
  for (const char* name : {"s_overshoot.a", "s_softening.a", "s_max.a"}) {
    const auto& p = r.parameters.at(name);
    EXPECT_TRUE(p.fixed || (p.std_error && *p.std_error > 0.0)) << name;
  }

  // The quality figures start each curve where the joint fit puts it; the file says where.
  for (const auto& sf : r.report.shear_fits) {
    EXPECT_TRUE(sf.stress_model_y0.has_value()) << sf.test;
  }
  EXPECT_NE(dcal::parameter_file_text(r, o).find("s0_model = "), std::string::npos);

  // The parameter file, read back as `demcal predict` reads it, drives D2 paths at constant
  // volume that follow the true curve (peak and plateau) to well within the peak's height.
  const dc::ModelParameters back = dc::ModelParameters::from_toml(dcal::parameter_file_text(r, o));
  EXPECT_TRUE(back.overshoot(dc::AnisotropyVariable::kStress));
  for (const double nu : {0.67, 0.70, 0.74}) {
    dc::DriverOptions opt;
    opt.nu0 = nu;
    opt.s0 = kS0;
    const std::vector<dc::StrainSegment> path = {
        dc::segment_by_deviatoric_strain(dc::mode_direction(dc::Mode::kD2), 0.4)};
    const dc::Prediction pred = dc::predict(back, path, opt);
    const double x = nu / synthetic::Truth{}.iso.nu_c - 1.0;
    double peak_model = -1.0, peak_true = -1.0;
    for (const auto& p : pred.samples) {
      const double truth = true_s(law, x, p.eps_dev);
      EXPECT_NEAR(p.s, truth, 0.01) << "nu = " << nu << ", eps_dev = " << p.eps_dev;
      peak_model = std::max(peak_model, p.s);
      peak_true = std::max(peak_true, truth);
    }
    EXPECT_NEAR(peak_model, peak_true, 0.006) << "nu = " << nu << ", nu_c = " << nu_c;
  }
}

TEST(Overshoot, MonotoneCurvesKeepTheSaturationLaw) {
  Truth law;
  law.overshoot_scale = 0.0;
  const dcal::CalibrationOptions o;
  const dcal::CalibrationResult r = dcal::calibrate(make_run(law, 8), o);
  EXPECT_FALSE(r.parameters.overshoot(dc::AnisotropyVariable::kStress));
  EXPECT_FALSE(r.parameters.overshoot(dc::AnisotropyVariable::kFabric));
  EXPECT_LT(r.parameters.index("s_overshoot.a"), 0);
  const std::string text = dcal::parameter_file_text(r, o);
  EXPECT_EQ(text.find("[anisotropy.s_overshoot]"), std::string::npos);
  EXPECT_EQ(text.find("[anisotropy.F_overshoot]"), std::string::npos);
}

}  // namespace
