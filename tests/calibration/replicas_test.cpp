// Replicas: records holding tests of several packings (a "seed" number per test) are fitted
// pooled and replica by replica; the spread is the sample mean and standard deviation of the
// replicas' own values. Two synthetic replicas made from different known parameters must give
// back each truth, their mean and their standard deviation; a coefficient counts only the
// replicas that fitted it with the pooled fit's form, checked against each replica calibrated on
// its own.
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "demcal/calibration/calibrate.hpp"
#include "shear_laws.hpp"
#include "synthetic.hpp"

namespace dcal = demcal::calibration;
namespace dc = demcal::constitutive;

namespace {

// The tests of `run` as replica `seed`: names prefixed as `demcal simulate` does.
void add_replica(demcal::records::RunRecord& into, demcal::records::RunRecord run,
                 std::uint64_t seed) {
  for (auto& t : run.tests) {
    std::string prefix = "s";  // not "s" + ...: GCC 12 warns falsely (-Wrestrict)
    prefix += std::to_string(seed);
    prefix += '.';
    t.name.insert(0, prefix);
    t.numbers["seed"] = static_cast<double>(seed);
    into.tests.push_back(std::move(t));
  }
}

dcal::CalibrationOptions iso_only() {
  dcal::CalibrationOptions o;
  o.selection.modes = {"iso"};
  o.anisotropy.enabled = false;
  return o;
}

TEST(Replicas, EachReplicaGivesBackItsTruthAndTheSpreadIsTheirSampleStatistics) {
  synthetic::Truth a, b;
  a.iso.nu_c = 0.655;
  a.iso.p0 = 0.035;
  b.iso.nu_c = 0.675;
  b.iso.p0 = 0.043;
  demcal::records::RunRecord run;
  run.demcal_version = "synthetic";
  add_replica(run, synthetic::make_run(1e-4, 1e-5, 3, b), 9);  // file order is not seed order
  add_replica(run, synthetic::make_run(1e-4, 1e-5, 4, a), 2);
  const dcal::CalibrationResult r = dcal::calibrate(run, iso_only());
  ASSERT_TRUE(r.report.replicas.has_value());
  const dcal::ReplicaSpread& s = *r.report.replicas;
  ASSERT_EQ(s.seeds, (std::vector<std::uint64_t>{2, 9}));
  EXPECT_TRUE(s.failed.empty());
  const auto find = [&](const std::string& name) {
    for (std::size_t j = 0; j < s.parameters.size(); ++j) {
      if (s.parameters[j] == name) {
        return j;
      }
    }
    ADD_FAILURE() << name << " not in the spread";
    return std::size_t{0};
  };
  EXPECT_EQ(std::count(s.parameters.begin(), s.parameters.end(), "C0"), 0) << "C0 is fixed";
  const std::size_t nu = find("nu_c"), p0 = find("p0");
  EXPECT_NEAR(s.values[0][nu], a.iso.nu_c, 2e-4);  // seed 2 is truth a
  EXPECT_NEAR(s.values[1][nu], b.iso.nu_c, 2e-4);
  EXPECT_NEAR(s.values[0][p0], a.iso.p0, 2e-4);
  EXPECT_NEAR(s.values[1][p0], b.iso.p0, 2e-4);
  // Two values x1, x2: mean (x1 + x2) / 2, sample standard deviation |x1 - x2| / sqrt(2).
  EXPECT_NEAR(s.mean[nu], 0.665, 2e-4);
  EXPECT_NEAR(s.std_dev[nu], 0.020 / std::sqrt(2.0), 2e-4);
  EXPECT_NEAR(s.std_dev[p0], 0.008 / std::sqrt(2.0), 2e-4);
  // The parameter file carries the spread, and the summary prints it.
  const std::string text = dcal::parameter_file_text(r, iso_only());
  EXPECT_NE(text.find("[calibration.replicas]"), std::string::npos);
  EXPECT_NE(text.find("[calibration.replicas.parameters.nu_c]"), std::string::npos);
  EXPECT_NE(dcal::summary_text(r).find("replicas: 2 fitted alone (seeds 2 9)"), std::string::npos);
}

TEST(Replicas, OneSeedOrNoSeedsMeansNoSpread) {
  demcal::records::RunRecord one;
  add_replica(one, synthetic::make_run(1e-3, 1e-4, 5), 1);
  EXPECT_FALSE(dcal::calibrate(one, iso_only()).report.replicas.has_value());
  const dcal::CalibrationResult none =
      dcal::calibrate(synthetic::make_run(1e-3, 1e-4, 5), iso_only());
  EXPECT_FALSE(none.report.replicas.has_value());
  EXPECT_EQ(dcal::parameter_file_text(none, iso_only()).find("replicas"), std::string::npos);
}

TEST(Replicas, AReplicaThatCannotBeFittedIsAWarningNotAFailure) {
  demcal::records::RunRecord run;
  add_replica(run, synthetic::make_run(1e-3, 1e-4, 6), 1);
  demcal::records::RunRecord broken = synthetic::make_run(1e-3, 1e-4, 7);
  broken.tests.resize(1);                              // the iso test only
  broken.tests[0].mode = demcal::records::Mode::kUni;  // nothing of mode iso left in this replica
  add_replica(run, broken, 5);
  const dcal::CalibrationResult r = dcal::calibrate(run, iso_only());
  ASSERT_TRUE(r.report.replicas.has_value());
  ASSERT_EQ(r.report.replicas->failed.size(), 1U);
  EXPECT_EQ(r.report.replicas->failed[0].rfind("seed 5: ", 0), 0U) << r.report.replicas->failed[0];
  bool warned = false;
  for (const auto& w : r.report.warnings) {
    warned |= w.find("fewer than two replicas") != std::string::npos;
  }
  EXPECT_TRUE(warned);
}

// Replicas of one run, each calibrated alone without the spread machinery: the values the spread
// must be made of.
std::vector<dcal::CalibrationResult> each_alone(const std::vector<demcal::records::RunRecord>& runs,
                                                const dcal::CalibrationOptions& o,
                                                const dc::ModelParameters& initial) {
  std::vector<dcal::CalibrationResult> out;
  for (const auto& r : runs) {
    out.push_back(dcal::calibrate(r, o, initial));
  }
  return out;
}

std::size_t index_of(const dcal::ReplicaSpread& s, const std::string& name) {
  const auto it = std::find(s.parameters.begin(), s.parameters.end(), name);
  EXPECT_NE(it, s.parameters.end()) << name << " not in the spread";
  return it == s.parameters.end() ? 0 : static_cast<std::size_t>(it - s.parameters.begin());
}

const dcal::FormFit* chosen(const dcal::CalibrationReport& r, const std::string& quantity) {
  for (const auto& f : r.forms) {
    if (f.chosen && f.quantity == quantity) {
      return &f;
    }
  }
  return nullptr;
}

// The spread of `name` is the sample mean and standard deviation of the replicas `counted` (their
// indices) as fitted alone, and names every other replica in left_out with `why`.
void expect_spread_of(const dcal::ReplicaSpread& s, const std::string& name,
                      const std::vector<dcal::CalibrationResult>& alone,
                      const std::vector<std::size_t>& counted, const std::string& why) {
  const std::size_t j = index_of(s, name);
  double sum = 0.0;
  for (const std::size_t k : counted) {
    sum += alone[k].parameters.value(name);
  }
  const double n = static_cast<double>(counted.size());
  const double mean = sum / n;
  double ss = 0.0;
  for (const std::size_t k : counted) {
    ss += std::pow(alone[k].parameters.value(name) - mean, 2);
  }
  EXPECT_EQ(s.n[j], static_cast<int>(counted.size())) << name;
  EXPECT_NEAR(s.mean[j], mean, 1e-9 * std::abs(mean)) << name;
  if (counted.size() > 1) {
    EXPECT_NEAR(s.std_dev[j], std::sqrt(ss / (n - 1.0)), 1e-9 * std::abs(mean)) << name;
  } else {
    EXPECT_TRUE(std::isnan(s.std_dev[j])) << name << ": one replica has no spread";
  }
  ASSERT_EQ(s.left_out[j].size(), alone.size() - counted.size()) << name;
  std::size_t next = 0;
  for (std::size_t k = 0; k < alone.size(); ++k) {
    const bool in = std::find(counted.begin(), counted.end(), k) != counted.end();
    EXPECT_EQ(std::isnan(s.values[k][j]), !in) << name << ", replica " << k;
    if (in) {
      EXPECT_EQ(s.values[k][j], alone[k].parameters.value(name)) << name << ", replica " << k;
    } else {
      const std::string& l = s.left_out[j][next++];
      const std::string head = "seed " + std::to_string(s.seeds[k]) + ": ";
      EXPECT_EQ(l.rfind(head, 0), 0U) << l;
      EXPECT_NE(l.find(why), std::string::npos) << l;
    }
  }
}

bool has_warning(const std::vector<std::string>& warnings, const std::string& part) {
  return std::any_of(warnings.begin(), warnings.end(),
                     [&](const std::string& w) { return w.find(part) != std::string::npos; });
}

const std::vector<double> kNus = {0.68, 0.70, 0.72, 0.74, 0.76, 0.78};

// Without the global stages: the synthetic truth is near the default start, and each test
// calibrates seven times.
dcal::CalibrationOptions fast() {
  dcal::CalibrationOptions o;
  o.isotropic.solver.global.enabled = false;
  o.anisotropy.solver.global.enabled = false;
  return o;
}

// Replicas first_seed and first_seed + 1 from the default laws, first_seed + 2 from `third` (noise
// seeds noise, noise + 1, noise + 2): each alone in *runs, all three in the run returned.
demcal::records::RunRecord three_replicas(const shear_laws::Laws& third, unsigned noise,
                                          std::uint64_t first_seed,
                                          std::vector<demcal::records::RunRecord>* runs) {
  *runs = {shear_laws::make_run(1e-3, 1e-4, noise, shear_laws::Laws{}, kNus),
           shear_laws::make_run(1e-3, 1e-4, noise + 1, shear_laws::Laws{}, kNus),
           shear_laws::make_run(1e-3, 1e-4, noise + 2, third, kNus)};
  demcal::records::RunRecord run;
  run.demcal_version = "synthetic";
  for (std::size_t k = 0; k < runs->size(); ++k) {
    add_replica(run, (*runs)[k], first_seed + k);
  }
  return run;
}

// Seed 3's fabric saturates at negative F_max, which no linear form may have: it keeps its
// starting F_max (a linear form, as the pooled fit's, at 0.05 + 0 x), and that is no estimate.
TEST(Replicas, ACoefficientAReplicaCouldNotFitIsLeftOutOfItsSpread) {
  dcal::CalibrationOptions o = fast();
  o.anisotropy.forms = {dc::FormKind::kLinear};
  dc::ModelParameters initial;
  initial.set_form(dc::AnisotropyQuantity::kFMax, dc::FormKind::kLinear, std::vector{0.05, 0.0});
  shear_laws::Laws negative;
  negative.F_max = [](double) { return -0.03; };
  std::vector<demcal::records::RunRecord> runs;
  const demcal::records::RunRecord run = three_replicas(negative, 11, 1, &runs);
  const dcal::CalibrationResult r = dcal::calibrate(run, o, initial);
  const std::vector<dcal::CalibrationResult> alone = each_alone(runs, o, initial);
  // The scenario: seed 3 alone chose no F_max form and kept the starting values, of the pooled
  // fit's form; seeds 1 and 2 fitted the truth 0.05 + 0.2 x.
  ASSERT_EQ(chosen(alone[2].report, "F_max"), nullptr);
  ASSERT_EQ(alone[2].parameters.form(dc::AnisotropyQuantity::kFMax), dc::FormKind::kLinear);
  ASSERT_EQ(alone[2].parameters.value("F_max.a"), 0.05);
  ASSERT_EQ(r.parameters.form(dc::AnisotropyQuantity::kFMax), dc::FormKind::kLinear);
  ASSERT_NE(chosen(r.report, "F_max"), nullptr);
  for (std::size_t k = 0; k < 2; ++k) {
    EXPECT_NEAR(alone[k].parameters.value("F_max.a"), 0.05, 2e-3);
    EXPECT_NEAR(alone[k].parameters.value("F_max.b"), 0.2, 2e-2);
  }

  ASSERT_TRUE(r.report.replicas.has_value());
  const dcal::ReplicaSpread& s = *r.report.replicas;
  ASSERT_EQ(s.seeds, (std::vector<std::uint64_t>{1, 2, 3}));
  expect_spread_of(s, "F_max.a", alone, {0, 1}, "no admissible form for F_max");
  expect_spread_of(s, "F_max.b", alone, {0, 1}, "no admissible form for F_max");
  expect_spread_of(s, "beta_s.a", alone, {0, 1, 2}, "");
  expect_spread_of(s, "nu_c", alone, {0, 1, 2}, "");
  // Seed 3's own warnings are kept, prefixed by its seed; the pooled fit warns of the short count.
  EXPECT_TRUE(has_warning(s.warnings, "seed 3: anisotropy: no admissible form for F_max"));
  EXPECT_TRUE(has_warning(r.report.warnings, "F_max.a (n = 2)"));
  const std::string text = dcal::parameter_file_text(r, o);
  EXPECT_NE(text.find("seed 3: no admissible form for F_max"), std::string::npos);
  EXPECT_NE(text.find("seed 3: anisotropy: no admissible form for F_max"), std::string::npos);
}

// Seeds 5 and 6 have a beta_s that falls linearly, seed 7 one that falls exponentially: the
// replicas choose different forms, and a coefficient of one form (beta_s.a is the intercept of
// the linear form, the prefactor of the exponential) is not averaged with the other's.
TEST(Replicas, ReplicasThatChoseAnotherFormAreLeftOutOfItsCoefficients) {
  dcal::CalibrationOptions o = fast();
  o.anisotropy.forms = {dc::FormKind::kLinear, dc::FormKind::kExponential};
  shear_laws::Laws falling;
  falling.beta_s = [](double x) { return 60.0 * std::exp(-8.0 * x); };
  std::vector<demcal::records::RunRecord> runs;
  const demcal::records::RunRecord run = three_replicas(falling, 21, 5, &runs);
  const dcal::CalibrationResult r = dcal::calibrate(run, o);
  const std::vector<dcal::CalibrationResult> alone = each_alone(runs, o, dc::ModelParameters{});
  ASSERT_NE(chosen(r.report, "beta_s"), nullptr);
  const dc::FormKind pooled = r.parameters.form(dc::AnisotropyQuantity::kBetaS);
  // Each replica alone chooses the form of its truth.
  std::vector<std::size_t> same;
  for (std::size_t k = 0; k < alone.size(); ++k) {
    const dcal::FormFit* c = chosen(alone[k].report, "beta_s");
    ASSERT_NE(c, nullptr) << k;
    ASSERT_EQ(c->kind, k < 2 ? dc::FormKind::kLinear : dc::FormKind::kExponential) << k;
    if (c->kind == pooled) {
      same.push_back(k);
    }
  }
  EXPECT_NEAR(alone[2].parameters.value("beta_s.a"), 60.0, 1.0);
  EXPECT_NEAR(alone[2].parameters.value("beta_s.b"), -8.0, 0.2);
  const std::string other(dc::form_name(pooled == dc::FormKind::kLinear ? dc::FormKind::kExponential
                                                                        : dc::FormKind::kLinear));
  ASSERT_TRUE(r.report.replicas.has_value());
  const dcal::ReplicaSpread& s = *r.report.replicas;
  expect_spread_of(s, "beta_s.a", alone, same, "chose the " + other + " form of beta_s");
  expect_spread_of(s, "beta_s.b", alone, same, "chose the " + other + " form of beta_s");
  expect_spread_of(s, "s_max.a", alone, {0, 1, 2}, "");
}

}  // namespace
