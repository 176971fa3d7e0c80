#pragma once
// The report folder, all or nothing: the report is built in a staging folder beside it (same
// parent, ".NAME.tmp-PID") and swapped in whole when everything succeeded, so the folder holds
// either the previous report or the new one, never a mix. Internal to report/.
#include <filesystem>
#include <string>

namespace demcal::report::detail {

class StagedFolder {
 public:
  // Resolves `output_dir` without writing anything. A trailing slash is dropped and a symbolic
  // link is followed to the folder it names (which is then replaced). Refused with a ReportError:
  // a path without a folder name ("", ".", "..", "/", "a/.."), an existing file that is not a
  // folder, a link to nothing, a mount point, and a folder holding the current directory.
  explicit StagedFolder(const std::string& output_dir);
  // Removes the staging folder unless commit() succeeded.
  ~StagedFolder();
  StagedFolder(const StagedFolder&) = delete;
  StagedFolder& operator=(const StagedFolder&) = delete;

  // Creates the parent folders, removes the staging folders of killed runs beside the folder
  // (their process gone) and stale ".tmp.*" files of older versions inside it, and creates the
  // staging folder. Throws ReportError.
  void begin();

  // Puts the staging folder in place of the report folder: a rename when there is none, else an
  // atomic exchange (Linux renameat2 RENAME_EXCHANGE; where the file system lacks it, two
  // renames with a moment without the folder) and the removal of the old one. Throws
  // ReportError when the folder cannot be replaced (it is then as it was). Returns "" or a
  // warning: the old report could not be removed (its path).
  std::string commit();

  [[nodiscard]] const std::filesystem::path& target() const { return target_; }
  [[nodiscard]] const std::filesystem::path& staging() const { return staging_; }
  // Whether the report folder existed when it was resolved.
  [[nodiscard]] bool existed() const { return existed_; }

 private:
  std::filesystem::path target_;   // the report folder (a link followed)
  std::filesystem::path parent_;   // its parent ("." for a bare name)
  std::string name_;               // its name
  std::filesystem::path staging_;  // parent_/.name_.tmp-PID, once created
  bool existed_ = false;
  bool committed_ = false;
};

// Whether `entry_name` is the name of a staging folder of the report folder `name`
// (".NAME.tmp-PID" or ".NAME.tmp-PID-SUFFIX"); its PID in *pid.
bool is_staging_name(const std::string& entry_name, const std::string& name, long* pid);

}  // namespace demcal::report::detail
