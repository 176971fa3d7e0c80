#pragma once
// Shared helpers of the run/ tests: a scratch folder per test and small valid records.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "demcal/records/record.hpp"
#include "scratch_dir.hpp"

namespace demcal::run::testing {

// An empty folder for the running test (test_support::ScratchDir), removed when the object goes.
class Scratch {
 public:
  Scratch() : dir_(name()) {}
  [[nodiscard]] std::string path(const std::string& file) const { return (dir_ / file).string(); }

 private:
  static std::string name() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    return "demcal_run_" + std::string(info->test_suite_name()) + "_" + info->name();
  }
  test_support::ScratchDir dir_;
};

// A snapshot of one particle whose coordinates carry `tag` (to tell snapshots apart).
inline records::Snapshot snapshot(const std::string& name, double tag) {
  records::Snapshot s;
  s.name = name;
  s.step = 7;
  s.time = 0.25;
  s.lengths = {1.0, 1.0, 1.0};
  s.reference_lengths = {1.0, 1.0, 1.0};
  s.x = {tag};
  s.y = {0.5};
  s.z = {-0.0};
  s.vx = s.vy = s.vz = s.fx = s.fy = s.fz = {0.0};
  s.radius = {0.1};
  s.density = 2500.0;
  return s;
}

// A test record of mode "custom", complete or a checkpoint, with the given snapshots.
inline records::TestRecord record(const std::string& name, bool complete,
                                  std::vector<records::Snapshot> snapshots = {}) {
  records::TestRecord t;
  t.name = name;
  t.mode = records::Mode::kCustom;
  t.complete = complete;
  t.numbers["steps"] = complete ? 100.0 : 50.0;
  t.snapshots = std::move(snapshots);
  return t;
}

}  // namespace demcal::run::testing
