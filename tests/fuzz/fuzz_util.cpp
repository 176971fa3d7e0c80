#include "fuzz_util.hpp"

#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <stdexcept>
#include <string>
#include <system_error>
#include <vector>

#include "demcal/common/printable.hpp"

namespace demcal::fuzz::detail {

namespace fs = std::filesystem;

Verdict refuse(std::string_view stage, const std::string& what, std::string* message) {
  bool one_line = !what.empty();
  for (const char c : what) {
    const auto u = static_cast<unsigned char>(c);
    if ((u < 0x20 && c != '\t') || u == 0x7f) one_line = false;
  }
  if (!one_line)
    throw std::logic_error(std::string(stage) + ": the refusal is not one line of text: \"" +
                           shown(what) + "\"");
  if (message != nullptr) *message = what;
  return Verdict::kRefused;
}

namespace {

fs::path process_dir(std::string_view target) {
  return fs::temp_directory_path() /
         ("demcal_fuzz_" + std::string(target) + "_" + std::to_string(getpid()));
}

// The process folders made, removed at exit when empty (after a crash they stay, with the input's
// files).
std::vector<fs::path>& made() {
  static std::vector<fs::path> dirs;
  return dirs;
}

void remove_empty_process_dirs() {
  std::error_code ec;
  for (const fs::path& d : made()) fs::remove(d, ec);  // only if empty
}

}  // namespace

InputDir::InputDir(std::string_view target) {
  static std::atomic<unsigned long> serial{0};
  const fs::path parent = process_dir(target);
  {
    static std::mutex mutex;
    const std::lock_guard<std::mutex> lock(mutex);
    if (std::find(made().begin(), made().end(), parent) == made().end()) {
      if (made().empty()) std::atexit(remove_empty_process_dirs);
      made().push_back(parent);
    }
  }
  path_ = parent / std::to_string(serial++);
  fs::create_directories(path_);
}

InputDir::~InputDir() {
  std::error_code ec;
  fs::remove_all(path_, ec);
}

std::set<std::string> leftovers(const fs::path& input) {
  std::set<std::string> out = entries(input.parent_path());
  out.erase(input.filename().string());
  return out;
}

fs::path marker() {
  return fs::temp_directory_path() / "demcal_fuzz_marker";
}

void clear_marker() {
  std::error_code ec;
  fs::remove(marker(), ec);
}

void check_marker(std::string_view stage) {
  std::error_code ec;
  if (fs::exists(fs::symlink_status(marker(), ec)))
    throw std::logic_error(std::string(stage) + ": the input created the marker file " +
                           marker().string());
}

std::set<std::string> entries(const fs::path& dir) {
  std::set<std::string> out;
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec))
    out.insert(it->path().filename().string());
  return out;
}

namespace {

bool same_bits(double a, double b) {
  return std::memcmp(&a, &b, sizeof a) == 0;
}

template <std::size_t N>
bool same_bits(const std::array<double, N>& a, const std::array<double, N>& b) {
  for (std::size_t i = 0; i < N; ++i)
    if (!same_bits(a[i], b[i])) return false;
  return true;
}

bool same_bits(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && std::equal(a.begin(), a.end(), b.begin(),
                                            [](double x, double y) { return same_bits(x, y); });
}

bool same_bits(const std::map<std::string, double>& a, const std::map<std::string, double>& b) {
  return a.size() == b.size() &&
         std::equal(a.begin(), a.end(), b.begin(), [](const auto& x, const auto& y) {
           return x.first == y.first && same_bits(x.second, y.second);
         });
}

std::string snapshot_difference(const records::Snapshot& a, const records::Snapshot& b) {
  if (a.name != b.name) return "name";
  if (!same_bits(a.time, b.time) || a.step != b.step) return "time or step";
  if (!same_bits(a.lengths, b.lengths) || !same_bits(a.reference_lengths, b.reference_lengths))
    return "lengths";
  if (!same_bits(a.density, b.density)) return "density";
  const std::array<const std::vector<double>*, 10> xa = {&a.x,  &a.y,  &a.z,  &a.vx, &a.vy,
                                                         &a.vz, &a.fx, &a.fy, &a.fz, &a.radius};
  const std::array<const std::vector<double>*, 10> xb = {&b.x,  &b.y,  &b.z,  &b.vx, &b.vy,
                                                         &b.vz, &b.fx, &b.fy, &b.fz, &b.radius};
  for (std::size_t i = 0; i < xa.size(); ++i)
    if (!same_bits(*xa[i], *xb[i])) return "particle array " + std::to_string(i);
  return {};
}

std::string test_difference(const records::TestRecord& a, const records::TestRecord& b) {
  if (a.name != b.name) return "name";
  if (a.mode != b.mode || !same_bits(a.direction, b.direction)) return "mode or direction";
  if (a.start_state != b.start_state || a.complete != b.complete) return "start or completion";
  if (!same_bits(a.numbers, b.numbers)) return "numbers";
  if (a.strings != b.strings) return "strings";
  const auto &ca = a.series.columns(), &cb = b.series.columns();
  if (ca.size() != cb.size()) return "column count";
  for (std::size_t i = 0; i < ca.size(); ++i)
    if (ca[i].name != cb[i].name || ca[i].unit != cb[i].unit ||
        !same_bits(ca[i].values, cb[i].values))
      return "column " + ca[i].name;
  if (a.snapshots.size() != b.snapshots.size()) return "snapshot count";
  for (std::size_t i = 0; i < a.snapshots.size(); ++i)
    if (const std::string d = snapshot_difference(a.snapshots[i], b.snapshots[i]); !d.empty())
      return "snapshot " + a.snapshots[i].name + ": " + d;
  return {};
}

}  // namespace

std::string record_difference(const records::RunRecord& a, const records::RunRecord& b) {
  if (a.schema_version != b.schema_version || a.demcal_version != b.demcal_version)
    return "versions";
  if (a.config_text != b.config_text) return "config text";
  if (a.seed != b.seed || a.host != b.host) return "seed or host";
  if (a.start_time != b.start_time || a.end_time != b.end_time) return "times";
  if (!same_bits(a.parameters, b.parameters)) return "parameters";
  if (a.quasi_static.has_value() != b.quasi_static.has_value()) return "quasi_static";
  if (a.quasi_static) {
    const auto &qa = *a.quasi_static, &qb = *b.quasi_static;
    if (!same_bits(qa.max_inertial_number, qb.max_inertial_number) ||
        !same_bits(qa.max_kinetic_ratio, qb.max_kinetic_ratio) ||
        !same_bits(qa.min_p_star, qb.min_p_star))
      return "quasi_static";
  }
  if (a.tests.size() != b.tests.size()) return "test count";
  for (std::size_t i = 0; i < a.tests.size(); ++i)
    if (const std::string d = test_difference(a.tests[i], b.tests[i]); !d.empty())
      return "test " + a.tests[i].name + ": " + d;
  if (a.checkpoint.has_value() != b.checkpoint.has_value()) return "checkpoint";
  if (a.checkpoint)
    if (const std::string d = test_difference(*a.checkpoint, *b.checkpoint); !d.empty())
      return "checkpoint: " + d;
  return {};
}

std::string shown(std::string_view s) {
  return common::printable(s, 200);
}

}  // namespace demcal::fuzz::detail
