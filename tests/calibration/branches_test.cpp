// Jamming branches: synthetic records whose ISO compression and decompression branches jam at
// different volume fractions (shared C1, alpha, p0, gamma_p, phi_c, phi_v). The joint isotropic fit
// gives back each branch's nu_c and the shared coefficients within their standard errors, the
// selection names the branches, and the parameter file carries them.
#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "demcal/calibration/calibrate.hpp"
#include "demcal/calibration/selection.hpp"
#include "synthetic.hpp"

namespace dcal = demcal::calibration;
namespace dc = demcal::constitutive;

namespace {

constexpr double kNuCompression = 0.657;
constexpr double kNuDecompression = 0.664;

synthetic::Truth truth_with(double nu_c) {
  synthetic::Truth t;
  t.iso.gamma_p = 0.08;
  t.iso.nu_c = nu_c;
  return t;
}

// ISO: compression 0.673 -> 0.82 from a state of the compression branch, decompression
// 0.82 -> 0.64 on the other branch (rows below its nu_c are unjammed); then D2 at two volume
// fractions of the decompression branch. Relative noise `rel` on C*, phi_r and p*.
demcal::records::RunRecord branch_run(double rel, unsigned seed) {
  const synthetic::Truth comp = truth_with(kNuCompression);
  const synthetic::Truth dec = truth_with(kNuDecompression);
  synthetic::Generator g(rel, 1e-4, seed);
  demcal::records::RunRecord run;
  run.seed = 3;
  auto iso = synthetic::make_test("iso", synthetic::Mode::kIso);
  const int rows = 60;
  for (int i = 0; i < rows; ++i) {
    const double nu = 0.673 + (0.82 - 0.673) * i / (rows - 1);
    iso.series.append_row(g.state_row(comp, 0, nu, 0.0, 0.0, 0.0, 1.0));
  }
  for (int i = 1; i < rows; ++i) {
    const double nu = 0.82 + (0.64 - 0.82) * i / (rows - 1);
    iso.series.append_row(g.state_row(dec, 1, nu, 0.0, 0.0, 0.0, 1.0));
  }
  run.tests.push_back(iso);
  for (const double nu : {0.70, 0.76}) {
    run.tests.push_back(g.shear(dec, synthetic::Mode::kD2, nu, 0.2, 10));
  }
  return run;
}

dcal::CalibrationOptions iso_only() {
  dcal::CalibrationOptions o;
  o.selection.modes = {"iso"};
  o.anisotropy.enabled = false;
  return o;
}

}  // namespace

TEST(JammingBranches, SelectionNamesTheBranchOfEveryState) {
  const int rows_of_compression = 60;
  const auto run = branch_run(1e-3, 1);
  const dcal::SelectedData d = dcal::select_data(run, iso_only().selection);
  int comp = 0, dec = 0, shear = 0;
  for (const auto& s : d.states) {
    if (s.test == "iso") {
      EXPECT_EQ(s.jamming_branch, s.stage == 0 ? "compression" : "decompression") << s.row;
      comp += s.stage == 0 ? 1 : 0;
      dec += s.stage == 1 ? 1 : 0;
    } else {
      // Constant volume from the start: the test's start state.
      EXPECT_EQ(s.branch, "constant_volume");
      EXPECT_EQ(s.jamming_branch, s.test);
      ++shear;
    }
  }
  EXPECT_EQ(comp, rows_of_compression);
  EXPECT_GT(dec, 40);
  EXPECT_EQ(shear, 2 * 12);
}

TEST(JammingBranches, JointFitGivesBackEachBranchAndTheSharedLaws) {
  for (const double rel : {3e-3, 3e-4}) {
    const dcal::CalibrationResult r = dcal::calibrate(branch_run(rel, 5), iso_only());
    ASSERT_TRUE(r.report.isotropic.converged) << r.report.isotropic.report;
    const dc::ModelParameters& p = r.parameters;
    const auto branches = p.branch_nu_c();
    ASSERT_EQ(branches.size(), 2U);
    EXPECT_EQ(branches[0]->name, "nu_c.compression");
    EXPECT_EQ(branches[1]->name, "nu_c.decompression");
    const synthetic::Truth t = truth_with(kNuCompression);
    const std::pair<const char*, double> truth[] = {{"nu_c.compression", kNuCompression},
                                                    {"nu_c.decompression", kNuDecompression},
                                                    {"C1", t.iso.C1},
                                                    {"alpha", t.iso.alpha},
                                                    {"phi_c", t.iso.phi_c},
                                                    {"phi_v", t.iso.phi_v},
                                                    {"p0", t.iso.p0},
                                                    {"gamma_p", t.iso.gamma_p}};
    for (const auto& [name, v] : truth) {
      const dc::Parameter& q = p.at(name);
      ASSERT_TRUE(q.std_error.has_value()) << name;
      EXPECT_LE(std::abs(q.value - v), 3.0 * *q.std_error)
          << name << " = " << q.value << " +- " << *q.std_error << ", truth " << v << " (noise "
          << rel << ")";
    }
    // The two branches are told apart: their difference is many standard errors.
    EXPECT_GT(kNuDecompression - kNuCompression, 10.0 * *p.at("nu_c.decompression").std_error);
    // nu_c, where a path starts, is the compression branch's value with its error.
    EXPECT_EQ(p.value("nu_c"), p.value("nu_c.compression"));
    EXPECT_EQ(p.at("nu_c").std_error, p.at("nu_c.compression").std_error);
    // Each branch's upper bound is capped below its own lowest state (compression 0.673,
    // decompression the lowest jammed state, below 0.67).
    EXPECT_NEAR(*p.at("nu_c.compression").upper, 0.673, 1e-6);
    EXPECT_LT(*p.at("nu_c.decompression").upper, 0.67);
    EXPECT_GT(*p.at("nu_c.decompression").upper, kNuDecompression);
  }
}

TEST(JammingBranches, OneBranchSelectedIsOneNuC) {
  dcal::CalibrationOptions o = iso_only();
  o.selection.branch = "decompression";
  const dcal::CalibrationResult r = dcal::calibrate(branch_run(1e-3, 2), o);
  const auto branches = r.parameters.branch_nu_c();
  ASSERT_EQ(branches.size(), 1U);
  EXPECT_EQ(branches[0]->name, "nu_c.decompression");
  EXPECT_NEAR(r.parameters.value("nu_c"), kNuDecompression, 3.0 * *branches[0]->std_error);
  EXPECT_EQ(r.report.isotropic.free_names.size(), 7U);
}

TEST(JammingBranches, DeviatoricTestsGetTheNuCOfTheirStartState) {
  dcal::CalibrationOptions o = iso_only();
  o.selection.modes = {"iso", "d2"};
  const dcal::CalibrationResult r = dcal::calibrate(branch_run(1e-3, 3), o);
  const dc::ModelParameters& p = r.parameters;
  ASSERT_EQ(p.branch_nu_c().size(), 4U);
  for (const char* name : {"nu_c.d2_nu0.700", "nu_c.d2_nu0.760"}) {
    const dc::Parameter& q = p.at(name);
    ASSERT_TRUE(q.std_error.has_value()) << name;
    EXPECT_LE(std::abs(q.value - kNuDecompression), 3.0 * *q.std_error) << name;
  }
}

TEST(JammingBranches, TheParameterFileCarriesTheBranches) {
  dcal::CalibrationOptions o = iso_only();
  o.selection.modes = {"iso", "d2"};
  const dcal::CalibrationResult r = dcal::calibrate(branch_run(1e-3, 4), o);
  const std::string text = dcal::parameter_file_text(r, o);
  EXPECT_NE(text.find("[jamming.branches]"), std::string::npos);
  EXPECT_NE(text.find("\"d2_nu0.700\" = { value = "), std::string::npos);
  const dc::ModelParameters back = dc::ModelParameters::from_toml(text, "branches.toml");
  ASSERT_EQ(back.branch_nu_c().size(), r.parameters.branch_nu_c().size());
  for (const dc::Parameter* b : r.parameters.branch_nu_c()) {
    EXPECT_EQ(back.at(b->name), *b) << b->name;
  }
  // As --initial: the branches start from their own values and the refit lands on the same ones.
  const dcal::CalibrationResult again = dcal::calibrate(branch_run(1e-3, 4), o, back);
  for (const dc::Parameter* b : r.parameters.branch_nu_c()) {
    EXPECT_NEAR(again.parameters.value(b->name), b->value, 0.1 * *b->std_error) << b->name;
  }
}

// The jamming density of each state: records whose nu_c drifts from row to row (known), p* and C*
// without noise; inverting the laws with the true shared coefficients gives back each row's nu_c.
TEST(JammingDensity, EveryStateGivesBackItsOwnNuC) {
  synthetic::Truth t = truth_with(kNuCompression);
  synthetic::Generator g(0.0, 0.0, 1);
  demcal::records::RunRecord run;
  auto iso = synthetic::make_test("iso", synthetic::Mode::kIso);
  auto nu_c_of_row = [](int i) { return 0.657 + 0.00015 * i; };
  const int rows = 40;
  for (int i = 0; i < rows; ++i) {
    const double nu = 0.673 + 0.004 * i;
    t.iso.nu_c = nu_c_of_row(i);
    iso.series.append_row(g.state_row(t, 0, nu, 0.0, 0.0, 0.0, 1.0));
  }
  run.tests.push_back(iso);
  dcal::SelectionOptions o = iso_only().selection;
  o.nu_c_guess = 0.665;
  const dcal::SelectedData d = dcal::select_data(run, o);
  ASSERT_EQ(d.states.size(), static_cast<std::size_t>(rows));
  const dcal::JammingDensitySeries j = dcal::measure_jamming_density(d, t.iso);
  ASSERT_EQ(j.samples.size(), d.states.size());
  EXPECT_EQ(j.undefined_p, 0);
  EXPECT_EQ(j.undefined_C, 0);
  for (const auto& s : j.samples) {
    const int i = s.state->row;
    EXPECT_NEAR(s.nu_c_p, nu_c_of_row(i), 1e-12) << i;
    EXPECT_NEAR(s.nu_c_C, nu_c_of_row(i), 1e-12) << i;
    EXPECT_NEAR(s.eps_v, std::log(0.673 / s.state->nu), 1e-15);
    EXPECT_NEAR(s.path_volumetric, -s.eps_v, 1e-12);  // monotonic compression
    EXPECT_EQ(s.path_deviatoric, 0.0);
  }
}

// States where the inversion is not defined are NaN and counted: p* = 0 or C* <= C0, and a p* no
// nu_c in the bracket reaches.
TEST(JammingDensity, UndefinedStatesAreCounted) {
  const synthetic::Truth t = truth_with(kNuCompression);
  dcal::SelectedData d;
  auto add = [&d](double nu, double C_star, double p_star, double eps_dev) {
    dcal::StateSample s;
    s.test = "custom";
    s.mode = "custom";
    s.nu = nu;
    s.C_star = C_star;
    s.p_star = p_star;
    s.eps_dev = eps_dev;
    d.states.push_back(s);
  };
  const auto state = demcal::constitutive::evaluate_isotropic(0.70, t.iso);
  add(0.70, state.C_star, state.p_star, 0.0);
  add(0.70, 0.0, 0.0, 0.1);    // unjammed
  add(0.70, 5.0, 50.0, 0.25);  // C* below C0, p* beyond any nu_c
  const dcal::JammingDensitySeries j = dcal::measure_jamming_density(d, t.iso);
  ASSERT_EQ(j.samples.size(), 3U);
  EXPECT_NEAR(j.samples[0].nu_c_p, kNuCompression, 1e-12);
  EXPECT_TRUE(std::isnan(j.samples[1].nu_c_p));
  EXPECT_TRUE(std::isnan(j.samples[1].nu_c_C));
  EXPECT_TRUE(std::isnan(j.samples[2].nu_c_p));
  EXPECT_TRUE(std::isnan(j.samples[2].nu_c_C));
  EXPECT_EQ(j.undefined_p, 2);
  EXPECT_EQ(j.undefined_C, 2);
  EXPECT_NEAR(j.samples[2].path_deviatoric, 0.25, 1e-15);
}

// The evolution law of nu_c, recovered from records whose every row jams at the nu_c the law
// gives along its path (p*, C*, phi_r from that nu_c, no noise): ISO compression and
// decompression from nu_c0, D2 at constant volume from states of the decompression.
namespace {

dc::JammingCoefficients<double> true_law() {
  return {0.658, 0.661, 0.6655, 8.0, 11.0, 0.6615, 0.008, 20.0};
}

demcal::records::RunRecord evolving_run() {
  synthetic::Truth t = truth_with(0.658);
  const dc::JammingCoefficients<double> law = true_law();
  synthetic::Generator g(0.0, 0.0, 1);
  demcal::records::RunRecord run;
  auto iso = synthetic::make_test("iso", synthetic::Mode::kIso);
  double n = law.nu_c0, nu_prev = 0.673;
  std::vector<std::pair<double, double>> decompression;  // (nu, nu_c)
  auto row = [&](demcal::records::TestRecord& test, int stage, double nu, double eps_dev) {
    t.iso.nu_c = n;
    test.series.append_row(g.state_row(t, stage, nu, eps_dev, 0.0, 0.0, 1.0));
  };
  for (int i = 0; i < 50; ++i) {
    const double nu = 0.673 + (0.82 - 0.673) * i / 49;
    n = dc::jamming_step(n, std::log(nu_prev / nu), 0.0, std::sqrt(nu * nu_prev), law);
    nu_prev = nu;
    row(iso, 0, nu, 0.0);
  }
  for (int i = 1; i < 50; ++i) {
    const double nu = 0.82 + (0.675 - 0.82) * i / 49;
    n = dc::jamming_step(n, std::log(nu_prev / nu), 0.0, std::sqrt(nu * nu_prev), law);
    nu_prev = nu;
    row(iso, 1, nu, 0.0);
    decompression.emplace_back(nu, n);
  }
  run.tests.push_back(iso);
  for (const std::size_t k : {5U, 25U, 45U}) {
    const auto [nu, start] = decompression[k];
    char name[32];
    std::snprintf(name, sizeof name, "d2_nu%.3f", nu);
    auto d2 = synthetic::make_test(name, synthetic::Mode::kD2);
    n = start;
    row(d2, 0, nu, 0.0);
    row(d2, 0, nu, 0.0);
    for (int i = 1; i <= 30; ++i) {
      n = dc::jamming_step(n, 0.0, 0.01, nu, law);
      row(d2, 1, nu, 0.01 * i);
    }
    run.tests.push_back(d2);
  }
  return run;
}

}  // namespace

TEST(JammingLaw, CalibrationRecoversTheEvolutionLaw) {
  dcal::CalibrationOptions o = iso_only();
  o.selection.nu_c_guess = 0.66;
  const dcal::CalibrationResult r = dcal::calibrate(evolving_run(), o);
  const dc::ModelParameters& p = r.parameters;
  ASSERT_EQ(p.jamming_law(), dc::JammingLaw::kEvolving);
  const auto law = true_law();
  const auto fitted = p.coefficients().jamming;
  // The shared coefficients come from the joint fit with one nu_c per branch, which the drift
  // of nu_c within each branch biases a little: the targets to 1e-3 (they lie 3e-3 and 7.5e-3
  // from the start), the start to 5e-4.
  EXPECT_NEAR(p.value("nu_c"), law.nu_c0, 5e-4);
  EXPECT_NEAR(fitted.nu_c_compression, law.nu_c_compression, 1e-3);
  EXPECT_NEAR(fitted.nu_c_decompression, law.nu_c_decompression, 1e-3);
  EXPECT_GT(fitted.nu_c_decompression - fitted.nu_c_compression, 0.003);
  EXPECT_NEAR(fitted.beta_v, law.beta_v, 0.2 * law.beta_v);
  EXPECT_NEAR(fitted.beta_d, law.beta_d, 0.2 * law.beta_d);
  for (const double nu : {0.66, 0.70, 0.75, 0.80}) {
    EXPECT_NEAR(dc::jamming_shear_target(nu, fitted), dc::jamming_shear_target(nu, law), 5e-4)
        << nu;
  }
  for (const auto name : dc::jamming_parameter_names()) {
    EXPECT_TRUE(p.at("jamming." + std::string(name)).std_error.has_value()) << name;
  }
}

// Records whose nu_c does not move within a branch (the synthetic run of the other tests) do not
// determine the rates: the law is not adopted and nu_c stays constant, which is no fault of the
// fit (no warning); the file then has no [jamming] law.
TEST(JammingLaw, ConstantJammingDensityKeepsTheConstantLaw) {
  const dcal::CalibrationResult r = dcal::calibrate(branch_run(1e-3, 8), iso_only());
  EXPECT_EQ(r.parameters.jamming_law(), dc::JammingLaw::kConstant);
  for (const auto& w : r.report.warnings) {
    EXPECT_EQ(w.find("jamming"), std::string::npos) << w;
  }
  EXPECT_EQ(dcal::parameter_file_text(r, iso_only()).find("law = "), std::string::npos);
}
