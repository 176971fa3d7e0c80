#pragma once
// One writer per output. Two runs writing the same records file, parameter file or report folder
// would interleave their renames, and the loser would fail late or overwrite the winner; so each
// command takes an exclusive lock on its output before it does any work.
#include <string>

namespace demcal::cli {

// Holds an advisory lock (flock) on the file ".<name>.lock" beside `output` for its lifetime; the
// file holds the holder's pid and host. Throws ConfigError naming the output and the holder's pid
// when another process holds it. A killed holder's lock is released by the kernel; its stale lock
// file is taken over, and so is its temporary output (`output` + ".tmp", which the records and
// parameter-file writers rename over the output when complete): it is removed. The lock file is
// removed when the lock is released.
class OutputLock {
 public:
  explicit OutputLock(const std::string& output);
  ~OutputLock();
  OutputLock(const OutputLock&) = delete;
  OutputLock& operator=(const OutputLock&) = delete;

  // The path of the lock file (for tests and messages).
  [[nodiscard]] const std::string& path() const { return path_; }

 private:
  std::string path_;
  int fd_ = -1;
};

}  // namespace demcal::cli
