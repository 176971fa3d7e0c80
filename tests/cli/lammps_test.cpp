// `demcal export lammps` / `demcal import lammps`: the tiny programme run by LAMMPS (skipped when
// `lmp` is not on PATH) against demcal's own run of the same config, the contact law of the
// shared LAMMPS writer against demcal's on a jammed state, and the importer's errors.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "cli_helpers.hpp"
#include "demcal/dem/system.hpp"
#include "demcal/records/hdf5_io.hpp"
#include "demcal/records/schema.hpp"
#include "lammps_helpers.hpp"

namespace {

namespace fs = std::filesystem;
using demcal::records::Column;
using demcal::records::RunRecord;
using demcal::records::TestRecord;
using namespace demcal::cli_test;
using demcal::run::lammps::testing::frame;

bool have_lmp() {
  return std::system("command -v lmp > /dev/null 2>&1") == 0;
}

int run_shell(const std::string& cmd) {
  const int status = std::system(cmd.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

const std::vector<double>& col(const TestRecord& t, demcal::records::Column column) {
  return t.series.at(column).values;
}

const TestRecord& test(const RunRecord& run, const std::string& name) {
  const TestRecord* t = run.find_test(name);
  if (!t) throw std::runtime_error("no test " + name);
  return *t;
}

// The tiny programme with another seed, reduced to the tests the p* comparison reads (prepare,
// iso): the spread runs cost half as much.
std::string with_seed(const std::string& config, int seed) {
  std::string s = config;
  auto replace = [&](const std::string& from, const std::string& to) {
    const auto at = s.find(from);
    if (at == std::string::npos) throw std::runtime_error("tiny.toml has no '" + from + "'");
    s.replace(at, from.size(), to);
  };
  replace("seed = 3", "seed = " + std::to_string(seed));
  replace("[uni]\n", "[uni]\nenabled = false\n");
  replace("snapshots = [0.70, 0.74]", "snapshots = []");
  return s;
}

void ImportedRecordsHaveDemcalsTestsColumnsAndProvenance(const RunRecord* lammps_,
                                                         const RunRecord* demcal_) {
  ASSERT_EQ(lammps_->tests.size(), demcal_->tests.size());
  for (std::size_t i = 0; i < demcal_->tests.size(); ++i) {
    const TestRecord& d = demcal_->tests[i];
    const TestRecord& l = lammps_->tests[i];
    EXPECT_EQ(l.name, d.name);
    EXPECT_EQ(l.mode, d.mode);
    EXPECT_EQ(l.direction, d.direction);
    EXPECT_EQ(l.start_state, d.start_state);
    EXPECT_EQ(l.strings.at("stages"), d.strings.at("stages"));
    EXPECT_TRUE(l.complete);
    ASSERT_EQ(l.series.columns().size(), d.series.columns().size());
    for (std::size_t c = 0; c < d.series.columns().size(); ++c) {
      EXPECT_EQ(l.series.columns()[c].name, d.series.columns()[c].name);
      EXPECT_EQ(l.series.columns()[c].unit, d.series.columns()[c].unit);
    }
    // The same stages in the same order, each with at least its end sample.
    std::vector<double> ls = col(l, Column::kStage), ds = col(d, Column::kStage);
    ls.erase(std::unique(ls.begin(), ls.end()), ls.end());
    ds.erase(std::unique(ds.begin(), ds.end()), ds.end());
    EXPECT_EQ(ls, ds) << d.name;
    EXPECT_NE(l.strings.at("engine").find("LAMMPS ("), std::string::npos) << l.strings.at("engine");
  }
  EXPECT_EQ(lammps_->config_text, demcal_->config_text);
  EXPECT_EQ(lammps_->seed, demcal_->seed);
  EXPECT_NE(lammps_->host.find("LAMMPS"), std::string::npos) << lammps_->host;
  EXPECT_EQ(lammps_->parameters.at("engine.lammps"), 1.0);
  for (const char* s : {"prepared", "iso_nu0.700", "iso_nu0.740", "prepare.end", "iso.end"}) {
    ASSERT_NE(lammps_->find_snapshot(s), nullptr) << s;
    EXPECT_EQ(lammps_->find_snapshot(s)->x.size(), 250u);
  }
}

// The box path is independent of the particles: every strain stage takes as many steps as in
// demcal, and the snapshots at volume-fraction crossings have the same box to round-off.
void StrainStagesAndCrossingsMatchDemcalsBoxPath(const RunRecord* lammps_,
                                                 const RunRecord* demcal_) {
  for (const TestRecord& d : demcal_->tests) {
    const TestRecord& l = test(*lammps_, d.name);
    // Steps from the first sample of each stage's predecessor end to the stage's end.
    auto stage_lengths = [](const TestRecord& t) {
      std::map<int, double> end;
      const auto& st = col(t, Column::kStage);
      const auto& step = col(t, Column::kStep);
      for (std::size_t k = 0; k < st.size(); ++k) end[static_cast<int>(st[k])] = step[k];
      std::map<int, double> len;
      double prev = step.front();
      for (const auto& [s, e] : end) {
        len[s] = e - prev;
        prev = e;
      }
      return len;
    };
    const auto dl = stage_lengths(d), ll = stage_lengths(l);
    const std::vector<std::string> labels = [&] {
      std::vector<std::string> v;
      std::stringstream ss(d.strings.at("stages"));
      std::string item;
      while (std::getline(ss, item, ';')) v.push_back(item);
      return v;
    }();
    for (const auto& [s, n] : dl) {
      if (labels.at(static_cast<std::size_t>(s)).find("relax") != std::string::npos) continue;
      EXPECT_EQ(ll.at(s), n) << d.name << " stage " << s + 1 << " (" << labels[s] << ")";
    }
  }
  for (const char* s : {"iso_nu0.700", "iso_nu0.740"})
    for (int k = 0; k < 3; ++k)
      EXPECT_NEAR(lammps_->find_snapshot(s)->lengths[k] / demcal_->find_snapshot(s)->lengths[k],
                  1.0, 1e-12)
          << s;
}

// p*(nu) on the isotropic branch. The two engines start from the same gas but their
// trajectories diverge chaotically, so the LAMMPS run is one more realisation of the packing
// at N = 250: its p* may differ from demcal's as much as demcal's runs of other seeds differ.
// The measure: the RMS over the jammed samples (p* > 2e-3, both branches) of the relative
// difference from demcal's run of the same seed. The LAMMPS run must lie within the spread of
// the other seeds (at most 1.5 times their largest RMS) and within 10 % absolutely, with a mean
// difference below 10 %. This catches errors of geometry and kinematics (radius or diameter,
// box path, positions, sampling); p* = 2<r>/(3k) tr(sigma) of a slow strain-controlled test
// hardly depends on k, gamma or the masses, which the round-off test below checks instead.
void PStarOnTheIsoBranchAgreesWithinTheSeedToSeedSpread(const RunRecord* lammps_,
                                                        const RunRecord* demcal_,
                                                        const std::vector<RunRecord*>& spread_) {
  const TestRecord& ref = test(*demcal_, "iso");
  auto rms = [&](const TestRecord& t, double* mean_signed) {
    const auto &nu_r = col(ref, Column::kNu), &p_r = col(ref, Column::kPStar);
    const auto &nu_t = col(t, Column::kNu), &p_t = col(t, Column::kPStar);
    const auto& stage_t = col(t, Column::kStage);
    const auto& stage_r = col(ref, Column::kStage);
    double sum = 0.0, sum_signed = 0.0;
    int n = 0;
    // The iso box path is the same in every run of the same N and nu targets up to the box of
    // the start; match samples by branch and the nearest nu.
    for (std::size_t k = 0; k < nu_t.size(); ++k) {
      std::size_t best = nu_r.size();
      for (std::size_t j = 0; j < nu_r.size(); ++j)
        if (stage_r[j] == stage_t[k] &&
            (best == nu_r.size() || std::abs(nu_r[j] - nu_t[k]) < std::abs(nu_r[best] - nu_t[k])))
          best = j;
      if (best == nu_r.size() || std::abs(nu_r[best] - nu_t[k]) > 2e-3) continue;
      if (p_r[best] < 2e-3 || p_t[k] < 2e-3) continue;
      const double rel = (p_t[k] - p_r[best]) / p_r[best];
      sum += rel * rel;
      sum_signed += rel;
      ++n;
    }
    EXPECT_GE(n, 15) << t.name << ": too few jammed samples to compare";
    if (mean_signed) *mean_signed = sum_signed / std::max(n, 1);
    return std::sqrt(sum / std::max(n, 1));
  };
  double bias = 0.0;
  const double lammps_rms = rms(test(*lammps_, "iso"), &bias);
  double seeds_max = 0.0;
  std::string seeds;
  for (const RunRecord* r : spread_) {
    const double v = rms(test(*r, "iso"), nullptr);
    seeds_max = std::max(seeds_max, v);
    seeds.append(" ").append(std::to_string(v));
  }
  std::cout << "p* iso branch, RMS relative difference from demcal (same seed): LAMMPS "
            << lammps_rms << " (mean " << bias << "); demcal seeds 4-7:" << seeds << "\n";
  EXPECT_LE(lammps_rms, 1.5 * seeds_max);
  EXPECT_LE(lammps_rms, 0.10);
  EXPECT_LE(std::abs(bias), 0.10);
}

void FitRunsOnTheImportedRecords() {
  const std::string params = scratch("lammps_params.toml").string();
  fs::remove(params);
  const Result r = run_demcal("fit " + scratch("lammps_tiny.h5").string() + " -o " + params);
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_TRUE(fs::exists(params));
}

// The tiny programme exported, run by LAMMPS and imported, and demcal's own runs of it: the
// same seed, and further seeds for the sample-to-sample spread at this N.
class LammpsRun : public ::testing::Test {
 protected:
  static constexpr int kSpreadSeeds[] = {4, 5, 6, 7};

  static void SetUpTestSuite() {
    if (!have_lmp()) return;
    config_ = write_file("lammps_tiny.toml", tiny_config());
    dir_ = scratch("lammps_export").string();
    fs::remove_all(dir_);
    Result r = run_demcal("export lammps " + config_ + " -o " + dir_);
    ASSERT_EQ(r.code, 0) << r.output;
    ASSERT_EQ(run_shell("sh " + dir_ + "/run.sh > " + dir_ + "/run.out 2>&1"), 0)
        << read_file(dir_ + "/run.out");
    const std::string imported = scratch("lammps_tiny.h5").string();
    r = run_demcal("import lammps " + dir_ + " -o " + imported + " --overwrite");
    ASSERT_EQ(r.code, 0) << r.output;
    lammps_ = new RunRecord(demcal::records::read_run(imported));
    const std::string own = scratch("demcal_tiny.h5").string();
    r = run_demcal("simulate " + config_ + " -o " + own + " --overwrite -q --threads 2");
    ASSERT_EQ(r.code, 0) << r.output;
    demcal_ = new RunRecord(demcal::records::read_run(own));
    for (int seed : kSpreadSeeds) {
      const std::string c = write_file("lammps_tiny_seed.toml", with_seed(tiny_config(), seed));
      const std::string out = scratch("demcal_tiny_seed.h5").string();
      r = run_demcal("simulate " + c + " -o " + out + " --overwrite -q --threads 2");
      ASSERT_EQ(r.code, 0) << r.output;
      spread_.push_back(new RunRecord(demcal::records::read_run(out)));
    }
  }
  static void TearDownTestSuite() {
    delete lammps_;
    delete demcal_;
    for (auto* r : spread_) delete r;
  }
  void SetUp() override {
    if (!have_lmp())
      GTEST_SKIP() << "`lmp` (LAMMPS) is not on PATH: install the Debian package lammps to run "
                      "the LAMMPS comparison";
    ASSERT_NE(lammps_, nullptr);
    ASSERT_NE(demcal_, nullptr);
  }

  static std::string config_, dir_;
  static RunRecord* lammps_;
  static RunRecord* demcal_;
  static std::vector<RunRecord*> spread_;
};
std::string LammpsRun::config_, LammpsRun::dir_;
RunRecord* LammpsRun::lammps_ = nullptr;
RunRecord* LammpsRun::demcal_ = nullptr;
std::vector<RunRecord*> LammpsRun::spread_;

// One test (one process) for the whole LAMMPS run: ctest runs each test in its own process,
// and the run is the expensive part.
TEST_F(LammpsRun, TinyProgrammeImportsLikeDemcalsRun) {
  ImportedRecordsHaveDemcalsTestsColumnsAndProvenance(lammps_, demcal_);
  StrainStagesAndCrossingsMatchDemcalsBoxPath(lammps_, demcal_);
  PStarOnTheIsoBranchAgreesWithinTheSeedToSeedSpread(lammps_, demcal_, spread_);
  FitRunsOnTheImportedRecords();
}

// The LAMMPS model written by lammps_io against demcal's contact law on a jammed state (demcal's
// iso_nu0.740 snapshot, fluctuation velocities included): the forces of the state, and the
// state after 100 steps in a fixed box (velocity Verlet, dashpot, background damping), agree to
// round-off.
// Forces of the state and after 100 steps in a fixed box, LAMMPS against demcal, for the material
// `m` and the snapshot's velocities times vscale; returns demcal's forces on the state.
std::vector<double> CompareWithLammps(const demcal::records::Snapshot& snap,
                                      const demcal::dem::Material& m, double vscale,
                                      const std::string& name) {
  SCOPED_TRACE(name);
  demcal::dem::SystemOptions o;
  o.material = m;
  demcal::dem::Particles p;
  for (std::size_t i = 0; i < snap.x.size(); ++i) {
    p.add(snap.x[i], snap.y[i], snap.z[i], snap.radius[i], snap.density);
    p.vx[i] = vscale * snap.vx[i];
    p.vy[i] = vscale * snap.vy[i];
    p.vz[i] = vscale * snap.vz[i];
  }
  const demcal::dem::Vec3 L(snap.lengths[0], snap.lengths[1], snap.lengths[2]);
  demcal::dem::System sys(p, demcal::dem::PeriodicCell(L), o);
  std::vector<double> forces = sys.particles().fx;
  const fs::path dir = scratch("lammps_forces_" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  demcal::run::lammps::write_data(sys.particles(), L, snap.density, snap.name,
                                  (dir / "state.data").string());
  {
    std::ofstream in(dir / "in.forces");
    in << "units si\natom_style sphere\nboundary p p p\ncomm_modify vel yes\n"
       << "read_data state.data\n"
       << demcal::run::lammps::model_commands(o.material, sys.neighbor_list().skin(), sys.dt())
       << "run 0\nwrite_dump all custom forces.txt id fx fy fz modify sort id format float "
          "%.17g\nrun 100\nwrite_dump all custom after.dump "
       << demcal::run::lammps::kDumpColumns << " modify sort id format float %.17g\n";
  }
  EXPECT_EQ(run_shell("cd " + dir.string() + " && lmp -in in.forces -log log.lammps -screen none"),
            0)
      << read_file(dir / "log.lammps");
  std::ifstream f(dir / "forces.txt");
  std::string line;
  for (int k = 0; k < 9; ++k) std::getline(f, line);
  double fmax = 0.0, err = 0.0;
  std::size_t n = 0;
  long id = 0;
  double fx = 0, fy = 0, fz = 0;
  const auto& q = sys.particles();
  while (f >> id >> fx >> fy >> fz) {
    const auto i = static_cast<std::size_t>(id - 1);
    if (i >= q.size()) break;
    err = std::max({err, std::abs(fx - q.fx[i]), std::abs(fy - q.fy[i]), std::abs(fz - q.fz[i])});
    fmax = std::max({fmax, std::abs(q.fx[i]), std::abs(q.fy[i]), std::abs(q.fz[i])});
    ++n;
  }
  EXPECT_EQ(n, q.size());
  EXPECT_GT(fmax, 0.0);
  std::cout << name << ": first-step forces: max |f_demcal - f_lammps| / max |f| = " << err / fmax
            << "\n";
  EXPECT_LT(err / fmax, 1e-10);

  sys.run(100);
  demcal::run::lammps::DumpReader reader((dir / "after.dump").string());
  demcal::run::lammps::DumpFrame fr;
  EXPECT_TRUE(reader.next(fr));
  EXPECT_EQ(fr.size(), q.size());
  double dx = 0.0, dv = 0.0, vmax = 0.0;
  for (std::size_t k = 0; k < fr.size() && k < q.size(); ++k) {
    const auto i = static_cast<std::size_t>(fr.id[k] - 1);
    const double a[3] = {fr.x[k] - fr.lo.x(), fr.y[k] - fr.lo.y(), fr.z[k] - fr.lo.z()};
    const double b[3] = {q.x[i], q.y[i], q.z[i]};
    for (int c = 0; c < 3; ++c) {
      double d = a[c] - b[c];
      d -= L[c] * std::nearbyint(d / L[c]);
      dx = std::max(dx, std::abs(d));
    }
    const double va[3] = {fr.vx[k], fr.vy[k], fr.vz[k]};
    const double vb[3] = {q.vx[i], q.vy[i], q.vz[i]};
    for (int c = 0; c < 3; ++c) {
      dv = std::max(dv, std::abs(va[c] - vb[c]));
      vmax = std::max(vmax, std::abs(vb[c]));
    }
  }
  std::cout << name << ": after 100 steps: max position difference / <r> = " << dx / sys.r_mean()
            << ", max velocity difference / max |v| = " << dv / vmax << "\n";
  EXPECT_LT(dx / sys.r_mean(), 1e-10);
  EXPECT_LT(dv / vmax, 1e-7);
  return forces;
}

// The LAMMPS model written by lammps_io against demcal's contact law on a jammed state (demcal's
// iso_nu0.740 snapshot, fluctuation velocities included): the forces of the state, and the
// state after 100 steps in a fixed box (velocity Verlet, dashpot, background damping), agree to
// round-off; also with clip_attraction (limit_damping) on velocities 1000 times larger, where
// the clipping changes demcal's forces.
TEST(LammpsModel, ForcesAndAShortTrajectoryAgreeWithDemcalToRoundOff) {
  if (!have_lmp())
    GTEST_SKIP() << "`lmp` (LAMMPS) is not on PATH: install the Debian package lammps";
  const std::string config = write_file("lammps_model.toml", tiny_config());
  const std::string own = scratch("lammps_model.h5").string();
  const Result r = run_demcal("simulate " + config + " -o " + own + " --overwrite -q --threads 2");
  ASSERT_EQ(r.code, 0) << r.output;
  const RunRecord run = demcal::records::read_run(own);
  const demcal::records::Snapshot* snap = run.find_snapshot("iso_nu0.740");
  ASSERT_NE(snap, nullptr);
  demcal::dem::Material m;
  m.stiffness = run.parameters.at("material.stiffness");
  m.damping = run.parameters.at("material.damping");
  m.background_damping = run.parameters.at("material.background_damping");
  m.density = snap->density;
  (void)CompareWithLammps(*snap, m, 1.0, "plain");
  const std::vector<double> unclipped = CompareWithLammps(*snap, m, 1000.0, "fast");
  m.clip_attraction = true;
  const std::vector<double> clipped = CompareWithLammps(*snap, m, 1000.0, "fast_clipped");
  EXPECT_NE(clipped, unclipped) << "no contact was clipped: the clipped case tests nothing";
}

// --- Errors of `demcal import lammps` (no LAMMPS needed) ---

class ImportErrors : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = scratch("lammps_errors_export").string();
    fs::remove_all(dir_);
    config_ = write_file("lammps_errors.toml", tiny_config());
    const Result r = run_demcal("export lammps " + config_ + " -o " + dir_);
    ASSERT_EQ(r.code, 0) << r.output;
    out_ = scratch("lammps_errors.h5").string();
    fs::remove(out_);
  }
  // Runs the import; expects exit code 2, one line on stderr containing every part of `what`,
  // and no output file.
  void expect_error(const std::vector<std::string>& what) {
    const Result r = run_demcal("import lammps " + dir_ + " -o " + out_);
    EXPECT_EQ(r.code, 2) << r.output;
    EXPECT_EQ(std::count(r.errors.begin(), r.errors.end(), '\n'), 1) << r.errors;
    EXPECT_EQ(r.errors.rfind("demcal: error: ", 0), 0u) << r.errors;
    for (const std::string& w : what) EXPECT_NE(r.errors.find(w), std::string::npos) << r.errors;
    EXPECT_FALSE(fs::exists(out_));
    EXPECT_FALSE(fs::exists(out_ + ".tmp"));
  }
  std::string dir_, config_, out_;
};

TEST_F(ImportErrors, MissingDirectory) {
  dir_ = scratch("no_such_export").string();
  expect_error({"no_such_export", "not a directory"});
}

TEST_F(ImportErrors, MissingManifest) {
  fs::remove(fs::path(dir_) / "manifest.toml");
  expect_error({"manifest.toml", "missing", "export"});
}

TEST_F(ImportErrors, NotRunYetNamesTheFirstDump) {
  expect_error({"prepare.stage1.dump", "missing", "run.sh"});
}

TEST_F(ImportErrors, ManifestThatDoesNotMatchTheConfig) {
  // The config in the folder edited after the export.
  std::string text = tiny_config();
  text.replace(text.find("count = 250"), 11, "count = 300");
  std::ofstream(fs::path(dir_) / "config.toml") << text;
  expect_error({"manifest.toml", "particles = 250", "expected 300"});
}

TEST_F(ImportErrors, ManifestOfAnotherFormat) {
  std::string m = read_file(fs::path(dir_) / "manifest.toml");
  m.replace(m.find("version = 1"), 11, "version = 7");
  std::ofstream(fs::path(dir_) / "manifest.toml") << m;
  expect_error({"manifest.toml", "expected format", "version = 1"});
}

TEST_F(ImportErrors, TruncatedDumpNamesFileAndLine) {
  std::string dump = frame(0, 250);
  for (int k = 0; k < 4; ++k) dump.resize(dump.rfind('\n'));  // the last three atom lines
  dump += '\n';
  std::ofstream(fs::path(dir_) / "prepare.stage1.dump") << dump;
  expect_error({"prepare.stage1.dump:", "expected 250 atom lines", "truncated"});
}

TEST_F(ImportErrors, DumpThatStopsBeforeTheStageEnd) {
  std::ofstream(fs::path(dir_) / "prepare.stage1.dump") << frame(0, 250) << frame(500, 250);
  expect_error({"prepare.stage1.dump", "last frame at step 500", "expected"});
}

TEST_F(ImportErrors, DumpThatSkipsASamplePoint) {
  std::ofstream(fs::path(dir_) / "prepare.stage1.dump")
      << frame(0, 250) << frame(1000, 250) << frame(1500, 250);
  expect_error({"prepare.stage1.dump", "frame 2 at step 1000, expected step 500"});
}

// The frames' box must follow the stage's path (here: a compression, the box of the fake frames
// stays the same).
TEST_F(ImportErrors, DumpOffTheBoxPath) {
  std::ofstream(fs::path(dir_) / "prepare.stage1.dump")
      << frame(0, 250) << frame(500, 250) << frame(1000, 250);
  expect_error(
      {"prepare.stage1.dump", "frame at step 500 has L_x = 0.02, expected", "stage's box path"});
}

TEST_F(ImportErrors, ExistingOutputIsKept) {
  std::ofstream(out_) << "keep";
  const Result r = run_demcal("import lammps " + dir_ + " -o " + out_);
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.errors.find("--overwrite"), std::string::npos) << r.errors;
  EXPECT_EQ(read_file(out_), "keep");
}

}  // namespace
