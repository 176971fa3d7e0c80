#include "util.hpp"

#include <fcntl.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <system_error>

#include <fmt/format.h>

#include "demcal/common/number_format.hpp"
#include "demcal/common/printable.hpp"
#include "demcal/report/report.hpp"

namespace demcal::report::detail {

namespace {

// Writes all of `content` to `fd`; errno of the first failed write, or 0.
int write_all(int fd, std::string_view content) {
  const char* p = content.data();
  std::size_t left = content.size();
  while (left > 0) {
    const ssize_t n = ::write(fd, p, left);
    if (n < 0) {
      if (errno == EINTR) {
        continue;
      }
      return errno;
    }
    p += n;
    left -= static_cast<std::size_t>(n);
  }
  return 0;
}

std::string bytes(unsigned long long n) {
  if (n < 1000) {
    return std::to_string(n) + " bytes";
  }
  const char* unit[] = {"kB", "MB", "GB", "TB", "PB"};
  double v = static_cast<double>(n);
  int u = -1;
  while (v >= 1000.0 && u < 4) {
    v /= 1000.0;
    ++u;
  }
  return fmt(v, 3) + " " + unit[u];
}

}  // namespace

std::string num(double v) {
  return common::shortest_number_plain_nan(v);
}

std::string script_num(double v) {
  if (!std::isfinite(v)) {
    throw std::logic_error("a non-finite number (" + num(v) + ") for a gnuplot script");
  }
  return num(v);
}

std::string quote(std::string_view s) {
  for (const char c : s) {
    const auto u = static_cast<unsigned char>(c);
    const bool safe = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                      std::string_view(" _.,+-/=()#").find(c) != std::string_view::npos ||
                      u >= 0x80;
    if (!safe) {
      throw std::logic_error("a gnuplot string with a character outside the safe set: '" +
                             common::printable(s) + "'");
    }
  }
  std::string out;
  out.reserve(s.size() + 2);
  out += '\'';
  out += s;
  out += '\'';
  return out;
}

std::string fmt(double v, int digits) {
  if (std::isnan(v)) {
    return "nan";
  }
  return ::fmt::format("{:.{}g}", v, digits);  // printf's %.*g
}

std::string html(std::string_view text) {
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

Csv::Csv(std::string file, std::vector<std::string> header)
    : file_(std::move(file)), header_(std::move(header)) {}

Csv& Csv::row(std::string_view test) {
  rows_.emplace_back();
  rows_.back().reserve(header_.size());
  row_test_ = test;
  return *this;
}

Csv& Csv::cell(std::string_view text) {
  if (rows_.empty()) {
    throw std::logic_error("Csv::Cell before Row");
  }
  if (text.find_first_of(",\"\n\r") != std::string_view::npos) {
    const std::size_t col = rows_.back().size();
    throw ReportError(
        "cannot write " + file_ + ": line " + std::to_string(rows_.size() + 1) +
        (row_test_.empty() ? std::string() : " (test '" + common::printable(row_test_) + "')") +
        ", column " + (col < header_.size() ? header_[col] : std::to_string(col + 1)) +
        ": the cell '" + common::printable(text) +
        "' contains a comma, a quote or a line break, which CSV cells of the report cannot hold");
  }
  rows_.back().emplace_back(text);
  return *this;
}

Csv& Csv::cell(double v) {
  return cell(std::string_view(num(v)));
}

Csv& Csv::cell(long long v) {
  return cell(std::string_view(std::to_string(v)));
}

std::string Csv::text() const {
  std::string out;
  auto line = [&out](const std::vector<std::string>& cells) {
    for (std::size_t i = 0; i < cells.size(); ++i) {
      if (i) {
        out += ',';
      }
      out += cells[i];
    }
    out += '\n';
  };
  line(header_);
  for (const auto& r : rows_) {
    if (r.size() != header_.size()) {
      throw std::logic_error(file_ + ": CSV row with " + std::to_string(r.size()) +
                             " cells, header has " + std::to_string(header_.size()));
    }
    line(r);
  }
  return out;
}

void write_file(const std::filesystem::path& dir, const std::string& name,
                std::string_view content) {
  const std::filesystem::path path = dir / name;
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) {
    throw ReportError("cannot write " + path.string() + ": " + std::strerror(errno));
  }
  int err = write_all(fd, content);
  if (::close(fd) != 0 && err == 0) {
    err = errno;
  }
  if (err != 0) {
    ::unlink(path.c_str());
    throw ReportError("cannot write " + path.string() + ": " + std::strerror(err));
  }
}

std::string why_not_writable(const std::filesystem::path& dir) {
  std::string free_space;
  struct statvfs fs {};
  if (::statvfs(dir.c_str(), &fs) == 0) {
    free_space = bytes(static_cast<unsigned long long>(fs.f_bavail) * fs.f_frsize) + " free";
  }
  // A probe of 64 kB, synced: a full disk fails the write or, on some file systems, the sync.
  const std::filesystem::path probe = dir / ".write-probe";
  const int fd = ::open(probe.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  int err = fd < 0 ? errno : 0;
  if (fd >= 0) {
    const std::string block(std::size_t{64} * 1024, '\0');
    err = write_all(fd, block);
    if (err == 0 && ::fsync(fd) != 0) {
      err = errno;
    }
    if (::close(fd) != 0 && err == 0) {
      err = errno;
    }
    ::unlink(probe.c_str());
  }
  if (err == 0) {
    return "";
  }
  return "writing in " + dir.string() + " fails: " + std::strerror(err) +
         (free_space.empty() ? std::string() : " (" + free_space + ")");
}

}  // namespace demcal::report::detail
