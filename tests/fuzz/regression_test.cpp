// Replays the fuzz corpus and every input a fuzzer once failed on (crashes/<target>/) through the
// entry points of the fuzz targets: seeds must be accepted, every other input accepted or refused
// with a one-line message naming the input, and nothing may crash or throw anything else.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "entry_points.hpp"

// As in the fuzz target: HDF5 may ask for huge buffers on corrupt input (sanitizer builds only).
extern "C" const char* __asan_default_options() {
  return "allocator_may_return_null=1:detect_leaks=0";
}

namespace {

namespace fs = std::filesystem;
using demcal::fuzz::Verdict;

// The files of tests/fuzz/<dir>/ but README.md, sorted. A folder that is missing or holds no input
// is a failure of the calling test (a renamed folder must not make its replay pass vacuously).
std::vector<fs::path> inputs(const std::string& dir) {
  std::vector<fs::path> out;
  const fs::path d = fs::path(DEMCAL_FUZZ_DIR) / dir;
  if (!fs::is_directory(d)) {
    ADD_FAILURE() << d << " is not a folder";
    return out;
  }
  for (const auto& e : fs::directory_iterator(d))
    if (e.is_regular_file() && e.path().filename() != "README.md") out.push_back(e.path());
  std::sort(out.begin(), out.end());
  if (out.empty()) ADD_FAILURE() << d << " holds no input";
  return out;
}

std::string bytes_of(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

template <class Entry>
Verdict feed(Entry entry, const fs::path& p, std::string* message) {
  const std::string b = bytes_of(p);
  return entry(reinterpret_cast<const std::uint8_t*>(b.data()), b.size(), message);
}

TEST(FuzzCorpus, ConfigSeedsAreAccepted) {
  const auto seeds = inputs("corpus/config");
  ASSERT_GE(seeds.size(), 3u);
  for (const auto& p : seeds) {
    std::string msg;
    EXPECT_EQ(feed(demcal::fuzz::config_input, p, &msg), Verdict::kAccepted) << p << ": " << msg;
  }
}

TEST(FuzzCorpus, RecordsSeedsAreAccepted) {
  const auto seeds = inputs("corpus/records");
  ASSERT_GE(seeds.size(), 2u);
  for (const auto& p : seeds) {
    EXPECT_LT(fs::file_size(p), 200u * 1024u) << p;
    std::string msg;
    EXPECT_EQ(feed(demcal::fuzz::records_input, p, &msg), Verdict::kAccepted) << p << ": " << msg;
  }
}

// The seeds of the newer targets: accepted, except those named "refused-*", which show a refusal
// and must be refused with one line of text.
template <class Entry>
void expect_seed_verdicts(Entry entry, const std::string& dir, std::size_t at_least) {
  const auto seeds = inputs(dir);
  ASSERT_GE(seeds.size(), at_least) << dir;
  for (const auto& p : seeds) {
    const bool refusal = p.filename().string().rfind("refused-", 0) == 0;
    std::string msg;
    Verdict v = Verdict::kAccepted;
    ASSERT_NO_THROW(v = feed(entry, p, &msg)) << p;
    EXPECT_EQ(v, refusal ? Verdict::kRefused : Verdict::kAccepted) << p << ": " << msg;
  }
}

TEST(FuzzCorpus, ParamsSeedsAreAccepted) {
  expect_seed_verdicts(demcal::fuzz::params_input, "corpus/params", 4);
}

TEST(FuzzCorpus, FitReportSeedsAreAccepted) {
  expect_seed_verdicts(demcal::fuzz::fit_report_input, "corpus/fit_report", 4);
}

TEST(FuzzCorpus, LammpsNamesSeedsAreAccepted) {
  expect_seed_verdicts(demcal::fuzz::lammps_names_input, "corpus/lammps_names", 4);
}

// True when `msg` is one line of text: not empty, no control byte but a tab (the rule of the entry
// points, fuzz_util.hpp, checked here again on what they hand back).
bool one_line(const std::string& msg) {
  return !msg.empty() && std::none_of(msg.begin(), msg.end(), [](char c) {
    const auto u = static_cast<unsigned char>(c);
    return (u < 0x20 && c != '\t') || u == 0x7f;
  });
}

// How a refusal names its input.
enum class Names { kAtStart, kWithin };

// Every input of `dir` (at least `at_least`) is refused, without an exception, with one line that
// starts with (or holds) `input_name`, the name the entry point gives the input.
template <class Entry>
void expect_refused_with_one_line(Entry entry, const std::string& dir, std::size_t at_least,
                                  const std::string& input_name, Names where) {
  const auto found = inputs(dir);
  ASSERT_GE(found.size(), at_least) << dir;
  for (const auto& p : found) {
    std::string msg;
    Verdict v = Verdict::kAccepted;
    ASSERT_NO_THROW(v = feed(entry, p, &msg)) << p;
    EXPECT_EQ(v, Verdict::kRefused) << p;
    EXPECT_TRUE(one_line(msg)) << p << ": " << msg;
    if (where == Names::kAtStart) {
      EXPECT_EQ(msg.rfind(input_name, 0), 0u) << p << ": " << msg;
    } else {
      EXPECT_NE(msg.find(input_name), std::string::npos) << p << ": " << msg;
    }
  }
}

// The config texts a fuzzer found (a control byte or line break inside a value or at a TOML syntax
// error, echoed into the message): all invalid, so each is refused with one line that starts with
// the config's name.
TEST(FuzzCrashes, ConfigInputsGiveAOneLineError) {
  expect_refused_with_one_line(demcal::fuzz::config_input, "crashes/config", 3,
                               "fuzz.toml:", Names::kAtStart);
}

// The records files a fuzzer or a reviewer made (HDF5 crashes and overflows, external links and
// storage, a hostile test name, unallocated data): none is a valid records file, so each is
// refused with one line naming the file read (demcal_fuzz_run.h5).
TEST(FuzzCrashes, RecordsInputsGiveAOneLineError) {
  expect_refused_with_one_line(demcal::fuzz::records_input, "crashes/records", 10,
                               "demcal_fuzz_run.h5", Names::kWithin);
}

// Parameter files that crashed toml++ (50,000-level dotted keys and table headers: a stack
// overflow) and others a fuzzer found: refused, with one line naming the file.
TEST(FuzzCrashes, ParamsInputsGiveAOneLineError) {
  expect_refused_with_one_line(demcal::fuzz::params_input, "crashes/params", 2, "fuzz_params.toml",
                               Names::kAtStart);
}

// Edit scripts and names that once crashed or escaped: accepted, or refused with one line (the
// entry points throw on a refusal of more than one line).
TEST(FuzzCrashes, FitReportInputsNeverEscape) {
  for (const auto& p : inputs("crashes/fit_report")) {
    std::string msg;
    EXPECT_NO_THROW(feed(demcal::fuzz::fit_report_input, p, &msg)) << p;
  }
}

TEST(FuzzCrashes, LammpsNamesInputsNeverEscape) {
  for (const auto& p : inputs("crashes/lammps_names")) {
    std::string msg;
    EXPECT_NO_THROW(feed(demcal::fuzz::lammps_names_input, p, &msg)) << p;
  }
}

// Inputs on which HDF5 never finished: refused, at the latest once the deadline of the child
// that reads them passes (shortened here to 2 s); the reader's checks of the file's structure may
// refuse them earlier.
TEST(FuzzCrashes, RecordsInputsThatHangHdf5AreRefusedByTheDeadline) {
  const auto hangs = inputs("hangs/records");
  ASSERT_FALSE(hangs.empty());
  ::setenv("DEMCAL_READ_TIMEOUT_S", "2", 1);
  for (const auto& p : hangs) {
    std::string msg;
    const auto start = std::chrono::steady_clock::now();
    EXPECT_EQ(feed(demcal::fuzz::records_input, p, &msg), Verdict::kRefused) << p;
    EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(10)) << p;
    EXPECT_NE(msg.find("demcal_fuzz_"), std::string::npos) << p << ": " << msg;
  }
  ::unsetenv("DEMCAL_READ_TIMEOUT_S");
}

// Damaged seeds, made here: every truncation of a records seed and a flipped byte at a spread of
// offsets are refused cleanly (or still read, where the damage hit raw data).
TEST(FuzzCorpus, DamagedRecordsSeedsNeverEscape) {
  const auto seeds = inputs("corpus/records");
  ASSERT_FALSE(seeds.empty());
  const std::string good = bytes_of(seeds.front());
  int refused = 0;
  for (std::size_t k = 1; k < 64; ++k) {
    std::string bad = good;
    const std::size_t at = (k * 7919) % bad.size();
    bad[at] = static_cast<char>(bad[at] ^ 0x5a);
    if (k % 8 == 0) bad.resize(at);
    std::string msg;
    const Verdict v = demcal::fuzz::records_input(reinterpret_cast<const std::uint8_t*>(bad.data()),
                                                  bad.size(), &msg);
    if (v == Verdict::kRefused) {
      ++refused;
      EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
    }
  }
  EXPECT_GT(refused, 0);
}

}  // namespace
