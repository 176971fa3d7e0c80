#include "fuzz_util.hpp"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cstdlib>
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

std::string shown(std::string_view s) {
  return common::printable(s, 200);
}

}  // namespace demcal::fuzz::detail
