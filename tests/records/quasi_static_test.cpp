// The run's quasi-static thresholds (root attributes quasi_static_*, docs/data-format.md): they
// travel through a file bitwise, records without them read as absent, and a file with only some
// of them or with a negative one is refused naming the attribute.
#include <gtest/gtest.h>
#include <hdf5.h>

#include <limits>
#include <string>

#include "demcal/records/hdf5_io.hpp"
#include "helpers.hpp"

namespace demcal::records {
namespace {

using testing::make_run;

class QuasiStatic : public testing::ScratchDir {};

void DeleteRootAttribute(const std::string& path, const char* name) {
  const testing::RawFile f(path);
  ASSERT_GE(H5Adelete(f.id(), name), 0) << name;
}

void SetRootAttribute(const std::string& path, const char* name, double value) {
  const testing::RawFile f(path);
  const hid_t a = H5Aopen(f.id(), name, H5P_DEFAULT);
  ASSERT_GE(a, 0) << name;
  EXPECT_GE(H5Awrite(a, H5T_NATIVE_DOUBLE, &value), 0);
  H5Aclose(a);
}

TEST_F(QuasiStatic, ThresholdsTravelThroughTheFile) {
  RunRecord run = make_run(false);
  run.quasi_static = QuasiStaticThresholds{2.5e-4, 3.0e-3, 0.0};
  const std::string path = file("run.h5");
  write_run(run, path);
  const RunRecord back = read_run(path);
  ASSERT_TRUE(back.quasi_static.has_value());
  EXPECT_EQ(back.quasi_static->max_inertial_number, 2.5e-4);
  EXPECT_EQ(back.quasi_static->max_kinetic_ratio, 3.0e-3);
  EXPECT_EQ(back.quasi_static->min_p_star, 0.0);
  // A run made of some tests of another starts from its header: the thresholds come along.
  RunRecord part;
  static_cast<RunHeader&>(part) = back;
  ASSERT_TRUE(part.quasi_static.has_value());
  EXPECT_EQ(part.quasi_static->max_kinetic_ratio, 3.0e-3);
}

TEST_F(QuasiStatic, RecordsWithoutThemReadAsAbsent) {
  RunRecord run = make_run(false);
  run.quasi_static.reset();
  const std::string path = file("old.h5");
  write_run(run, path);
  EXPECT_FALSE(read_run(path).quasi_static.has_value());
}

TEST_F(QuasiStatic, SomeOfThemOnlyIsRefused) {
  RunRecord run = make_run(false);
  run.quasi_static = QuasiStaticThresholds{};
  const std::string path = file("partial.h5");
  write_run(run, path);
  DeleteRootAttribute(path, "quasi_static_max_kinetic_ratio");
  try {
    static_cast<void>(read_run(path));
    FAIL() << "read a file with two of the three thresholds";
  } catch (const ReadError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("quasi_static_max_kinetic_ratio"), std::string::npos) << what;
    EXPECT_NE(what.find("2 of them"), std::string::npos) << what;
    EXPECT_EQ(what.find('\n'), std::string::npos) << what;
  }
}

TEST_F(QuasiStatic, NegativeOrNanIsRefusedNamingTheAttribute) {
  for (const double bad : {-1e-3, std::numeric_limits<double>::quiet_NaN()}) {
    RunRecord run = make_run(false);
    run.quasi_static = QuasiStaticThresholds{};
    const std::string path = file("bad.h5");
    write_run(run, path);
    SetRootAttribute(path, "quasi_static_max_inertial_number", bad);
    try {
      static_cast<void>(read_run(path));
      FAIL() << "read a threshold of " << bad;
    } catch (const ReadError& e) {
      EXPECT_NE(std::string(e.what()).find("quasi_static_max_inertial_number"), std::string::npos)
          << e.what();
    }
    // The writer refuses it too.
    run.quasi_static->max_inertial_number = bad;
    try {
      write_run(run, file("bad2.h5"));
      FAIL() << "wrote a threshold of " << bad;
    } catch (const std::exception& e) {
      EXPECT_NE(std::string(e.what()).find("quasi_static_max_inertial_number"), std::string::npos)
          << e.what();
    }
  }
}

}  // namespace
}  // namespace demcal::records
