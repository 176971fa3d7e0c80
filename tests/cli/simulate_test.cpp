// End-to-end tests of `demcal simulate`: a tiny programme, its records, resume, config errors.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "cli_helpers.hpp"
#include "demcal/records/hdf5_io.hpp"
#include "demcal/records/schema.hpp"

namespace {

namespace fs = std::filesystem;
using demcal::records::Column;
using demcal::records::RunRecord;
using demcal::records::TestRecord;
using namespace demcal::cli_test;

const std::string kTiny = tiny_config();

const std::vector<double>& col(const TestRecord& t, demcal::records::Column column) {
  return t.series.at(column).values;
}

// `b` holds the tests of `a`, complete, in the same order, with every column bitwise equal and the
// same end states (positions and velocities of each test's end snapshot): the engine is
// deterministic whatever the thread count, and a resumed test restarts from its checkpoint's
// exact state.
void expect_same_series_and_end_states(const RunRecord& a, const RunRecord& b) {
  ASSERT_EQ(b.tests.size(), a.tests.size());
  for (std::size_t i = 0; i < a.tests.size(); ++i) {
    const TestRecord &x = a.tests[i], &y = b.tests[i];
    ASSERT_EQ(x.name, y.name);
    EXPECT_TRUE(y.complete) << y.name;
    ASSERT_EQ(x.series.columns().size(), y.series.columns().size()) << x.name;
    for (std::size_t c = 0; c < x.series.columns().size(); ++c) {
      EXPECT_EQ(x.series.columns()[c].name, y.series.columns()[c].name) << x.name;
      EXPECT_EQ(x.series.columns()[c].values, y.series.columns()[c].values)
          << x.name << " column " << x.series.columns()[c].name;
    }
    const std::string end = x.name + ".end";
    ASSERT_NE(a.find_snapshot(end), nullptr) << end;
    ASSERT_NE(b.find_snapshot(end), nullptr) << end;
    EXPECT_EQ(a.find_snapshot(end)->x, b.find_snapshot(end)->x) << end;
    EXPECT_EQ(a.find_snapshot(end)->vz, b.find_snapshot(end)->vz) << end;
  }
}

class TinyRun : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    config_ = write_file("tiny.toml", kTiny);
    path_ = scratch("tiny.h5").string();
    const Result r =
        run_demcal("simulate " + config_ + " -o " + path_ + " --overwrite -q --threads 2");
    ASSERT_EQ(r.code, 0) << r.output;
    run_ = new RunRecord(demcal::records::read_run(path_));
  }
  static void TearDownTestSuite() { delete run_; }
  static const TestRecord& test(const std::string& name) {
    const TestRecord* t = run_->find_test(name);
    if (!t) throw std::runtime_error("no test " + name);
    return *t;
  }
  static std::string config_, path_;
  static RunRecord* run_;
};
std::string TinyRun::config_, TinyRun::path_;
RunRecord* TinyRun::run_ = nullptr;

TEST_F(TinyRun, FileHasEveryTestCompleteWithEveryColumnAndProvenance) {
  const std::vector<std::string> names = {"prepare",    "iso",        "uni",       "d2_nu0.700",
                                          "d2_nu0.740", "d3_nu0.700", "d3_nu0.740"};
  ASSERT_EQ(run_->tests.size(), names.size());
  for (std::size_t i = 0; i < names.size(); ++i) {
    EXPECT_EQ(run_->tests[i].name, names[i]);
    EXPECT_TRUE(run_->tests[i].complete);
    EXPECT_GT(run_->tests[i].series.rows(), 3u);
    for (const char* c :
         {"time", "nu", "eps_v", "eps_dev", "sigma_c_xx", "sigma_k_zz", "P", "p_star", "s",
          "C_star", "phi_r", "C", "F_xx", "F_dev", "E_kin", "inertial_number", "kinetic_ratio"})
      EXPECT_TRUE(run_->tests[i].series.has(c)) << names[i] << " lacks " << c;
    EXPECT_TRUE(run_->tests[i].numbers.count("groups.dt_over_tc"));
  }
  EXPECT_EQ(run_->config_text, kTiny);
  EXPECT_EQ(run_->seed, 3u);
  EXPECT_FALSE(run_->end_time.empty());
  EXPECT_NEAR(run_->parameters.at("particles.count"), 250.0, 0.0);
  ASSERT_NE(run_->find_snapshot("prepared"), nullptr);
  ASSERT_NE(run_->find_snapshot("iso_nu0.700"), nullptr);
  EXPECT_EQ(run_->find_snapshot("prepared")->x.size(), 250u);
  EXPECT_EQ(test("d2_nu0.700").start_state, "iso_nu0.700");
}

TEST_F(TinyRun, DeviatoricTestsConserveVolumeAndUniaxialMovesOnlyZ) {
  for (const char* name : {"d2_nu0.700", "d2_nu0.740", "d3_nu0.700", "d3_nu0.740"}) {
    const TestRecord& t = test(name);
    const auto &lx = col(t, Column::kLx), &ly = col(t, Column::kLy), &lz = col(t, Column::kLz);
    const double v0 = lx[0] * ly[0] * lz[0];
    for (std::size_t k = 0; k < lx.size(); ++k)
      EXPECT_NEAR(lx[k] * ly[k] * lz[k] / v0, 1.0, 1e-12) << name << " sample " << k;
    EXPECT_NEAR(col(t, Column::kEpsDev).back(), 0.1, 1e-3) << name;
  }
  const TestRecord& uni = test("uni");
  for (std::size_t k = 0; k < uni.series.rows(); ++k) {
    EXPECT_EQ(col(uni, Column::kLx)[k], col(uni, Column::kLx)[0]);
    EXPECT_EQ(col(uni, Column::kLy)[k], col(uni, Column::kLy)[0]);
  }
  EXPECT_NEAR(*std::max_element(col(uni, Column::kNu).begin(), col(uni, Column::kNu).end()), 0.76,
              1e-4);
}

// ISO from the prepared state (nu = 0.673, jammed) to 0.76 and back to 0.64, sampled every
// delta nu = 0.007 or so.
TEST_F(TinyRun, PressureRisesAboveJammingAndVanishesInTheGas) {
  // The gas at nu = 0.3 starts at rest without overlaps: no contact and no kinetic stress.
  EXPECT_LE(std::abs(col(test("prepare"), Column::kPStar).front()), 1e-15);
  const TestRecord& iso = test("iso");
  const auto& nu = col(iso, Column::kNu);
  const auto& ps = col(iso, Column::kPStar);
  const auto& cs = col(iso, Column::kCStar);
  const auto& phi = col(iso, Column::kPhiR);
  const auto& kr = col(iso, Column::kKineticRatio);
  const std::size_t top = std::max_element(nu.begin(), nu.end()) - nu.begin();
  ASSERT_GT(top, 5u);
  ASSERT_GT(nu.size(), top + 5);
  // A jammed packing is stiff: p* rises at every sample of the compression and falls at every
  // sample of the decompression while the network lasts (C* > 0). Each sample moves p* by about
  // p* delta nu / (nu - nu_c), over 5 % here, far above the fluctuations of states at E_kin/E_el
  // of 1e-2 or less.
  for (std::size_t k = 1; k <= top; ++k) EXPECT_GT(ps[k], ps[k - 1]) << "compression, sample " << k;
  for (std::size_t k = top + 1; k < nu.size() && cs[k] > 0.0; ++k)
    EXPECT_LT(ps[k], ps[k - 1]) << "decompression, sample " << k;
  // Decompressed to nu = 0.64, below jamming: no particle keeps 4 contacts (C* = 0, phi_r = 1),
  // and what pressure is left is a gas's: mostly kinetic (sigma_k, m v v / V), 5 orders of
  // magnitude below the jammed pressure at the top.
  EXPECT_EQ(cs.back(), 0.0);
  EXPECT_EQ(phi.back(), 1.0);
  EXPECT_LT(ps.back(), 1e-5 * ps[top]);
  const double kinetic = col(iso, Column::kSigmaKXx).back() + col(iso, Column::kSigmaKYy).back() +
                         col(iso, Column::kSigmaKZz).back();
  EXPECT_GT(kinetic, 0.5 * 3.0 * col(iso, Column::kP).back());
  // Frictionless spheres jam isostatic, C* -> 6 as p* -> 0 (docs/theory.md), and with linear
  // contacts the excess coordination grows as sqrt(p*). So over the quasi-static jammed states
  // (E_kin/E_el <= 1e-2, p* > 1e-4) C* = C_J + A sqrt(p*) with C_J the isostatic 6 (a finite
  // packing of N4 particles in a periodic cell needs 3 (N4 - 1) + 1 contacts, C* >= 6 - 4 / N4),
  // A > 0, and every state within a few tenths of that line. States off equilibrium (the
  // decompression near unjamming, E_kin/E_el up to 0.6) may be hypostatic and are left out.
  const double n = run_->parameters.at("particles.count");
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  std::vector<std::size_t> quasi_static;
  for (std::size_t k = 0; k < nu.size(); ++k) {
    if (!(ps[k] > 1e-4 && kr[k] <= 1e-2)) continue;
    quasi_static.push_back(k);
    EXPECT_GE(cs[k], 6.0 - 4.0 / (n * (1.0 - phi[k]))) << "sample " << k;
    const double x = std::sqrt(ps[k]);
    sx += x;
    sy += cs[k];
    sxx += x * x;
    sxy += x * cs[k];
  }
  ASSERT_GE(quasi_static.size(), 15u);
  const double m = static_cast<double>(quasi_static.size());
  const double slope = (sxy - sx * sy / m) / (sxx - sx * sx / m);
  const double c_j = (sy - slope * sx) / m;
  EXPECT_NEAR(c_j, 6.0, 0.3) << "C* extrapolated to p* = 0 (slope " << slope << ")";
  EXPECT_GT(slope, 0.0);
  for (const std::size_t k : quasi_static)
    EXPECT_NEAR(cs[k], c_j + slope * std::sqrt(ps[k]), 0.3) << "sample " << k;
}

TEST_F(TinyRun, ResumeAfterInterruptionGivesBitwiseTheSameRecords) {
  const std::string path = scratch("resumed.h5").string();
  Result r = run_demcal("simulate " + config_ + " -o " + path +
                        " --overwrite -q --threads 2 --stop-after-checkpoints 4");
  ASSERT_EQ(r.code, 3) << r.output;
  EXPECT_NE(r.output.find("--resume"), std::string::npos) << r.output;
  const RunRecord partial = demcal::records::read_run(path);
  bool any_incomplete = false;
  for (const auto& t : partial.tests) any_incomplete |= !t.complete;
  EXPECT_TRUE(any_incomplete);
  r = run_demcal("simulate " + config_ + " -o " + path + " -q --resume --threads 1");
  ASSERT_EQ(r.code, 0) << r.output;
  expect_same_series_and_end_states(*run_, demcal::records::read_run(path));
}

// seeds = [3, 4]: two replicas in one file, each test and snapshot prefixed "s<seed>."; replica
// 3 is the run with seed = 3, test for test and bitwise (the suite's run uses seed 3).
TEST_F(TinyRun, ReplicasAreTheRunsOfTheirSeedsUnderPrefixedNames) {
  std::string text = kTiny;
  const auto at = text.find("seed = 3");
  ASSERT_NE(at, std::string::npos);
  text.replace(at, 8, "seeds = [3, 4]");
  const std::string path = scratch("replicas.h5").string();
  const Result r = run_demcal("simulate " + write_file("replicas.toml", text) + " -o " + path +
                              " --overwrite -q --threads 2");
  ASSERT_EQ(r.code, 0) << r.output;
  const RunRecord rep = demcal::records::read_run(path);
  ASSERT_EQ(rep.tests.size(), 2 * run_->tests.size());
  for (const TestRecord& a : run_->tests) {
    const TestRecord* b = rep.find_test("s3." + a.name);
    const TestRecord* c = rep.find_test("s4." + a.name);
    ASSERT_NE(b, nullptr) << a.name;
    ASSERT_NE(c, nullptr) << a.name;
    EXPECT_EQ(b->numbers.at("seed"), 3.0);
    EXPECT_EQ(c->numbers.at("seed"), 4.0);
    EXPECT_EQ(b->start_state, a.start_state.empty() ? "" : "s3." + a.start_state);
    for (std::size_t k = 0; k < a.series.columns().size(); ++k)
      EXPECT_EQ(a.series.columns()[k].values, b->series.columns()[k].values)
          << a.name << " column " << a.series.columns()[k].name;
    ASSERT_NE(rep.find_snapshot("s3." + a.name + ".end"), nullptr);
    EXPECT_EQ(run_->find_snapshot(a.name + ".end")->x,
              rep.find_snapshot("s3." + a.name + ".end")->x);
    // The other replica is another packing.
    EXPECT_NE(run_->find_snapshot(a.name + ".end")->x,
              rep.find_snapshot("s4." + a.name + ".end")->x);
  }
  EXPECT_NE(rep.find_snapshot("s4.iso_nu0.700"), nullptr);
}

// `demcal run`: records, parameters and report from one command; an interrupted run resumes to
// the records of the uninterrupted run (`demcal simulate` of the same config), bitwise.
TEST(Run, TinyProgrammeEndToEndAndResume) {
  const std::string cfg = write_file("run.toml", kTiny);
  const fs::path out = scratch("run_out");
  fs::remove_all(out);
  Result r = run_demcal("run " + cfg + " -o " + out.string() + " -q --stop-after-checkpoints 3");
  ASSERT_EQ(r.code, 3) << r.output;
  EXPECT_NE(r.output.find("demcal run " + cfg + " -o " + out.string() + " --resume"),
            std::string::npos)
      << r.output;
  EXPECT_FALSE(fs::exists(out / "parameters.toml"));
  bool interrupted = false;
  for (const auto& t : demcal::records::read_run((out / "records.h5").string()).tests)
    interrupted |= !t.complete;
  EXPECT_TRUE(interrupted) << "the first run finished: nothing was resumed";
  r = run_demcal("run " + cfg + " -o " + out.string() + " -q --resume");
  ASSERT_EQ(r.code, 0) << r.output;
  for (const char* f : {"records.h5", "parameters.toml", "report/index.html"})
    EXPECT_TRUE(fs::exists(out / f)) << f;
  const std::string whole = scratch("run_whole.h5").string();
  r = run_demcal("simulate " + cfg + " -o " + whole + " --overwrite -q");
  ASSERT_EQ(r.code, 0) << r.output;
  expect_same_series_and_end_states(demcal::records::read_run(whole),
                                    demcal::records::read_run((out / "records.h5").string()));
  std::ifstream p(out / "parameters.toml");
  const std::string params((std::istreambuf_iterator<char>(p)), std::istreambuf_iterator<char>());
  EXPECT_NE(params.find("nu_c"), std::string::npos);
  EXPECT_NE(params.find("records_sha256"), std::string::npos);
  // The calibrated parameters read back into `demcal predict`.
  r = run_demcal("predict " + (out / "parameters.toml").string() +
                 " --path iso --nu0 0.68 --nu-max 0.75 -o " + (out / "pred.csv").string());
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_TRUE(fs::exists(out / "pred.csv"));
}

TEST(SimulateConfig, ErrorsNameTheKeyLineAndAllowedValues) {
  struct Case {
    std::string text, expect;
  };
  const std::vector<Case> cases = {
      {"[iso]\nnu_maxx = 0.8\n",
       "bad.toml:2: iso.nu_maxx: unknown key; did you mean 'iso.nu_max'?"},
      {"[particles]\ncount = \"many\"\n",
       "bad.toml:2: particles.count: got \"many\", expected an integer"},
      {"[material]\nstiffness = -3\n", "material.stiffness: value -3 is out of range"},
      {"[iso]\nnu_max = 0.6\n", "iso.nu_max = 0.6: expected a value in (prepare.nu_0 = 0.673, 1)"},
      {"[deviatoric]\nmodes = [\"d4\"]\n", "deviatoric.modes: entry \"d4\" is not allowed"},
      {"[uni]\nrate = 1.0\nrate_tc = 1e-4\n", "give either uni.rate (1/time) or uni.rate_tc"},
      {"[integration]\ndt = 1e-5\n", "explicit-damping limit"},
      {"[safety]\nmax_kinetic_energy = 0\n",
       "bad.toml:2: safety.max_kinetic_energy: value 0 is out of range"},
      {"[safety]\nmax_kinetc_energy = 1\n", "did you mean 'safety.max_kinetic_energy'?"},
      {"[iso\n", "bad.toml:1:5: TOML syntax error"},
      {"[particles]\nseed = 1\nseeds = [2, 3]\n",
       "particles.seeds: give either seed or seeds (replicas), not both"},
      {"[particles]\nseeds = [2, 3, 2]\n", "particles.seeds: seed 2 is listed twice"},
      {"[particles]\nseeds = []\n", "particles.seeds: expected at least one seed"},
      {"[particles]\ncount = 40\n", "particles.count = 40 is too small for this programme: at "},
      // Found by the config fuzzer: <r>^3 underflows, the box side is 0 and the particle count
      // it would need is infinite.
      {"[particles]\nmean_radius = 1e-300\n",
       "particles.mean_radius = 1e-300 gives a box side of 0 at "},
      {"[particles]\nseeds = [1.5]\n",
       "particles.seeds: entry 1.5 is not allowed, expected "
       "integers in [0, "},
      {"[[custom]]\nname = \"c\"\nstart = \"nowhere\"\ndirection = [1, 0, 0]\nrate = 1.0\nstrain = "
       "0.1\n",
       "test 'c' starts from 'nowhere', which no earlier test produces"},
  };
  for (const Case& c : cases) {
    const std::string cfg = write_file("bad.toml", c.text);
    const std::string out = scratch("bad.h5").string();
    fs::remove(out);
    const Result r = run_demcal("simulate " + cfg + " -o " + out);
    EXPECT_EQ(r.code, 2) << c.text << r.output;
    EXPECT_NE(r.output.find(c.expect), std::string::npos) << "expected '" << c.expect << "' in:\n"
                                                          << r.output;
    EXPECT_FALSE(fs::exists(out)) << "a failed config must not create " << out;
  }
}

// A test whose state becomes unphysical stops with a diagnostic; the finished tests stay in the
// records and the exit code is 1. The tiny programme's preparation stays below 0.11 <r> of
// overlap, its isotropic compression to nu = 0.76 goes above 0.25 <r>.
TEST(SimulateFailure, OverlapLimitStopsTheTestAndKeepsFinishedOnes) {
  const std::string cfg = write_file("fail.toml", kTiny + "[safety]\nmax_overlap = 0.2\n");
  const std::string out = scratch("fail.h5").string();
  const Result r = run_demcal("simulate " + cfg + " -o " + out + " --overwrite -q --threads 1");
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find("exceeds the limit 0.2 <r>"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("likely cause"), std::string::npos) << r.output;
  const RunRecord run = demcal::records::read_run(out);
  const TestRecord* prep = run.find_test("prepare");
  ASSERT_NE(prep, nullptr);
  EXPECT_TRUE(prep->complete);
  EXPECT_NE(run.find_snapshot("prepared"), nullptr);
}

// A kinetic energy that grows far beyond the quasi-static range stops the test. UNI at
// rate * t_c = 1 reaches E_kin = 0.017 N 1/2 k <r>^2, the preparation and ISO stay below 2e-4 of
// it; with the limit at 2e-3 UNI stops, and the tests before it (one thread: in order) stay.
TEST(SimulateFailure, KineticEnergyBlowUpStopsTheTestAndKeepsFinishedOnes) {
  std::string text = kTiny;
  const std::string uni_rate = "[uni]\nnu_max = 0.76\nrate_tc = 1e-3\n";
  ASSERT_NE(text.find(uni_rate), std::string::npos);
  text.replace(text.find(uni_rate), uni_rate.size(), "[uni]\nnu_max = 0.76\nrate_tc = 1.0\n");
  const std::string cfg = write_file("ke.toml", text + "[safety]\nmax_kinetic_energy = 2e-3\n");
  const std::string out = scratch("ke.h5").string();
  const Result r = run_demcal("simulate " + cfg + " -o " + out + " --overwrite -q --threads 1");
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.errors.find("test 'uni' failed: test 'uni', stage 1 'compress', step "),
            std::string::npos)
      << r.errors;
  EXPECT_NE(r.errors.find("N 1/2 k <r>^2 exceeds the limit 0.002 N 1/2 k <r>^2; fastest particle"),
            std::string::npos)
      << r.errors;
  EXPECT_NE(r.errors.find("likely cause: an unstable time step"), std::string::npos) << r.errors;
  EXPECT_NE(r.errors.find("strain rate too high (rate * t_c = "), std::string::npos) << r.errors;
  const RunRecord run = demcal::records::read_run(out);
  for (const char* name : {"prepare", "iso"}) {
    const TestRecord* t = run.find_test(name);
    ASSERT_NE(t, nullptr) << name;
    EXPECT_TRUE(t->complete) << name;
  }
  EXPECT_NE(run.find_snapshot("prepared"), nullptr);
  const TestRecord* uni = run.find_test("uni");
  EXPECT_TRUE(uni == nullptr || !uni->complete);
}

TEST(SimulateConfig, ExistingOutputNeedsResumeOrOverwrite) {
  const std::string out = write_file("exists.h5", "precious");
  const std::string cfg = write_file("ok.toml", kTiny);
  const Result r = run_demcal("simulate " + cfg + " -o " + out);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("use --resume"), std::string::npos) << r.output;
  std::ifstream f(out);
  std::string content;
  f >> content;
  EXPECT_EQ(content, "precious");
}

}  // namespace
