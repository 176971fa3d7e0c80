#include "output_lock.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <string>

#include "demcal/run/config_error.hpp"

namespace demcal::cli {

namespace {

namespace fs = std::filesystem;

// ".<name>.lock" beside the output; a trailing '/' of a folder is ignored.
std::string lock_path_of(const std::string& output) {
  fs::path p(output);
  if (!p.has_filename()) {
    p = p.parent_path();
  }
  p = fs::absolute(p).lexically_normal();
  if (!p.has_filename()) {
    p = p.parent_path();
  }
  std::string name = p.filename().string();
  name.insert(0, 1, '.');  // not "." + name: GCC 12 warns falsely (-Wrestrict) on that
  name += ".lock";
  return (p.parent_path() / name).string();
}

std::string read_holder(int fd) {
  char buf[128] = {};
  const ssize_t n = ::pread(fd, buf, sizeof buf - 1, 0);
  std::string s(buf, n > 0 ? static_cast<std::size_t>(n) : 0);
  while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) {
    s.pop_back();
  }
  for (char& c : s) {
    if (c < 0x20 || c > 0x7e) {
      c = '?';
    }
  }
  return s.empty() ? "pid unknown" : s;
}

}  // namespace

OutputLock::OutputLock(const std::string& output) : path_(lock_path_of(output)) {
  // The file may be unlinked by its last holder between our open and our flock: then we hold a
  // lock on a name nobody sees, so we check that the locked file is still the one at the path.
  for (int attempt = 0; attempt < 100; ++attempt) {
    const int fd = ::open(path_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd < 0) {
      const int err = errno;
      throw run::ConfigError("cannot lock the output " + output + ": " + path_ + ": " +
                             std::strerror(err));
    }
    if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
      const int err = errno;
      const std::string holder = read_holder(fd);
      ::close(fd);
      if (err == EWOULDBLOCK) {
        throw run::ConfigError(output + " is being written by another demcal process (" + holder +
                               ", lock " + path_ +
                               "); wait for it to finish or choose another output");
      }
      throw run::ConfigError("cannot lock the output " + output + ": " + path_ + ": " +
                             std::strerror(err));
    }
    struct stat held {
    }, named{};
    if (::fstat(fd, &held) == 0 && ::stat(path_.c_str(), &named) == 0 &&
        held.st_ino == named.st_ino && held.st_dev == named.st_dev) {
      fd_ = fd;
      break;
    }
    ::close(fd);
  }
  if (fd_ < 0) {
    throw run::ConfigError("cannot lock the output " + output + ": " + path_ + " keeps changing");
  }
  // Holding the lock, no other demcal writes this output: a temporary file of the writers
  // (records, parameter files: OUTPUT.tmp) is left over from a killed run.
  std::error_code ignored;
  if (fs::is_regular_file(output + ".tmp", ignored) || fs::is_symlink(output + ".tmp", ignored)) {
    fs::remove(output + ".tmp", ignored);
  }
  char host[256] = {};
  ::gethostname(host, sizeof host - 1);
  const std::string who = "pid " + std::to_string(::getpid()) + " on " + host + "\n";
  if (::ftruncate(fd_, 0) == 0) {
    [[maybe_unused]] const ssize_t n = ::pwrite(fd_, who.data(), who.size(), 0);
  }
}

OutputLock::~OutputLock() {
  if (fd_ < 0) {
    return;
  }
  // Unlink while still holding the lock: a process that opened the old file sees the inode
  // change and retries on a new one.
  ::unlink(path_.c_str());
  ::close(fd_);
}

}  // namespace demcal::cli
