// Recovery of known parameters from synthetic records: every free parameter within 3 standard
// errors of the truth, standard errors that shrink with the noise, the form the data support,
// and the cross-validation of the ISO fit on UNI and the deviatoric end states.
#include <cmath>
#include <map>
#include <string>
#include <utility>

#include <gtest/gtest.h>

#include "demcal/calibration/calibrate.hpp"
#include "synthetic.hpp"

namespace dcal = demcal::calibration;
namespace dc = demcal::constitutive;

namespace {

dcal::CalibrationOptions Options() {
  dcal::CalibrationOptions o;
  o.selection.modes = {"iso"};
  return o;
}

const dcal::CalibrationResult& Fit(double rel, double abs) {
  static std::map<std::pair<double, double>, dcal::CalibrationResult> cache;
  auto it = cache.find({rel, abs});
  if (it == cache.end()) {
    it = cache
             .emplace(std::pair{rel, abs},
                      dcal::Calibrate(synthetic::MakeRun(rel, abs, 7), Options()))
             .first;
  }
  return it->second;
}

const dcal::QualityFigures* FindQuality(const dcal::CalibrationReport& r, const std::string& block,
                                        const std::string& mode, const std::string& q) {
  for (const auto& f : r.quality) {
    if (f.block == block && f.mode == mode && f.quantity == q) {
      return &f;
    }
  }
  return nullptr;
}

}  // namespace

TEST(Recovery, IsotropicParametersWithinThreeStandardErrors) {
  const synthetic::Truth t;
  const std::map<std::string, double> truth = {{"C1", t.iso.C1},          {"alpha", t.iso.alpha},
                                               {"nu_c", t.iso.nu_c},      {"phi_c", t.iso.phi_c},
                                               {"phi_v", t.iso.phi_v},    {"p0", t.iso.p0},
                                               {"gamma_p", t.iso.gamma_p}};
  for (const double rel : {1e-2, 1e-3}) {
    const auto& r = Fit(rel, 1e-3);
    EXPECT_TRUE(r.report.isotropic.converged) << r.report.isotropic.report;
    EXPECT_TRUE(r.parameters.at("C0").fixed);
    EXPECT_EQ(r.parameters.value("C0"), 6.0);
    for (const auto& [name, v] : truth) {
      const dc::Parameter& p = r.parameters.at(name);
      ASSERT_TRUE(p.std_error.has_value()) << name;
      EXPECT_GT(*p.std_error, 0.0) << name;
      EXPECT_LE(std::abs(p.value - v), 3.0 * *p.std_error)
          << name << " = " << p.value << " +- " << *p.std_error << ", truth " << v << " (noise "
          << rel << ")";
    }
  }
}

TEST(Recovery, StandardErrorsShrinkWithTheNoise) {
  const auto& big = Fit(1e-2, 1e-3);
  const auto& small = Fit(1e-3, 1e-4);
  for (const char* name : {"C1", "alpha", "nu_c", "phi_c", "phi_v", "p0", "gamma_p"}) {
    const double a = *big.parameters.at(name).std_error;
    const double b = *small.parameters.at(name).std_error;
    // Ten times less noise: about ten times smaller errors.
    EXPECT_LT(b, 0.3 * a) << name;
    EXPECT_GT(b, 0.03 * a) << name;
  }
}

TEST(Recovery, ObjectiveValuesAndCorrelationAreRecorded) {
  const auto& r = Fit(1e-2, 1e-3);
  const auto& f = r.report.isotropic;
  EXPECT_TRUE(f.global_used);
  EXPECT_GT(f.global_evaluations, 0);
  EXPECT_LE(f.final_cost, f.global_cost);
  EXPECT_LE(f.final_cost, f.initial_cost);
  // C1, alpha, phi_c, phi_v, p0, gamma_p and the nu_c of the two jamming branches of ISO.
  ASSERT_EQ(f.free_names.size(), 8u);
  for (int i = 0; i < 8; ++i) {
    EXPECT_NEAR(f.correlation(i, i), 1.0, 1e-9);
    for (int j = 0; j < 8; ++j) {
      EXPECT_NEAR(f.correlation(i, j), f.correlation(j, i), 1e-9);
      EXPECT_LE(std::abs(f.correlation(i, j)), 1.0 + 1e-9);
    }
  }
}

TEST(Recovery, QualityAndCrossValidation) {
  const auto& r = Fit(1e-3, 1e-4);
  for (const char* q : {"C_star", "phi_r", "p_star"}) {
    const auto* iso = FindQuality(r.report, "isotropic", "iso", q);
    ASSERT_NE(iso, nullptr) << q;
    EXPECT_EQ(iso->role, "fit");
    EXPECT_GT(iso->r_squared, 0.999) << q;
    // UNI and the deviatoric end states lie on the same laws (synthetic truth): the ISO fit
    // predicts them to about the noise.
    for (const char* mode : {"uni", "d2_end", "d3_end"}) {
      const auto* pred = FindQuality(r.report, "isotropic", mode, q);
      ASSERT_NE(pred, nullptr) << mode;
      EXPECT_EQ(pred->role, "prediction");
      EXPECT_LT(pred->max_relative_error, 0.01) << mode << " " << q;
    }
  }
  const auto* d2 = FindQuality(r.report, "isotropic", "d2_end", "p_star");
  EXPECT_EQ(d2->points, 6);
  const auto* s = FindQuality(r.report, "anisotropy", "d2", "s");
  ASSERT_NE(s, nullptr);
  EXPECT_GT(s->r_squared, 0.99);
}

TEST(Recovery, ShearCurvesAndTheFormTheDataSupport) {
  const synthetic::Truth t;
  const auto& r = Fit(1e-3, 1e-3);
  ASSERT_EQ(r.report.shear_fits.size(), 12u);
  for (const auto& sf : r.report.shear_fits) {
    const double x = sf.nu / t.iso.nu_c - 1.0;
    const double beta = sf.stress.value("beta");
    const double se = *sf.stress.std_errors[2];
    EXPECT_LE(std::abs(beta - t.beta_s(x)), 3.0 * se) << sf.test;
    EXPECT_LE(std::abs(sf.stress.value("y_max") - t.s_max(x)), 3.0 * *sf.stress.std_errors[0])
        << sf.test;
  }
  // beta_s falls linearly with x: linear beats constant, the (rising, x0 = 0) power law and the
  // exponential.
  EXPECT_EQ(r.parameters.form(dc::AnisotropyQuantity::kBetaS), dc::FormKind::kLinear);
  const auto& a = r.parameters.at("beta_s.a");
  const auto& b = r.parameters.at("beta_s.b");
  ASSERT_TRUE(a.std_error && b.std_error);
  EXPECT_LE(std::abs(a.value - 60.0), 3.0 * *a.std_error);
  EXPECT_LE(std::abs(b.value + 100.0), 3.0 * *b.std_error);
  int tried = 0;
  for (const auto& f : r.report.forms) {
    if (f.quantity == "beta_s") {
      ++tried;
      EXPECT_TRUE(f.fitted) << f.note;
    }
  }
  EXPECT_EQ(tried, 4);  // the other forms are kept in the report
}

// A shear curve whose fabric never moves determines neither beta_F nor F_max: it stays out of the
// form fits of both (named in left_out), and the others still give back the truth. The form fits
// weight each test by its standard error.
TEST(Recovery, UndeterminedShearFitsStayOutOfTheForms) {
  const synthetic::Truth t;
  demcal::records::RunRecord run = synthetic::MakeRun(1e-3, 1e-3, 7);
  const std::string flat = run.tests[2].name;  // d2 at nu = 0.68
  demcal::records::SeriesTable table;
  for (demcal::records::Series s : run.tests[2].series.columns()) {
    if (s.name == "F_signed") {
      std::fill(s.values.begin(), s.values.end(), 0.02);
    }
    table.add_series(std::move(s));
  }
  run.tests[2].series = std::move(table);
  const dcal::CalibrationResult r = dcal::Calibrate(run, Options());
  for (const std::string q : {"beta_F", "F_max"}) {
    bool seen = false;
    for (const auto& f : r.report.forms) {
      if (f.quantity == q) {
        seen = true;
        ASSERT_EQ(f.left_out.size(), 1U) << q << " " << dc::FormName(f.kind);
        EXPECT_EQ(f.left_out[0].rfind(flat + ": ", 0), 0U) << f.left_out[0];
        EXPECT_EQ(f.n, 11);
      }
    }
    EXPECT_TRUE(seen) << q;
  }
  for (const auto& f : r.report.forms) {
    if (f.quantity == "s_max") {
      EXPECT_TRUE(f.left_out.empty()) << "the stress of that test is fine";
    }
  }
  // F_max = 0.05 + 0.2 x: the chosen form within 3 % of it over the tested range.
  const auto m = r.parameters.Coefficients();
  for (const double nu : {0.68, 0.73, 0.78}) {
    const double x = nu / t.iso.nu_c - 1.0;
    EXPECT_NEAR(dc::EvaluateForm(m.aniso.F_max, x), t.F_max(x), 0.03 * t.F_max(x)) << nu;
  }
}
