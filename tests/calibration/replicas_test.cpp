// Replicas: records holding tests of several packings (a "seed" number per test) are fitted
// pooled and replica by replica; the spread is the sample mean and standard deviation of the
// replicas' own values. Two synthetic replicas made from different known parameters must give
// back each truth, their mean and their standard deviation.
#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "demcal/calibration/calibrate.hpp"
#include "synthetic.hpp"

namespace dcal = demcal::calibration;

namespace {

// The tests of `run` as replica `seed`: names prefixed as `demcal simulate` does.
void AddReplica(demcal::records::RunRecord& into, demcal::records::RunRecord run,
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

dcal::CalibrationOptions IsoOnly() {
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
  AddReplica(run, synthetic::MakeRun(1e-4, 1e-5, 3, b), 9);  // file order is not seed order
  AddReplica(run, synthetic::MakeRun(1e-4, 1e-5, 4, a), 2);
  const dcal::CalibrationResult r = dcal::Calibrate(run, IsoOnly());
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
  const std::string text = dcal::ParameterFileText(r, IsoOnly());
  EXPECT_NE(text.find("[calibration.replicas]"), std::string::npos);
  EXPECT_NE(text.find("[calibration.replicas.parameters.nu_c]"), std::string::npos);
  EXPECT_NE(dcal::SummaryText(r).find("replicas: 2 fitted alone (seeds 2 9)"), std::string::npos);
}

TEST(Replicas, OneSeedOrNoSeedsMeansNoSpread) {
  demcal::records::RunRecord one;
  AddReplica(one, synthetic::MakeRun(1e-3, 1e-4, 5), 1);
  EXPECT_FALSE(dcal::Calibrate(one, IsoOnly()).report.replicas.has_value());
  const dcal::CalibrationResult none =
      dcal::Calibrate(synthetic::MakeRun(1e-3, 1e-4, 5), IsoOnly());
  EXPECT_FALSE(none.report.replicas.has_value());
  EXPECT_EQ(dcal::ParameterFileText(none, IsoOnly()).find("replicas"), std::string::npos);
}

TEST(Replicas, AReplicaThatCannotBeFittedIsAWarningNotAFailure) {
  demcal::records::RunRecord run;
  AddReplica(run, synthetic::MakeRun(1e-3, 1e-4, 6), 1);
  demcal::records::RunRecord broken = synthetic::MakeRun(1e-3, 1e-4, 7);
  broken.tests.resize(1);        // the iso test only
  broken.tests[0].mode = "uni";  // nothing of mode iso left in this replica
  AddReplica(run, broken, 5);
  const dcal::CalibrationResult r = dcal::Calibrate(run, IsoOnly());
  ASSERT_TRUE(r.report.replicas.has_value());
  ASSERT_EQ(r.report.replicas->failed.size(), 1U);
  EXPECT_EQ(r.report.replicas->failed[0].rfind("seed 5: ", 0), 0U) << r.report.replicas->failed[0];
  bool warned = false;
  for (const auto& w : r.report.warnings) {
    warned |= w.find("fewer than two replicas") != std::string::npos;
  }
  EXPECT_TRUE(warned);
}

}  // namespace
