// `demcal pack`: the compact copy keeps every test and series bitwise, keeps exactly the
// snapshots that start a test, and compresses.
#include <gtest/gtest.h>

#include <filesystem>
#include <random>

#include "cli_helpers.hpp"
#include "demcal/records/hdf5_io.hpp"
#include "synthetic.hpp"

namespace {

using demcal::cli_test::run_demcal;
using demcal::cli_test::scratch;
using demcal::records::RunRecord;
using demcal::records::Snapshot;
namespace fs = std::filesystem;

// A snapshot of n particles with random (incompressible) coordinates.
Snapshot snapshot(const std::string& name, std::size_t n, unsigned seed) {
  Snapshot s;
  s.name = name;
  s.lengths = s.reference_lengths = {1.0, 1.0, 1.0};
  s.density = 2000.0;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (auto* a : {&s.x, &s.y, &s.z, &s.vx, &s.vy, &s.vz, &s.fx, &s.fy, &s.fz, &s.radius})
    for (std::size_t i = 0; i < n; ++i) a->push_back(u(rng));
  return s;
}

// The synthetic run with a start snapshot in its first test that the second test starts from,
// and an end snapshot in the second test that nothing starts from.
RunRecord run_with_snapshots() {
  RunRecord run = synthetic::make_run(1e-3, 1e-3, 3);
  EXPECT_GE(run.tests.size(), 2u);
  run.tests[0].snapshots.push_back(snapshot("start_here", 2000, 1));
  run.tests[1].start_state = "start_here";
  run.tests[1].snapshots.push_back(snapshot("the_end", 2000, 2));
  return run;
}

TEST(Pack, KeepsTestsBitwiseAndOnlyTheStartSnapshots) {
  const RunRecord run = run_with_snapshots();
  const std::string in = scratch("pack_in.h5").string(), out = scratch("pack_out.h5").string();
  demcal::records::write_run(run, in);
  fs::remove(out);
  const auto r = run_demcal("pack " + in + " -o " + out);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("kept 1 start snapshots, dropped 1"), std::string::npos) << r.output;
  const RunRecord packed = demcal::records::read_run(out);
  ASSERT_EQ(packed.tests.size(), run.tests.size());
  for (std::size_t k = 0; k < run.tests.size(); ++k) {
    const auto& a = run.tests[k];
    const auto& b = packed.tests[k];
    EXPECT_EQ(a.name, b.name);
    EXPECT_EQ(a.start_state, b.start_state);
    ASSERT_EQ(a.series.columns().size(), b.series.columns().size());
    for (std::size_t c = 0; c < a.series.columns().size(); ++c)
      EXPECT_EQ(a.series.columns()[c].values, b.series.columns()[c].values) << a.name;
  }
  ASSERT_EQ(packed.tests[0].snapshots.size(), 1u);
  EXPECT_EQ(packed.tests[0].snapshots[0].name, "start_here");
  EXPECT_EQ(packed.tests[0].snapshots[0].x, run.tests[0].snapshots[0].x);
  EXPECT_TRUE(packed.tests[1].snapshots.empty());
}

TEST(Pack, CompressesEvenWhenEverySnapshotIsKept) {
  // Random mantissas compress little, but the shuffled exponents and the smooth series do: the
  // packed copy of the same content must be smaller.
  const RunRecord run = run_with_snapshots();
  const std::string in = scratch("pack_all_in.h5").string();
  const std::string out = scratch("pack_all_out.h5").string();
  demcal::records::write_run(run, in);
  fs::remove(out);
  const auto r = run_demcal("pack --all-snapshots " + in + " -o " + out);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(demcal::records::read_run(out).tests[1].snapshots.size(), 1u);
  EXPECT_LT(static_cast<double>(fs::file_size(out)), 0.95 * static_cast<double>(fs::file_size(in)));
}

TEST(Pack, RefusesToOverwriteOrToPackOntoItsInput) {
  const std::string in = scratch("pack_self.h5").string();
  demcal::records::write_run(run_with_snapshots(), in);
  const auto before = fs::file_size(in);
  const auto r = run_demcal("pack " + in + " -o " + in);
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.errors.find("exists"), std::string::npos) << r.errors;
  const auto s = run_demcal("pack " + in + " -o " + in + " --overwrite");
  EXPECT_EQ(s.code, 2) << s.output;
  EXPECT_NE(s.errors.find("must not be the input"), std::string::npos) << s.errors;
  EXPECT_EQ(fs::file_size(in), before);
}

}  // namespace
