#pragma once
// The tests' scratch folders under the temp directory (std::filesystem::temp_directory_path(),
// $TMPDIR or /tmp): each is removed with all it holds when its ScratchDir goes, so that a run of
// the suite leaves nothing there. DEMCAL_KEEP_TEST_FILES=1 keeps them, for debugging, and names
// each kept folder on stderr (tests/README.md).
//
// Every test module takes its folders from here (demcal_add_test puts tests/common on the include
// path); the names carry the process id, since ctest runs the tests of one binary as parallel
// processes.
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <string>
#include <string_view>
#include <system_error>

namespace demcal::test_support {

// Whether DEMCAL_KEEP_TEST_FILES is "1": scratch folders are then left in place.
inline bool keep_test_files() {
  const char* v = std::getenv("DEMCAL_KEEP_TEST_FILES");
  return v != nullptr && std::string_view(v) == "1";
}

// TMPDIR/<name>_<pid>, created empty (a folder of that name left by an earlier process of the same
// id is emptied first) and removed with its contents by the destructor.
class ScratchDir {
 public:
  explicit ScratchDir(std::string_view name)
      : path_(std::filesystem::temp_directory_path() /
              (std::string(name) + "_" + std::to_string(::getpid()))) {
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~ScratchDir() {
    if (keep_test_files()) {
      std::cerr << "DEMCAL_KEEP_TEST_FILES=1: kept " << path_.string() << "\n";
      return;
    }
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;

  [[nodiscard]] const std::filesystem::path& path() const { return path_; }
  [[nodiscard]] std::filesystem::path operator/(std::string_view file) const {
    return path_ / file;
  }

 private:
  std::filesystem::path path_;
};

// The one scratch folder of this test process, TMPDIR/<name>_<pid>, removed when the process ends
// normally (a crashed test leaves it). `name` is that of the first call: a module names it once.
inline const std::filesystem::path& process_scratch(std::string_view name) {
  static const ScratchDir dir(name);
  return dir.path();
}

}  // namespace demcal::test_support
