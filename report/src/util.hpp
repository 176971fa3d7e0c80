#pragma once
// Small helpers of the report module: number formatting, CSV tables, HTML escaping and file
// writes. Internal to report/.
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace demcal::report::detail {

// Shortest text that reads back to the same double ("nan", "inf", "-inf" for non-finite values),
// for CSV cells: common::shortest_number_plain_nan().
std::string num(double v);
// The same for a number written into a gnuplot script, where "nan" or "inf" would be read as an
// undefined variable: throws std::logic_error for a non-finite value (the figures compute every
// such number from finite data, so one is a programming error).
std::string script_num(double v);
// A string of the report's own (a file or column name, a colour, a title of fixed words and
// numbers) as a gnuplot string constant: single-quoted, where gnuplot substitutes neither a
// backtick command nor a macro. Record text never comes here (it reaches gnuplot only through
// data files), and a character outside the safe set (letters, digits, space, _ . , + - / = ( ) #
// and the bytes of non-ASCII UTF-8 characters) is a programming error, refused so that no future
// caller can pass record text into a script.
std::string quote(std::string_view s);
// For people: %.*g with `digits` significant digits ("–" never; "nan" for NaN).
std::string fmt(double v, int digits = 4);

// Escapes &, <, >, " and ' for HTML text and attribute values.
std::string html(std::string_view text);

// A CSV table: one header line, then rows. Cells must not contain commas, quotes or newlines
// (valid record names and numbers do not); cell() refuses them with a ReportError naming the
// file, the line, the column and the test of the row.
class Csv {
 public:
  Csv(std::string file, std::vector<std::string> header);
  // Starts a new row, of test `test` (for messages); then cell() appends to it.
  Csv& row(std::string_view test = {});
  Csv& cell(std::string_view text);
  Csv& cell(double v);
  Csv& cell(long long v);
  Csv& cell(std::size_t v) { return cell(static_cast<long long>(v)); }
  [[nodiscard]] std::string text() const;
  [[nodiscard]] std::size_t rows() const { return rows_.size(); }
  [[nodiscard]] const std::string& file() const { return file_; }

 private:
  std::string file_;
  std::vector<std::string> header_;
  std::vector<std::vector<std::string>> rows_;
  std::string row_test_;
};

// Writes `content` to dir/name (created or truncated). Throws ReportError naming the file and
// the system's reason ("No space left on device").
void write_file(const std::filesystem::path& dir, const std::string& name,
                std::string_view content);

// Why files cannot be written in `dir`, or "" when a probe write succeeds: the system's reason
// for a failed probe write, with the free space of the file system ("No space left on device;
// 0 bytes free"). For messages about an output that a subprocess did not write.
std::string why_not_writable(const std::filesystem::path& dir);

}  // namespace demcal::report::detail
