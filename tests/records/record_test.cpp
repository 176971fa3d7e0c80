// The record types: SeriesTable's column rules and the look-ups of RunRecord.
#include <gtest/gtest.h>

#include <stdexcept>
#include <string>

#include "demcal/records/record.hpp"

namespace demcal::records {
namespace {

// EXPECT that `stmt` throws E whose message contains `part`.
#define EXPECT_THROW_WITH(stmt, E, part)                                        \
  try {                                                                         \
    stmt;                                                                       \
    ADD_FAILURE() << "no exception from " #stmt;                                \
  } catch (const E& e) {                                                        \
    EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what(); \
  }

TEST(SeriesTable, ColumnsKeepTheirOrderAndRowsAppendInColumnOrder) {
  SeriesTable t;
  EXPECT_EQ(t.rows(), 0U);
  t.add_column("nu", "1");
  t.add_column("p", "Pa");
  t.add_column("a", "1");
  t.append_row({0.6, 10.0, -1.0});
  t.append_row({0.7, 20.0, -2.0});
  ASSERT_EQ(t.columns().size(), 3U);
  EXPECT_EQ(t.columns()[0].name, "nu");
  EXPECT_EQ(t.columns()[1].name, "p");
  EXPECT_EQ(t.columns()[2].name, "a");
  EXPECT_EQ(t.rows(), 2U);
  EXPECT_TRUE(t.has("p"));
  EXPECT_FALSE(t.has("q"));
  EXPECT_EQ(t.at("p").unit, "Pa");
  EXPECT_EQ(t.at("p").values, (std::vector<double>{10.0, 20.0}));
  EXPECT_EQ(t.at("a").values, (std::vector<double>{-1.0, -2.0}));
}

TEST(SeriesTable, DuplicateColumnIsRefused) {
  SeriesTable t;
  t.add_column("nu", "1");
  EXPECT_THROW_WITH(t.add_column("nu", "Pa"), std::invalid_argument, "'nu' exists");
  EXPECT_THROW_WITH(t.add_series(Series{"nu", "1", {}}), std::invalid_argument, "'nu' exists");
  EXPECT_EQ(t.columns().size(), 1U);
}

TEST(SeriesTable, EmptyColumnNameIsRefused) {
  SeriesTable t;
  EXPECT_THROW_WITH(t.add_column("", "1"), std::invalid_argument, "empty");
  EXPECT_THROW_WITH(t.add_series(Series{"", "1", {1.0}}), std::invalid_argument, "empty");
}

TEST(SeriesTable, ColumnAfterRowsIsRefused) {
  SeriesTable t;
  t.add_column("nu", "1");
  t.append_row({0.5});
  EXPECT_THROW_WITH(t.add_column("p", "Pa"), std::invalid_argument, "1 rows");
  EXPECT_EQ(t.columns().size(), 1U);
}

TEST(SeriesTable, RowOfWrongLengthIsRefusedAndLeavesTheTableUnchanged) {
  SeriesTable t;
  t.add_column("nu", "1");
  t.add_column("p", "Pa");
  EXPECT_THROW_WITH(t.append_row({1.0}), std::invalid_argument, "1 values");
  EXPECT_THROW_WITH(t.append_row({1.0, 2.0, 3.0}), std::invalid_argument, "2 columns");
  EXPECT_EQ(t.rows(), 0U);
  EXPECT_TRUE(t.at("nu").values.empty());
  EXPECT_TRUE(t.at("p").values.empty());
}

TEST(SeriesTable, RowWithoutColumnsIsRefused) {
  SeriesTable t;
  EXPECT_THROW_WITH(t.append_row({}), std::invalid_argument, "without columns");
}

TEST(SeriesTable, AddSeriesChecksLength) {
  SeriesTable t;
  t.add_series(Series{"nu", "1", {1.0, 2.0, 3.0}});
  EXPECT_EQ(t.rows(), 3U);
  t.add_series(Series{"p", "Pa", {4.0, 5.0, 6.0}});
  EXPECT_THROW_WITH(t.add_series(Series{"q", "Pa", {1.0}}), std::invalid_argument, "3 rows");
  EXPECT_EQ(t.columns().size(), 2U);
  EXPECT_EQ(t.at("p").values[2], 6.0);
}

TEST(SeriesTable, AtNamesTheMissingColumn) {
  SeriesTable t;
  t.add_column("nu", "1");
  t.add_column("p", "Pa");
  EXPECT_THROW_WITH(static_cast<void>(t.at("C_star")), std::out_of_range, "'C_star'");
  EXPECT_THROW_WITH(static_cast<void>(t.at("C_star")), std::out_of_range, "nu, p");
}

TEST(SeriesTable, TruncateDropsTrailingRows) {
  SeriesTable t;
  t.add_column("a", "1");
  t.add_column("b", "1");
  for (int i = 0; i < 5; ++i) t.append_row({1.0 * i, 10.0 * i});
  t.truncate(7);  // beyond the end: nothing happens
  EXPECT_EQ(t.rows(), 5U);
  t.truncate(2);
  EXPECT_EQ(t.rows(), 2U);
  EXPECT_EQ(t.at("a").values, (std::vector<double>{0.0, 1.0}));
  EXPECT_EQ(t.at("b").values, (std::vector<double>{0.0, 10.0}));
  t.append_row({7.0, 70.0});  // the table stays consistent
  EXPECT_EQ(t.at("b").values.back(), 70.0);
  t.truncate(0);
  EXPECT_EQ(t.rows(), 0U);
  EXPECT_EQ(t.columns().size(), 2U);
}

TEST(RunRecord, FindTestAndSnapshot) {
  RunRecord run;
  run.tests.resize(2);
  run.tests[0].name = "iso";
  run.tests[0].snapshots.resize(2);
  run.tests[0].snapshots[0].name = "nu0.700";
  run.tests[0].snapshots[1].name = "nu0.650";
  run.tests[1].name = "d2_nu0.700";
  run.tests[1].snapshots.resize(1);
  run.tests[1].snapshots[0].name = "d2_end";
  run.tests[1].snapshots[0].step = 42;
  TestRecord cp;
  cp.name = "d3_nu0.650";
  cp.snapshots.resize(1);
  cp.snapshots[0].name = "resume";
  run.checkpoint = cp;

  ASSERT_NE(run.find_test("d2_nu0.700"), nullptr);
  EXPECT_EQ(run.find_test("d2_nu0.700"), &run.tests[1]);
  EXPECT_EQ(run.find_test("iso"), &run.tests[0]);
  EXPECT_EQ(run.find_test("d2"), nullptr);
  EXPECT_EQ(run.find_test("d3_nu0.650"), nullptr);  // the checkpoint is not a finished test

  EXPECT_EQ(run.find_snapshot("nu0.650"), &run.tests[0].snapshots[1]);
  ASSERT_NE(run.find_snapshot("d2_end"), nullptr);
  EXPECT_EQ(run.find_snapshot("d2_end")->step, 42);
  EXPECT_EQ(run.find_snapshot("nu0.6"), nullptr);
  EXPECT_EQ(run.find_snapshot("resume"), nullptr);  // nor are its snapshots
}

}  // namespace
}  // namespace demcal::records
