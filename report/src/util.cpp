#include "util.hpp"

#include <array>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <stdexcept>
#include <system_error>

#include "demcal/report/report.hpp"

namespace demcal::report::detail {

std::string Num(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  std::array<char, 64> buf{};
  const auto res = std::to_chars(buf.data(), buf.data() + buf.size(), v);
  return std::string(buf.data(), res.ptr);
}

std::string Fmt(double v, int digits) {
  if (std::isnan(v)) return "nan";
  std::array<char, 64> buf{};
  std::snprintf(buf.data(), buf.size(), "%.*g", digits, v);
  return buf.data();
}

std::string Html(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (const char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&#39;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

Csv::Csv(std::vector<std::string> header) : header_(std::move(header)) {}

Csv& Csv::Row() {
  rows_.emplace_back();
  rows_.back().reserve(header_.size());
  return *this;
}

Csv& Csv::Cell(std::string_view text) {
  if (rows_.empty()) throw std::logic_error("Csv::Cell before Row");
  if (text.find_first_of(",\"\n\r") != std::string_view::npos) {
    throw std::invalid_argument("CSV cell with a comma, quote or newline: " + std::string(text));
  }
  rows_.back().emplace_back(text);
  return *this;
}

Csv& Csv::Cell(double v) {
  return Cell(std::string_view(Num(v)));
}

Csv& Csv::Cell(long long v) {
  return Cell(std::string_view(std::to_string(v)));
}

std::string Csv::Text() const {
  std::string out;
  auto line = [&out](const std::vector<std::string>& cells) {
    for (std::size_t i = 0; i < cells.size(); ++i) {
      if (i) out += ',';
      out += cells[i];
    }
    out += '\n';
  };
  line(header_);
  for (const auto& r : rows_) {
    if (r.size() != header_.size()) {
      throw std::logic_error("CSV row with " + std::to_string(r.size()) + " cells, header has " +
                             std::to_string(header_.size()));
    }
    line(r);
  }
  return out;
}

void WriteFileAtomic(const std::filesystem::path& dir, const std::string& name,
                     std::string_view content) {
  const std::filesystem::path tmp = dir / (std::string(kTmpPrefix) + name);
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    if (!f) throw ReportError("cannot write " + tmp.string());
    f.write(content.data(), static_cast<std::streamsize>(content.size()));
    f.close();
    if (!f) {
      std::error_code ec;
      std::filesystem::remove(tmp, ec);
      throw ReportError("cannot write " + tmp.string() + " (disk full?)");
    }
  }
  RenameInDir(dir, tmp.filename().string(), name);
}

void RenameInDir(const std::filesystem::path& dir, const std::string& from, const std::string& to) {
  std::error_code ec;
  std::filesystem::rename(dir / from, dir / to, ec);
  if (ec) {
    std::error_code ignored;
    std::filesystem::remove(dir / from, ignored);
    throw ReportError("cannot rename " + (dir / from).string() + " to " + (dir / to).string() +
                      ": " + ec.message());
  }
}

}  // namespace demcal::report::detail
