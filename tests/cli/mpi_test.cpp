// `mpirun -np K demcal simulate`: the tests spread over the ranks give the records of the serial
// run, bitwise (the engine is the deterministic serial one, and a test depends only on its start
// state, which travels between ranks bitwise); interruption and resume work across ranks; input
// errors are reported once.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <cstring>
#include <string>

#include "cli_helpers.hpp"
#include "demcal/records/hdf5_io.hpp"

namespace {

using demcal::records::RunRecord;
using demcal::records::Snapshot;
using demcal::records::TestRecord;
using namespace demcal::cli_test;

// Bitwise equality of doubles (NaN included).
bool same_bits(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() &&
         (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0);
}

// Every field of every test, except what measures the machine (wall time, throughput).
void expect_same_tests(const RunRecord& a, const RunRecord& b) {
  ASSERT_EQ(a.tests.size(), b.tests.size());
  EXPECT_EQ(a.config_text, b.config_text);
  EXPECT_EQ(a.parameters, b.parameters);
  for (std::size_t i = 0; i < a.tests.size(); ++i) {
    const TestRecord &x = a.tests[i], &y = b.tests[i];
    SCOPED_TRACE("test " + x.name);
    ASSERT_EQ(x.name, y.name);
    EXPECT_EQ(x.mode, y.mode);
    EXPECT_EQ(x.direction, y.direction);
    EXPECT_EQ(x.start_state, y.start_state);
    EXPECT_TRUE(x.complete && y.complete);
    EXPECT_EQ(x.strings, y.strings);
    auto nx = x.numbers, ny = y.numbers;
    for (const char* k : {"wall_time_s", "particle_steps_per_s"}) {
      EXPECT_EQ(nx.erase(k), 1U) << k;
      EXPECT_EQ(ny.erase(k), 1U) << k;
    }
    EXPECT_EQ(nx, ny);
    ASSERT_EQ(x.series.columns().size(), y.series.columns().size());
    for (std::size_t c = 0; c < x.series.columns().size(); ++c) {
      EXPECT_EQ(x.series.columns()[c].name, y.series.columns()[c].name);
      EXPECT_TRUE(same_bits(x.series.columns()[c].values, y.series.columns()[c].values))
          << "column " << x.series.columns()[c].name;
    }
    ASSERT_EQ(x.snapshots.size(), y.snapshots.size());
    for (std::size_t s = 0; s < x.snapshots.size(); ++s) {
      const Snapshot &p = x.snapshots[s], &q = y.snapshots[s];
      EXPECT_EQ(p.name, q.name);
      EXPECT_EQ(p.step, q.step);
      EXPECT_EQ(p.lengths, q.lengths);
      for (auto m : {&Snapshot::x, &Snapshot::y, &Snapshot::z, &Snapshot::vx, &Snapshot::vy,
                     &Snapshot::vz, &Snapshot::fx, &Snapshot::fy, &Snapshot::fz, &Snapshot::radius})
        EXPECT_TRUE(same_bits(p.*m, q.*m)) << "snapshot " << p.name;
    }
  }
}

// mpirun with K ranks, as root where the tests run as root; no leak checking of OpenMPI's
// process-lifetime allocations under AddressSanitizer.
Result run_mpi(int ranks, const std::string& args) {
  // No single-copy (CMA) transfers: containers often forbid the ptrace access they need.
  std::string launcher =
      "ASAN_OPTIONS=$ASAN_OPTIONS:detect_leaks=0 OMPI_MCA_btl_vader_single_copy_mechanism=none "
      "mpirun "
      "--oversubscribe";
  if (getuid() == 0) launcher += " --allow-run-as-root";
  launcher += " -np " + std::to_string(ranks) + " " + DEMCAL_EXE;
  const std::string out = scratch("mpirun.out").string();
  const std::string err = scratch("mpirun.err").string();
  const int status = std::system((launcher + " " + args + " > " + out + " 2> " + err).c_str());
  const std::string e = read_file(err);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, read_file(out) + e, e};
}

class MpiRun : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
#ifndef DEMCAL_TEST_MPI
    GTEST_SKIP() << "demcal is built without MPI (libopenmpi-dev, DEMCAL_MPI)";
#endif
    if (std::system("command -v mpirun > /dev/null 2>&1") != 0)
      GTEST_SKIP() << "mpirun is not on PATH (Debian package openmpi-bin)";
    config_ = write_file("mpi_tiny.toml", tiny_config());
    serial_path_ = scratch("serial.h5").string();
    const Result r =
        run_demcal("simulate " + config_ + " -o " + serial_path_ + " --overwrite -q --threads 1");
    ASSERT_EQ(r.code, 0) << r.output;
    serial_ = new RunRecord(demcal::records::read_run(serial_path_));
  }
  static void TearDownTestSuite() {
    delete serial_;
    serial_ = nullptr;
  }
  void SetUp() override {
    if (serial_ == nullptr) GTEST_SKIP() << "no MPI";
  }
  static std::string config_, serial_path_;
  static RunRecord* serial_;
};
std::string MpiRun::config_, MpiRun::serial_path_;
RunRecord* MpiRun::serial_ = nullptr;

TEST_F(MpiRun, ThreeRanksGiveTheRecordsOfTheSerialRunBitwise) {
  const std::string path = scratch("mpi3.h5").string();
  const Result r = run_mpi(3, "simulate " + config_ + " -o " + path + " --overwrite --threads 1");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("3 MPI ranks with 3 test slots"), std::string::npos) << r.output;
  // The tests did run on the other ranks (7 tests, 3 slots: the d2/d3 tests run at once).
  EXPECT_NE(r.output.find("on rank 1"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("on rank 2"), std::string::npos) << r.output;
  expect_same_tests(*serial_, demcal::records::read_run(path));
}

TEST_F(MpiRun, InterruptedOnOneRankResumesToTheSerialRecords) {
  const std::string path = scratch("mpi_resume.h5").string();
  // The 10th checkpoint of the run (prepare makes 9) comes from iso on rank 0 or uni on rank 1;
  // rank 0 then halts rank 1 as a signal would, and both tests stop at a checkpoint.
  Result r = run_mpi(2, "simulate " + config_ + " -o " + path +
                            " --overwrite -q --threads 1 --stop-after-checkpoints 10");
  ASSERT_EQ(r.code, 3) << r.output;
  EXPECT_NE(r.output.find("--resume"), std::string::npos) << r.output;
  bool any_incomplete = false;
  for (const auto& t : demcal::records::read_run(path).tests) any_incomplete |= !t.complete;
  EXPECT_TRUE(any_incomplete);
  r = run_mpi(2, "simulate " + config_ + " -o " + path + " -q --resume --threads 1");
  ASSERT_EQ(r.code, 0) << r.output;
  expect_same_tests(*serial_, demcal::records::read_run(path));
}

// `demcal run` under MPI: the other ranks help with the tests; rank 0 alone fits and reports.
TEST_F(MpiRun, RunFitsAndReportsOnceOnRankZero) {
  const std::string dir = scratch("mpi_run").string();
  const Result r = run_mpi(2, "run " + config_ + " -o " + dir + " --overwrite -q --threads 1");
  ASSERT_EQ(r.code, 0) << r.output;
  for (const char* step : {"== 1/3 simulate", "== 2/3 fit", "== 3/3 report"}) {
    const auto first = r.output.find(step);
    ASSERT_NE(first, std::string::npos) << step << "\n" << r.output;
    EXPECT_EQ(r.output.find(step, first + 1), std::string::npos) << step << " twice\n" << r.output;
  }
  EXPECT_TRUE(fs::exists(fs::path(dir) / "parameters.toml"));
  EXPECT_TRUE(fs::exists(fs::path(dir) / "report" / "index.html"));
  expect_same_tests(*serial_, demcal::records::read_run((fs::path(dir) / "records.h5").string()));
}

TEST_F(MpiRun, InputErrorsAreReportedOnceWithTheUsualExitCode) {
  const std::string bad =
      write_file("mpi_bad.toml", tiny_config() + "\n[material]\nstiffness = -1\n");
  Result r = run_mpi(2, "simulate " + bad + " -o " + scratch("never.h5").string());
  EXPECT_EQ(r.code, 2) << r.output;
  const std::string key = "material.stiffness";
  const auto first = r.errors.find(key);
  ASSERT_NE(first, std::string::npos) << r.errors;
  EXPECT_EQ(r.errors.find(key, first + 1), std::string::npos) << "reported twice:\n" << r.errors;
  EXPECT_FALSE(fs::exists(scratch("never.h5")));
  // An error of rank 0 alone (the output exists) ends every rank with the same code.
  r = run_mpi(2, "simulate " + config_ + " -o " + serial_path_);
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.errors.find("--overwrite"), std::string::npos) << r.errors;
}

}  // namespace
