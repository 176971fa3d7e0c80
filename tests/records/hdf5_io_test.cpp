// Round trips through the HDF5 reader/writer and the crash safety of write_run.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <thread>

#include "demcal/records/hdf5_io.hpp"
#include "helpers.hpp"

namespace demcal::records {
namespace {

using testing::expect_same;
using testing::make_run;
using testing::make_snapshot;
namespace fs = std::filesystem;

class Hdf5Io : public testing::ScratchDir {};

// prefix + i (spelled out: GCC 12 warns falsely on "literal" + std::string at -O3).
std::string key(const char* prefix, int i) {
  std::string s(prefix);
  s += std::to_string(i);
  return s;
}

TEST_F(Hdf5Io, RoundTripKeepsEveryFieldBitwise) {
  const RunRecord run = make_run(true);
  const std::string path = file("run.h5");
  write_run(run, path);
  const RunRecord back = read_run(path);
  expect_same(run, back);
  // Spot checks that do not rely on the comparison helper.
  ASSERT_EQ(back.tests.size(), 4U);
  EXPECT_EQ(back.tests[0].name, "uni");  // written order, not alphabetical
  EXPECT_EQ(back.tests[3].name, "a.custom.test");
  EXPECT_EQ(back.tests[0].series.columns()[2].name, "p_star");
  EXPECT_TRUE(std::isnan(back.tests[0].series.at("p_star").values[1]));
  EXPECT_EQ(back.tests[0].series.at("p_star").values[2], std::numeric_limits<double>::infinity());
  EXPECT_EQ(testing::bits(back.tests[0].series.at("eps_zz").values[3]), 0x7FF800000000BEEFULL);
  EXPECT_TRUE(std::signbit(back.tests[0].series.at("eps_zz").values[1]));
  EXPECT_EQ(back.tests[1].snapshots[1].name, "nu0.650");
  EXPECT_EQ(back.tests[2].series.rows(), 0U);
  EXPECT_EQ(back.tests[2].series.columns().size(), 2U);
  ASSERT_TRUE(back.checkpoint.has_value());
  EXPECT_EQ(back.checkpoint->name, "d3_nu0.650");
  EXPECT_EQ(back.seed, std::numeric_limits<std::uint64_t>::max() - 4);
  ASSERT_NE(back.find_snapshot("nu0.700"), nullptr);
  EXPECT_EQ(back.find_snapshot("nu0.700")->x.size(), 2000U);
}

TEST_F(Hdf5Io, RoundTripWithoutCheckpoint) {
  const RunRecord run = make_run(false);
  const std::string path = file("run.h5");
  write_run(run, path);
  const RunRecord back = read_run(path);
  EXPECT_FALSE(back.checkpoint.has_value());
  expect_same(run, back);
}

TEST_F(Hdf5Io, InMemoryImageRoundTripsBitwiseAndTouchesNoFile) {
  const RunRecord run = make_run(true);
  const std::vector<unsigned char> image = encode_run(run);
  EXPECT_FALSE(fs::exists("demcal-image.h5"));  // the core driver keeps the file in memory
  const RunRecord back = decode_run(image, "message");
  expect_same(run, back);
  EXPECT_EQ(testing::bits(back.tests[0].series.at("eps_zz").values[3]), 0x7FF800000000BEEFULL);
  EXPECT_EQ(back.find_snapshot("nu0.700")->x.size(), 2000U);
  // The image is an HDF5 file: written to disk, read_run reads the same record.
  {
    std::ofstream out(file("image.h5"), std::ios::binary);
    out.write(reinterpret_cast<const char*>(image.data()),
              static_cast<std::streamsize>(image.size()));
  }
  expect_same(run, read_run(file("image.h5")));
}

TEST_F(Hdf5Io, DecodingBytesThatAreNoImageIsAReadErrorNamingThem) {
  std::vector<unsigned char> junk(4096, 0x5A);
  try {
    (void)decode_run(junk, "message from rank 3");
    FAIL() << "decoded junk";
  } catch (const ReadError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("message from rank 3: ", 0), 0U) << e.what();
  }
  EXPECT_THROW((void)decode_run({}, "empty"), ReadError);
  RunRecord bad = make_run(false);
  bad.tests[1].name = "a/b";
  EXPECT_THROW((void)encode_run(bad), std::runtime_error);
}

TEST_F(Hdf5Io, RoundTripOfAnEmptyRun) {
  const RunRecord run;
  const std::string path = file("empty.h5");
  write_run(run, path);
  const RunRecord back = read_run(path);
  expect_same(run, back);
  EXPECT_TRUE(back.tests.empty());
  EXPECT_TRUE(back.parameters.empty());
}

TEST_F(Hdf5Io, LongTextAndManyEntriesRoundTrip) {
  RunRecord run = make_run(false);
  // Larger than the 64 KiB limit of a compact attribute: variable-length strings have none.
  run.config_text.clear();
  for (int i = 0; i < 20000; ++i) run.config_text += "key_" + std::to_string(i) + " = 1.5\n";
  ASSERT_GT(run.config_text.size(), 200000U);
  for (int i = 0; i < 300; ++i) {
    run.parameters[key("p", i)] = 0.1 * i;
    run.tests[0].numbers[key("n.", i)] = -1.0 * i;
    run.tests[0].strings[key("s", i)] = std::string(static_cast<std::size_t>(i), 'x');
  }
  run.tests[1].strings["empty"] = "";
  const std::string path = file("long.h5");
  write_run(run, path);
  expect_same(run, read_run(path));
}

TEST_F(Hdf5Io, ManyTestsKeepTheirOrder) {
  RunRecord run;
  for (int i = 60; i > 0; --i) {
    TestRecord t;
    t.name = key("d2_nu0.", 500 + 3 * i);
    t.mode = Mode::kD2;
    t.series.add_column(key("z", i), "1");
    t.series.add_column(key("a", i), "1");
    t.series.append_row({1.0 * i, 2.0 * i});
    run.tests.push_back(t);
  }
  const std::string path = file("many.h5");
  write_run(run, path);
  expect_same(run, read_run(path));
}

TEST_F(Hdf5Io, OverwriteReplacesTheFileAndLeavesNoTemporary) {
  const std::string path = file("run.h5");
  write_run(make_run(true), path);
  RunRecord small;
  small.host = "second";
  write_run(small, path);
  const RunRecord back = read_run(path);
  EXPECT_EQ(back.host, "second");
  EXPECT_TRUE(back.tests.empty());
  EXPECT_FALSE(back.checkpoint.has_value());
  EXPECT_FALSE(fs::exists(path + ".tmp"));
  EXPECT_EQ(std::distance(fs::directory_iterator(dir_), fs::directory_iterator()), 1);
}

TEST_F(Hdf5Io, StaleTemporaryFromAnEarlierCrashIsReplaced) {
  const std::string path = file("run.h5");
  testing::spit(path + ".tmp", "half-written garbage from a killed run");
  write_run(make_run(false), path);
  EXPECT_FALSE(fs::exists(path + ".tmp"));
  expect_same(make_run(false), read_run(path));
}

TEST_F(Hdf5Io, RelativePathInTheWorkingDirectory) {
  const fs::path old = fs::current_path();
  fs::current_path(dir_);
  RunRecord run;
  run.host = "relative";
  EXPECT_NO_THROW(write_run(run, "rel.h5"));
  EXPECT_EQ(read_run("rel.h5").host, "relative");
  fs::current_path(old);
}

TEST_F(Hdf5Io, PaperSizedSnapshotWritesWellUnderASecond) {
  RunRecord run;
  TestRecord t;
  t.name = "iso";
  t.mode = Mode::kIso;
  t.snapshots.push_back(make_snapshot("nu0.640", 9261, 5));
  run.tests.push_back(t);
  const std::string path = file("big.h5");
  const auto t0 = std::chrono::steady_clock::now();
  write_run(run, path);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_LT(seconds, 0.5);
  std::cout << "9261-particle snapshot written in " << seconds << " s, file " << fs::file_size(path)
            << " bytes\n";
  expect_same(run, read_run(path));
}

// A writer killed (SIGKILL) at random moments never leaves a broken file under the final name:
// it always holds one of the two records the child alternates between.
TEST_F(Hdf5Io, KillDuringWriteLeavesAValidFile) {
  const std::string path = file("run.h5");
  RunRecord a = make_run(true);
  a.host = "A";
  RunRecord b = make_run(false);
  b.host = "B";
  b.tests[1].snapshots.push_back(make_snapshot("more", 20000, 11));
  write_run(a, path);
  for (int round = 0; round < 6; ++round) {
    const pid_t child = ::fork();
    ASSERT_GE(child, 0);
    if (child == 0) {
      for (int i = 0;; ++i) {
        try {
          write_run(i % 2 == 0 ? b : a, path);
        } catch (...) {
          ::_exit(3);
        }
      }
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(40 + 37 * round));
    ::kill(child, SIGKILL);
    int status = 0;
    ASSERT_EQ(::waitpid(child, &status, 0), child);
    ASSERT_TRUE(WIFSIGNALED(status)) << "the writer failed on its own, status " << status;
    RunRecord back;
    ASSERT_NO_THROW(back = read_run(path)) << "round " << round;
    ASSERT_TRUE(back.host == "A" || back.host == "B") << back.host;
    expect_same(back.host == "A" ? a : b, back);
  }
  // The next ordinary write cleans up whatever temporary the last kill left behind.
  write_run(a, path);
  EXPECT_FALSE(fs::exists(path + ".tmp"));
}

}  // namespace
}  // namespace demcal::records
