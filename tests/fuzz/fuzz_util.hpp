#pragma once
// What the entry points share (entry_points.hpp): the rule for refusal messages and the folders
// that an input may write into.
#include <filesystem>
#include <set>
#include <string>
#include <string_view>

#include "demcal/records/record.hpp"
#include "entry_points.hpp"

namespace demcal::fuzz::detail {

// `what` into *message, and kRefused; throws std::logic_error naming `stage` when `what` is not
// one line of text (empty, or holding a control byte: below 0x20 but a tab, or 0x7f).
Verdict refuse(std::string_view stage, const std::string& what, std::string* message);

// A new empty folder for one input, under a folder of this process's own
// (TMPDIR/demcal_fuzz_<target>_<pid>/<serial>/, the process folder removed at exit when
// empty), removed with what it holds when the InputDir goes (also when a check throws, so that
// the next input of a replay is not blamed for it). The process folder holds nothing else
// between inputs: leftovers() names what it holds besides `input`.
class InputDir {
 public:
  explicit InputDir(std::string_view target);
  ~InputDir();
  InputDir(const InputDir&) = delete;
  InputDir& operator=(const InputDir&) = delete;
  [[nodiscard]] const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};
std::set<std::string> leftovers(const std::filesystem::path& input);

// The file that hostile names and strings of the inputs try to create ("touch" it):
// TMPDIR/demcal_fuzz_marker (the checked-in inputs name /tmp/demcal_fuzz_marker). Removed before
// each input; its presence afterwards is a bug.
std::filesystem::path marker();
void clear_marker();
// Throws std::logic_error naming `stage` when the marker exists.
void check_marker(std::string_view stage);

// The names of the entries of `dir` (none when it does not exist).
std::set<std::string> entries(const std::filesystem::path& dir);

// Where `b` differs from `a` ("" when they are equal): every field of the header, the tests and
// the checkpoint, every number bit for bit (NaN payloads and the sign of zero included).
std::string record_difference(const records::RunRecord& a, const records::RunRecord& b);

// `s` through common::printable(), cut to 200 bytes, for the messages of the checks.
std::string shown(std::string_view s);

}  // namespace demcal::fuzz::detail
