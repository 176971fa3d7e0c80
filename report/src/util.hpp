#pragma once
// Small helpers of the report module: number formatting, CSV tables, HTML escaping and atomic
// file writes. Internal to report/.
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace demcal::report::detail {

// Shortest text that reads back to the same double ("nan", "inf", "-inf" for non-finite values).
std::string Num(double v);
// For people: %.*g with `digits` significant digits ("–" never; "nan" for NaN).
std::string Fmt(double v, int digits = 4);

// Escapes &, <, >, " and ' for HTML text and attribute values.
std::string Html(std::string_view text);

// A CSV table: one header line, then rows. Cells must not contain commas, quotes or newlines
// (test names and numbers do not); Add() refuses them.
class Csv {
 public:
  explicit Csv(std::vector<std::string> header);
  // Starts a new row; then Cell() appends to it.
  Csv& Row();
  Csv& Cell(std::string_view text);
  Csv& Cell(double v);
  Csv& Cell(long long v);
  [[nodiscard]] std::string Text() const;
  [[nodiscard]] std::size_t rows() const { return rows_.size(); }

 private:
  std::vector<std::string> header_;
  std::vector<std::vector<std::string>> rows_;
};

// Writes `content` to dir/(".tmp." + name), then renames it to dir/name. Throws ReportError
// naming the file.
void WriteFileAtomic(const std::filesystem::path& dir, const std::string& name,
                     std::string_view content);
// Renames dir/from to dir/to; throws ReportError naming both.
void RenameInDir(const std::filesystem::path& dir, const std::string& from, const std::string& to);

inline constexpr std::string_view kTmpPrefix = ".tmp.";

}  // namespace demcal::report::detail
