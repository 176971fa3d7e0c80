// The schema tables (records/schema.hpp): complete and consistent, in agreement with
// docs/data-format.md, and with the columns of the shipped records (data/paper.h5, written by
// `demcal simulate`).
#include "demcal/records/schema.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "demcal/records/hdf5_io.hpp"
#include "demcal/records/names.hpp"
#include "demcal/records/record.hpp"

namespace demcal::records {
namespace {

std::string read_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  EXPECT_TRUE(in) << "cannot read " << path;
  std::ostringstream os;
  os << in.rdbuf();
  return os.str();
}

// The lines of `text` from the first line equal to `header` up to the next blank line.
std::vector<std::string> table_after(const std::string& text, const std::string& header) {
  std::istringstream in(text);
  std::vector<std::string> lines;
  bool inside = false;
  for (std::string line; std::getline(in, line);) {
    if (!inside) {
      inside = line == header;
      continue;
    }
    if (line.empty()) break;
    lines.push_back(line);
  }
  return lines;
}

TEST(Schema, EveryModeRoundTripsThroughItsName) {
  std::set<std::string_view> names;
  for (const ModeName& m : kModes) {
    EXPECT_EQ(to_string(m.mode), m.name);
    EXPECT_EQ(find_mode(m.name), m.mode);
    EXPECT_EQ(parse_mode(m.name), m.mode);
    EXPECT_TRUE(is_mode(m.name));
    EXPECT_EQ(mode_problem(m.name), "");
    EXPECT_EQ(name_problem(m.name), "") << m.name;  // a mode is also a valid test name
    EXPECT_TRUE(names.insert(m.name).second) << "mode name '" << m.name << "' twice";
  }
}

TEST(Schema, AnUnknownModeIsRefusedWithTheList) {
  // Case counts, and nothing is trimmed.
  for (const std::string bad : {"D2", "Iso", "", "iso ", "d4", "custom\n"}) {
    EXPECT_FALSE(find_mode(bad).has_value()) << bad;
    EXPECT_FALSE(is_mode(bad)) << bad;
    try {
      static_cast<void>(parse_mode(bad));
      ADD_FAILURE() << "parse_mode accepted '" << bad << "'";
    } catch (const std::invalid_argument& e) {
      EXPECT_EQ(std::string(e.what()), mode_problem(bad));
      EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos) << e.what();
    }
  }
  EXPECT_EQ(mode_problem("D2"), "mode 'D2' is not one of prepare, iso, uni, d2, d3 or custom");
  EXPECT_EQ(mode_problem("custom\n"),
            "mode 'custom\\x0a' is not one of prepare, iso, uni, d2, d3 or custom");
}

TEST(Schema, EveryStandardColumnHasAValidNameAUnitAndAMeaning) {
  std::set<std::string_view> names;
  for (const ColumnSpec& c : kStandardColumns) {
    EXPECT_EQ(name_problem(c.name), "") << c.name;
    EXPECT_TRUE(names.insert(c.name).second) << "column '" << c.name << "' twice";
    // What the writer refuses in a unit: empty here too, over 64 bytes, control characters.
    EXPECT_FALSE(c.unit.empty()) << c.name;
    EXPECT_LE(c.unit.size(), 64U) << c.name;
    for (const char ch : c.unit) EXPECT_GE(static_cast<unsigned char>(ch), 0x20U) << c.name;
    // One cell of a Markdown table.
    EXPECT_FALSE(c.meaning.empty()) << c.name;
    EXPECT_EQ(c.meaning.find('|'), std::string_view::npos) << c.name;
    EXPECT_EQ(c.meaning.find('\n'), std::string_view::npos) << c.name;
    EXPECT_EQ(find_column(c.name), c.column);
    EXPECT_EQ(column_name(c.column), c.name);
    EXPECT_EQ(column_unit(c.column), c.unit);
  }
  EXPECT_FALSE(find_column("p").has_value());
  EXPECT_FALSE(find_column("NU").has_value());
}

TEST(Schema, AddColumnTakesTheNameAndUnitOfTheSchema) {
  SeriesTable table;
  table.add_column(Column::kStrainRate);
  table.add_column(Column::kNu);
  ASSERT_EQ(table.columns().size(), 2U);
  // The unit of docs/data-format.md's table: strain_rate in 1/s, nu dimensionless.
  EXPECT_EQ(table.columns()[0].name, "strain_rate");
  EXPECT_EQ(table.columns()[0].unit, "1/s");
  EXPECT_EQ(table.columns()[1].name, "nu");
  EXPECT_EQ(table.columns()[1].unit, "1");
  EXPECT_TRUE(table.has(Column::kNu));
  EXPECT_FALSE(table.has(Column::kPStar));
  EXPECT_EQ(&table.at(Column::kNu), &table.at("nu"));
  EXPECT_THROW(static_cast<void>(table.at(Column::kPStar)), std::out_of_range);
  EXPECT_THROW(table.add_column(Column::kNu), std::invalid_argument);
}

TEST(Schema, HasModeIsTheTestsModeOnly) {
  TestRecord t;
  EXPECT_TRUE(t.has_mode(Mode::kCustom));  // the default: a test of no programme step
  t.mode = Mode::kD2;
  for (const ModeName& m : kModes) EXPECT_EQ(t.has_mode(m.mode), m.mode == Mode::kD2) << m.name;
}

// The table "Standard series columns" of docs/data-format.md is the schema's, row for row: one
// row per column, in file order. On a difference the test prints the table to paste there.
TEST(Schema, DocsColumnTableIsTheSchemas) {
  const std::string docs = read_text(DEMCAL_SOURCE_DIR "/docs/data-format.md");
  std::vector<std::string> expected = {"|---|---|---|"};
  for (const ColumnSpec& c : kStandardColumns) {
    expected.push_back("| " + std::string(c.name) + " | " + std::string(c.unit) + " | " +
                       std::string(c.meaning) + " |");
  }
  const std::vector<std::string> found = table_after(docs, "| column | unit | meaning |");
  std::string table = "| column | unit | meaning |\n";
  for (const std::string& line : expected) table += line + "\n";
  EXPECT_EQ(found, expected)
      << "docs/data-format.md, \"Standard series columns\", should hold the table of "
         "records/schema.hpp:\n"
      << table;
}

// The modes of docs/data-format.md (the convention and the test table) are the schema's.
TEST(Schema, DocsModesAreTheSchemas) {
  const std::string docs = read_text(DEMCAL_SOURCE_DIR "/docs/data-format.md");
  std::string listed;    // `prepare`, `iso`, ... `custom`
  std::string sentence;  // `prepare`, `iso`, ..., `d3` or `custom`
  for (std::size_t i = 0; i < kModes.size(); ++i) {
    const std::string quoted = "`" + std::string(kModes[i].name) + "`";
    listed += (i == 0 ? "" : ", ") + quoted;
    sentence += (i == 0 ? "" : i + 1 == kModes.size() ? " or " : ", ") + quoted;
  }
  EXPECT_NE(docs.find("a test's `mode` is one of " + listed + ";"), std::string::npos)
      << "docs/data-format.md, Conventions, should list the modes " << listed;
  EXPECT_NE(docs.find("| `mode` | attribute | string | yes | " + sentence + " |"),
            std::string::npos)
      << "docs/data-format.md, the test table, should list the modes " << sentence;
}

// Every test of the shipped records (written by `demcal simulate`) holds exactly the standard
// columns of the schema, with its units, in its order: the schema is the layout of the files.
TEST(Schema, ShippedRecordsHoldTheStandardColumnsInOrder) {
  const RunRecord run = read_run(DEMCAL_SHIPPED_DATA_DIR "/paper.h5");
  ASSERT_FALSE(run.tests.empty());
  for (const TestRecord& t : run.tests) {
    EXPECT_NE(t.mode, Mode::kCustom) << t.name;  // the paper's programme has no custom test
    const std::vector<Series>& cols = t.series.columns();
    ASSERT_EQ(cols.size(), kStandardColumns.size()) << t.name;
    for (std::size_t i = 0; i < cols.size(); ++i) {
      EXPECT_EQ(cols[i].name, kStandardColumns[i].name) << t.name << " column " << i;
      EXPECT_EQ(cols[i].unit, kStandardColumns[i].unit) << t.name << " " << cols[i].name;
    }
  }
}

}  // namespace
}  // namespace demcal::records
