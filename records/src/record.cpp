// The record types: SeriesTable's column bookkeeping and the look-ups of RunRecord.
#include "demcal/records/record.hpp"

#include <stdexcept>
#include <utility>

namespace demcal::records {

namespace {

std::string column_list(const std::vector<Series>& columns) {
  if (columns.empty()) {
    return "none";
  }
  std::string out;
  for (const Series& s : columns) {
    if (!out.empty()) {
      out += ", ";
    }
    out += s.name;
  }
  return out;
}

}  // namespace

void SeriesTable::add_column(const std::string& name, const std::string& unit) {
  if (name.empty()) {
    throw std::invalid_argument("series column name is empty");
  }
  if (has(name)) {
    throw std::invalid_argument("series column '" + name + "' exists already");
  }
  if (rows() > 0) {
    throw std::invalid_argument("cannot add series column '" + name + "' to a table with " +
                                std::to_string(rows()) + " rows");
  }
  columns_.push_back(Series{name, unit, {}});
}

void SeriesTable::add_column(Column column) {
  add_column(std::string(column_name(column)), std::string(column_unit(column)));
}

void SeriesTable::append_row(const std::vector<double>& row) {
  if (columns_.empty()) {
    throw std::invalid_argument("cannot append a row to a table without columns");
  }
  if (row.size() != columns_.size()) {
    throw std::invalid_argument("series row has " + std::to_string(row.size()) +
                                " values, the table has " + std::to_string(columns_.size()) +
                                " columns (" + column_list(columns_) + ")");
  }
  for (std::size_t c = 0; c < row.size(); ++c) {
    columns_[c].values.push_back(row[c]);
  }
}

void SeriesTable::add_series(Series s) {
  if (s.name.empty()) {
    throw std::invalid_argument("series column name is empty");
  }
  if (has(s.name)) {
    throw std::invalid_argument("series column '" + s.name + "' exists already");
  }
  if (!columns_.empty() && s.values.size() != rows()) {
    throw std::invalid_argument("series column '" + s.name + "' has " +
                                std::to_string(s.values.size()) + " values, the table has " +
                                std::to_string(rows()) + " rows");
  }
  columns_.push_back(std::move(s));
}

std::size_t SeriesTable::rows() const {
  return columns_.empty() ? 0 : columns_.front().values.size();
}

bool SeriesTable::has(const std::string& name) const {
  for (const Series& s : columns_) {
    if (s.name == name) {
      return true;
    }
  }
  return false;
}

bool SeriesTable::has(Column column) const {
  return has(std::string(column_name(column)));
}

const Series& SeriesTable::at(Column column) const {
  return at(std::string(column_name(column)));
}

const Series& SeriesTable::at(const std::string& name) const {
  for (const Series& s : columns_) {
    if (s.name == name) {
      return s;
    }
  }
  throw std::out_of_range("no series column '" + name + "' (columns: " + column_list(columns_) +
                          ")");
}

void SeriesTable::truncate(std::size_t n) {
  for (Series& s : columns_) {
    if (n < s.values.size()) {
      s.values.resize(n);
    }
  }
}

const TestRecord* RunRecord::find_test(const std::string& name) const {
  for (const TestRecord& t : tests) {
    if (t.name == name) {
      return &t;
    }
  }
  return nullptr;
}

const Snapshot* RunRecord::find_snapshot(const std::string& name) const {
  for (const TestRecord& t : tests) {
    for (const Snapshot& s : t.snapshots) {
      if (s.name == name) {
        return &s;
      }
    }
  }
  return nullptr;
}

}  // namespace demcal::records
