// The writer of the standard columns (run/src/record_convert.cpp): it emits the columns of the
// schema (records/schema.hpp) with their units, in their order, each holding the quantity that
// docs/data-format.md gives it; and a test's mode is a schema mode.
#include <gtest/gtest.h>

#include <map>
#include <stdexcept>
#include <string>

#include "demcal/records/schema.hpp"
#include "demcal/run/record_convert.hpp"

namespace demcal::run {
namespace {

using records::Column;

// A sample whose every field holds a value of its own, so that a column showing another
// field's value (or another tensor component) is seen.
dem::Sample distinct_sample() {
  dem::Sample s;
  dem::Measurements& m = s.m;
  m.time = 1.5;
  m.step = 2;
  s.stage = 3;
  m.nu = 4.5;
  m.lengths = dem::Vec3(5.5, 6.5, 7.5);
  m.strain = dem::Vec3(8.5, 9.5, 10.5);
  m.eps_v = 11.5;
  m.eps_dev = 12.5;
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) {
      m.stress.contact(a, b) = 100.0 + 10.0 * a + b;
      m.stress.kinetic(a, b) = 200.0 + 10.0 * a + b;
      m.fabric(a, b) = 300.0 + 10.0 * a + b;
    }
  m.pressure = 13.5;
  m.p_star = 14.5;
  m.sigma_dev = 15.5;
  m.stress_ratio = 16.5;
  s.s_signed = 17.5;
  m.contacts = 18;
  m.coordination = 19.5;
  m.N4 = 20;
  m.M4 = 21;
  m.C_star = 22.5;
  m.phi_r = 23.5;
  m.C = 24.5;
  m.phi_r_recursive = 25.5;
  m.fabric_trace = 26.5;
  m.fabric_dev = 27.5;
  m.fabric_ratio = 28.5;
  s.fabric_signed = 29.5;
  m.kinetic_energy = 30.5;
  m.elastic_energy = 31.5;
  m.mean_overlap = 32.5;
  m.max_overlap = 33.5;
  s.strain_rate = 34.5;
  s.inertial_number = 35.5;
  s.kinetic_ratio = 36.5;
  return s;
}

// The value of each column by the meaning of docs/data-format.md's table, written here from the
// fields of distinct_sample() (not from the writer).
std::map<std::string, double> expected_values() {
  std::map<std::string, double> v = {
      {"time", 1.5},
      {"step", 2},
      {"stage", 3},
      {"nu", 4.5},
      {"L_x", 5.5},
      {"L_y", 6.5},
      {"L_z", 7.5},
      {"eps_xx", 8.5},
      {"eps_yy", 9.5},
      {"eps_zz", 10.5},
      {"eps_v", 11.5},
      {"eps_dev", 12.5},
      {"P", 13.5},
      {"p_star", 14.5},
      {"sigma_dev", 15.5},
      {"s", 16.5},
      {"s_signed", 17.5},
      {"contacts", 18},
      {"coordination", 19.5},
      {"N4", 20},
      {"M4", 21},
      {"C_star", 22.5},
      {"phi_r", 23.5},
      {"C", 24.5},
      {"phi_r_recursive", 25.5},
      {"F_trace", 26.5},
      {"F_dev", 27.5},
      {"F_ratio", 28.5},
      {"F_signed", 29.5},
      {"E_kin", 30.5},
      {"E_el", 31.5},
      {"overlap_mean", 32.5},
      {"overlap_max", 33.5},
      {"strain_rate", 34.5},
      {"inertial_number", 35.5},
      {"kinetic_ratio", 36.5},
  };
  // Tensor components xx, yy, zz, xy, yz, zx: entry (a, b) of the tensor.
  const char* comp[6] = {"xx", "yy", "zz", "xy", "yz", "zx"};
  const int ia[6] = {0, 1, 2, 0, 1, 2}, ib[6] = {0, 1, 2, 1, 2, 0};
  for (int k = 0; k < 6; ++k) {
    const double ab = 10.0 * ia[k] + ib[k];
    v[std::string("sigma_c_") + comp[k]] = 100.0 + ab;
    v[std::string("sigma_k_") + comp[k]] = 200.0 + ab;
    v[std::string("F_") + comp[k]] = 300.0 + ab;
  }
  return v;
}

TEST(StandardColumns, AreTheSchemasWithTheirUnitsInOrder) {
  records::SeriesTable table;
  add_standard_columns(table);
  ASSERT_EQ(table.columns().size(), records::kStandardColumns.size());
  for (std::size_t i = 0; i < table.columns().size(); ++i) {
    EXPECT_EQ(table.columns()[i].name, records::kStandardColumns[i].name) << i;
    EXPECT_EQ(table.columns()[i].unit, records::kStandardColumns[i].unit) << i;
  }
}

TEST(StandardColumns, EachHoldsItsQuantity) {
  const std::vector<double> row = standard_row(distinct_sample());
  const std::map<std::string, double> expected = expected_values();
  ASSERT_EQ(row.size(), records::kStandardColumns.size());
  ASSERT_EQ(expected.size(), records::kStandardColumns.size());
  for (std::size_t i = 0; i < row.size(); ++i) {
    const std::string name(records::kStandardColumns[i].name);
    ASSERT_TRUE(expected.count(name)) << name;
    EXPECT_EQ(row[i], expected.at(name)) << name;
  }
  // The row appends to the table of add_standard_columns.
  records::SeriesTable table;
  add_standard_columns(table);
  table.append_row(row);
  EXPECT_EQ(table.at(Column::kSigmaCZx).values.front(), 120.0);
}

dem::TestPlan plan_of(const std::string& mode) {
  return dem::TestPlan{"d2_nu0.700", mode, dem::Vec3(-1.0, 0.0, 1.0), "nu0.700", {}, 0};
}

TEST(StandardColumns, AnEmptyRecordHasTheSchemasModeAndColumns) {
  const records::TestRecord rec = empty_record(plan_of("d2"));
  EXPECT_TRUE(rec.has_mode(records::Mode::kD2));
  EXPECT_EQ(rec.series.columns().size(), records::kStandardColumns.size());
  EXPECT_EQ(rec.series.rows(), 0U);
  // Not a schema mode: refused, not written.
  EXPECT_THROW(static_cast<void>(empty_record(plan_of("D2"))), std::invalid_argument);
}

}  // namespace
}  // namespace demcal::run
