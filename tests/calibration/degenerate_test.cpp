// Degenerate data give a clear error (DataError naming the rule, the test, the column or the
// row), and incomplete tests are skipped.
#include <cmath>
#include <limits>
#include <string>

#include <gtest/gtest.h>

#include "demcal/calibration/calibrate.hpp"
#include "synthetic.hpp"

namespace dcal = demcal::calibration;

namespace {

std::string error_of(const demcal::records::RunRecord& run,
                     const dcal::CalibrationOptions& o = {}) {
  try {
    (void)dcal::calibrate(run, o);
  } catch (const dcal::DataError& e) {
    return e.what();
  }
  return "no DataError";
}

demcal::records::RunRecord iso_only(double nu_lo, double nu_hi, int rows) {
  synthetic::Generator g(0.0, 0.0, 1);
  demcal::records::RunRecord run;
  run.tests.push_back(
      g.volumetric(synthetic::Truth{}, synthetic::Mode::kIso, nu_lo, nu_hi, nu_lo, rows));
  return run;
}

// Replace one value of a column (tables are append-only, so rebuild the test).
void set_value(demcal::records::TestRecord& t, const std::string& column, std::size_t row,
               double v) {
  demcal::records::SeriesTable table;
  for (auto s : t.series.columns()) {
    if (s.name == column) {
      s.values[row] = v;
    }
    table.add_series(std::move(s));
  }
  t.series = std::move(table);
}

}  // namespace

TEST(Degenerate, AllPointsBelowJamming) {
  const std::string e = error_of(iso_only(0.60, 0.66, 20));
  EXPECT_NE(e.find("no jammed state"), std::string::npos) << e;
  EXPECT_NE(e.find("below jamming"), std::string::npos) << e;
}

TEST(Degenerate, AllPointsBelowTheGivenJammingGuess) {
  dcal::CalibrationOptions o;
  o.selection.nu_c_guess = 0.9;
  const std::string e = error_of(iso_only(0.67, 0.80, 20), o);
  EXPECT_NE(e.find("no state of the modes iso passes the selection"), std::string::npos) << e;
}

TEST(Degenerate, SinglePoint) {
  // One jammed state (the last compression row) among states below jamming.
  auto run = iso_only(0.60, 0.70, 2);
  dcal::CalibrationOptions o;
  o.selection.nu_c_guess = 0.665;
  const std::string e = error_of(run, o);
  EXPECT_NE(e.find("too few data"), std::string::npos) << e;
  EXPECT_NE(e.find("1 selected state"), std::string::npos) << e;
}

TEST(Degenerate, NaNInAColumn) {
  auto run = iso_only(0.67, 0.80, 20);
  set_value(run.tests[0], "p_star", 5, std::numeric_limits<double>::quiet_NaN());
  const std::string e = error_of(run);
  EXPECT_NE(e.find("test 'iso', column 'p_star', row 5"), std::string::npos) << e;
  EXPECT_NE(e.find("NaN"), std::string::npos) << e;
  // With nan_policy = "skip" the row is dropped and the fit runs.
  dcal::CalibrationOptions o;
  o.selection.nan_policy = "skip";
  o.anisotropy.enabled = false;
  const auto r = dcal::calibrate(run, o);
  EXPECT_EQ(r.report.selection.dropped_nan, 1);
}

TEST(Degenerate, MissingColumnIsNamed) {
  auto run = iso_only(0.67, 0.80, 20);
  demcal::records::SeriesTable table;
  for (const auto& s : run.tests[0].series.columns()) {
    if (s.name != "C_star") {
      table.add_series(s);
    }
  }
  run.tests[0].series = table;
  const std::string e = error_of(run);
  EXPECT_NE(e.find("no column 'C_star'"), std::string::npos) << e;
}

TEST(Degenerate, IncompleteTestsAreSkipped) {
  auto run = iso_only(0.67, 0.80, 20);
  synthetic::Generator g(0.0, 0.0, 1);
  auto broken = g.volumetric(synthetic::Truth{}, synthetic::Mode::kIso, 0.67, 0.8, 0.67, 5);
  broken.name = "iso_interrupted";
  broken.complete = false;
  set_value(broken, "nu", 2, std::numeric_limits<double>::quiet_NaN());
  run.tests.push_back(broken);
  dcal::CalibrationOptions o;
  o.anisotropy.enabled = false;
  const auto r = dcal::calibrate(run, o);
  EXPECT_EQ(r.report.selection.dropped_incomplete_tests, 1);
  EXPECT_NEAR(r.parameters.value("nu_c"), 0.665, 1e-6);
}

TEST(Degenerate, InvalidOptionsNameTheOption) {
  dcal::CalibrationOptions o;
  o.selection.branch = "up";
  try {
    (void)dcal::calibrate(iso_only(0.67, 0.8, 20), o);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("selection.branch"), std::string::npos);
  }
}
