#pragma once
// Shared helpers of the records tests: a rich sample record, bitwise comparison of records, a
// per-test scratch directory, and a few raw-HDF5 edits used to damage valid files.
#include <gtest/gtest.h>
#include <hdf5.h>
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "demcal/records/record.hpp"
#include "scratch_dir.hpp"

namespace demcal::records::testing {

inline std::uint64_t bits(double v) {
  std::uint64_t b = 0;
  std::memcpy(&b, &v, sizeof b);
  return b;
}

inline double from_bits(std::uint64_t b) {
  double v = 0.0;
  std::memcpy(&v, &b, sizeof v);
  return v;
}

// Deterministic values that exercise the full double range (no std::rand).
inline std::vector<double> values(std::size_t n, std::uint64_t seed) {
  std::vector<double> v(n);
  std::uint64_t s = seed * 0x9E3779B97F4A7C15ULL + 1;
  for (double& x : v) {
    s ^= s << 13;
    s ^= s >> 7;
    s ^= s << 17;
    x = (static_cast<double>(s >> 11) * 0x1.0p-53 - 0.5) * 10.0;
  }
  return v;
}

inline Snapshot make_snapshot(const std::string& name, std::size_t n, std::uint64_t seed) {
  Snapshot s;
  s.name = name;
  s.time = 1.25e-3 * static_cast<double>(seed + 1);
  s.step = 123456789012LL + static_cast<std::int64_t>(seed);
  s.lengths = {10.5, 11.25, 0.1 + 0.2};
  s.reference_lengths = {12.0, 12.0, 12.0 / 7.0};
  s.density = 2650.0;
  std::uint64_t k = seed * 16;
  for (std::vector<double>* a :
       {&s.x, &s.y, &s.z, &s.vx, &s.vy, &s.vz, &s.fx, &s.fy, &s.fz, &s.radius})
    *a = values(n, ++k);
  return s;
}

// A record that uses every field: test order that is not alphabetical, names with dots,
// special doubles in a series, UTF-8 text, snapshots of several sizes, empty tables.
inline RunRecord make_run(bool with_checkpoint = true) {
  RunRecord run;
  run.demcal_version = "0.1.0-12-gabcdef";
  run.config_text = "# quick\n[dem]\nN = 512\nname = \"µ-test\"\n\ttabbed = 'x'\n";
  run.seed = std::numeric_limits<std::uint64_t>::max() - 4;
  run.start_time = "2024-05-01T12:00:00Z";
  run.end_time = "2024-05-01T12:03:07Z";
  run.host = "node-17.cluster";
  run.parameters = {
      {"density", 2650.0}, {"k_n", 1e5}, {"gamma_n", 0.1}, {"r_min", 5e-324}, {"offset", -0.0}};

  TestRecord uni;
  uni.name = "uni";
  uni.mode = Mode::kUni;
  uni.direction = {0.0, 0.0, 1.0};
  uni.start_state = "relaxed_nu0.640";
  uni.complete = true;
  uni.numbers = {{"inertial_max", 1e-4}, {"rate_tc", 1e-5}, {"nu_max", 0.75}};
  uni.strings = {{"stages", "compress,decompress"}, {"warning", "E_kin/E_pot > 1e-3 at\nnu=0.7"}};
  uni.series.add_column("time", "s");
  uni.series.add_column("nu", "1");
  uni.series.add_column("p_star", "1");
  uni.series.add_column("eps_zz", "1");
  const double nan_payload = from_bits(0x7FF800000000BEEFULL);
  const std::vector<std::vector<double>> rows = {
      {0.0, 0.64, 0.0, 0.0},
      {1e-3, 0.65, std::numeric_limits<double>::quiet_NaN(), -0.0},
      {2e-3, 0.66, std::numeric_limits<double>::infinity(), 1e-310},
      {3e-3, 0.67, -std::numeric_limits<double>::infinity(), nan_payload},
      {4e-3, 0.1 + 0.2, 1.0 / 3.0, std::numeric_limits<double>::max()}};
  for (const auto& r : rows) uni.series.append_row(r);
  uni.snapshots.push_back(make_snapshot("uni_end", 40, 1));

  TestRecord iso;
  iso.name = "iso";
  iso.mode = Mode::kIso;
  iso.direction = {1.0, 1.0, 1.0};
  iso.start_state = "";
  iso.complete = true;
  iso.series.add_column("nu", "1");
  iso.series.add_column("p", "Pa");
  iso.series.add_column("C_star", "1");
  for (int i = 0; i < 3000; ++i)
    iso.series.append_row({0.5 + 1e-4 * i, std::sin(0.01 * i), 6.0 + std::cos(0.02 * i)});
  iso.snapshots.push_back(make_snapshot("nu0.700", 2000, 2));
  iso.snapshots.push_back(make_snapshot("nu0.650", 2000, 3));
  iso.snapshots.push_back(make_snapshot("empty", 0, 4));

  TestRecord d2;
  d2.name = "d2_nu0.700";
  d2.mode = Mode::kD2;
  d2.direction = {-1.0, 0.0, 1.0};
  d2.start_state = "nu0.700";
  d2.complete = false;
  d2.series.add_column("eps_dev", "1");  // a column without rows
  d2.series.add_column("s", "1");

  TestRecord custom;  // no columns, no snapshots, nothing
  custom.name = "a.custom.test";
  custom.mode = Mode::kCustom;
  custom.direction = {-0.5, -0.5, 1.0};

  run.tests = {uni, iso, d2, custom};

  if (with_checkpoint) {
    TestRecord cp;
    cp.name = "d3_nu0.650";
    cp.mode = Mode::kD3;
    cp.direction = {-0.5, -0.5, 1.0};
    cp.start_state = "nu0.650";
    cp.complete = false;
    cp.numbers = {{"eps_dev_target", 0.3}};
    cp.strings = {{"note", "interrupted"}};
    cp.series.add_column("eps_dev", "1");
    cp.series.add_column("s", "1");
    cp.series.append_row({0.0, 0.0});
    cp.series.append_row({0.01, std::numeric_limits<double>::quiet_NaN()});
    cp.snapshots.push_back(make_snapshot("resume", 100, 9));
    run.checkpoint = cp;
  }
  return run;
}

inline void expect_same(const std::vector<double>& a, const std::vector<double>& b,
                        const std::string& what) {
  ASSERT_EQ(a.size(), b.size()) << what;
  for (std::size_t i = 0; i < a.size(); ++i)
    ASSERT_EQ(bits(a[i]), bits(b[i])) << what << "[" << i << "]: " << a[i] << " vs " << b[i];
}

inline void expect_same(double a, double b, const std::string& what) {
  EXPECT_EQ(bits(a), bits(b)) << what << ": " << a << " vs " << b;
}

inline void expect_same(const std::array<double, 3>& a, const std::array<double, 3>& b,
                        const std::string& what) {
  for (std::size_t i = 0; i < 3; ++i) expect_same(a[i], b[i], what + "[" + std::to_string(i) + "]");
}

inline void expect_same(const std::map<std::string, double>& a,
                        const std::map<std::string, double>& b, const std::string& what) {
  ASSERT_EQ(a.size(), b.size()) << what;
  for (auto ia = a.begin(), ib = b.begin(); ia != a.end(); ++ia, ++ib) {
    EXPECT_EQ(ia->first, ib->first) << what;
    expect_same(ia->second, ib->second, what + "." + ia->first);
  }
}

inline void expect_same(const TestRecord& a, const TestRecord& b) {
  const std::string w = "test " + a.name;
  EXPECT_EQ(a.name, b.name);
  EXPECT_EQ(a.mode, b.mode) << w;
  expect_same(a.direction, b.direction, w + " direction");
  EXPECT_EQ(a.start_state, b.start_state) << w;
  EXPECT_EQ(a.complete, b.complete) << w;
  expect_same(a.numbers, b.numbers, w + " numbers");
  EXPECT_EQ(a.strings, b.strings) << w;
  ASSERT_EQ(a.series.columns().size(), b.series.columns().size()) << w;
  EXPECT_EQ(a.series.rows(), b.series.rows()) << w;
  for (std::size_t c = 0; c < a.series.columns().size(); ++c) {
    const Series& sa = a.series.columns()[c];
    const Series& sb = b.series.columns()[c];
    EXPECT_EQ(sa.name, sb.name) << w << " column " << c;
    EXPECT_EQ(sa.unit, sb.unit) << w << " column " << sa.name;
    expect_same(sa.values, sb.values, w + " series " + sa.name);
  }
  ASSERT_EQ(a.snapshots.size(), b.snapshots.size()) << w;
  for (std::size_t k = 0; k < a.snapshots.size(); ++k) {
    const Snapshot& pa = a.snapshots[k];
    const Snapshot& pb = b.snapshots[k];
    const std::string ws = w + " snapshot " + pa.name;
    EXPECT_EQ(pa.name, pb.name) << w;
    expect_same(pa.time, pb.time, ws + " time");
    EXPECT_EQ(pa.step, pb.step) << ws;
    expect_same(pa.lengths, pb.lengths, ws + " lengths");
    expect_same(pa.reference_lengths, pb.reference_lengths, ws + " reference_lengths");
    expect_same(pa.density, pb.density, ws + " density");
    expect_same(pa.x, pb.x, ws + " x");
    expect_same(pa.y, pb.y, ws + " y");
    expect_same(pa.z, pb.z, ws + " z");
    expect_same(pa.vx, pb.vx, ws + " vx");
    expect_same(pa.vy, pb.vy, ws + " vy");
    expect_same(pa.vz, pb.vz, ws + " vz");
    expect_same(pa.fx, pb.fx, ws + " fx");
    expect_same(pa.fy, pb.fy, ws + " fy");
    expect_same(pa.fz, pb.fz, ws + " fz");
    expect_same(pa.radius, pb.radius, ws + " radius");
  }
}

inline void expect_same(const RunRecord& a, const RunRecord& b) {
  EXPECT_EQ(a.schema_version, b.schema_version);
  EXPECT_EQ(a.demcal_version, b.demcal_version);
  EXPECT_EQ(a.config_text, b.config_text);
  EXPECT_EQ(a.seed, b.seed);
  EXPECT_EQ(a.start_time, b.start_time);
  EXPECT_EQ(a.end_time, b.end_time);
  EXPECT_EQ(a.host, b.host);
  expect_same(a.parameters, b.parameters, "parameters");
  ASSERT_EQ(a.tests.size(), b.tests.size());
  for (std::size_t i = 0; i < a.tests.size(); ++i) expect_same(a.tests[i], b.tests[i]);
  ASSERT_EQ(a.checkpoint.has_value(), b.checkpoint.has_value());
  if (a.checkpoint) expect_same(*a.checkpoint, *b.checkpoint);
}

// A fresh scratch directory per test (test_support::ScratchDir), removed afterwards.
class ScratchDir : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    scratch_.emplace("demcal_records_" + std::string(info->test_suite_name()) + "_" + info->name());
    dir_ = scratch_->path();
  }
  void TearDown() override { scratch_.reset(); }
  [[nodiscard]] std::string file(const std::string& name) const { return (dir_ / name).string(); }

  std::optional<test_support::ScratchDir> scratch_;
  std::filesystem::path dir_;
};

inline std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

inline void spit(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

// Opens an existing file read-write with the raw C API; closes on scope exit.
class RawFile {
 public:
  explicit RawFile(const std::string& path)
      : id_(H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT)) {
    EXPECT_GE(id_, 0) << path;
  }
  ~RawFile() {
    if (id_ >= 0) H5Fclose(id_);
  }
  RawFile(const RawFile&) = delete;
  RawFile& operator=(const RawFile&) = delete;
  [[nodiscard]] hid_t id() const { return id_; }

 private:
  hid_t id_;
};

}  // namespace demcal::records::testing
