#include "output_dir.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <string_view>
#include <system_error>

#include "demcal/report/report.hpp"

#ifndef RENAME_NOREPLACE
#define RENAME_NOREPLACE (1 << 0)
#endif
#ifndef RENAME_EXCHANGE
#define RENAME_EXCHANGE (1 << 1)
#endif

namespace demcal::report::detail {

namespace {

namespace fs = std::filesystem;

// Prefix of the temporaries of earlier versions, which wrote each file to ".tmp.NAME" inside the
// output folder and left them behind when killed.
constexpr std::string_view kLegacyTmpPrefix = ".tmp.";

// renameat2(2) relative to the current directory; -1 with errno ENOSYS where there is none.
int rename_at2(const fs::path& from, const fs::path& to, unsigned flags) {
#if defined(__linux__) && defined(__GLIBC__) && \
    (__GLIBC__ > 2 || (__GLIBC__ == 2 && __GLIBC_MINOR__ >= 28))
  return ::renameat2(AT_FDCWD, from.c_str(), AT_FDCWD, to.c_str(), flags);
#elif defined(__linux__) && defined(SYS_renameat2)
  return static_cast<int>(
      ::syscall(SYS_renameat2, AT_FDCWD, from.c_str(), AT_FDCWD, to.c_str(), flags));
#else
  (void)from;
  (void)to;
  (void)flags;
  errno = ENOSYS;
  return -1;
#endif
}

// Whether the kernel or the file system lacks a renameat2 flag.
bool unsupported(int err) {
  return err == EINVAL || err == ENOSYS || err == ENOTSUP;
}

// Whether canonical path `p` is `dir` or inside it (both canonical).
bool inside(const fs::path& p, const fs::path& dir) {
  auto q = p.begin();
  for (const auto& part : dir) {
    if (q == p.end() || *q != part) {
      return false;
    }
    ++q;
  }
  return true;
}

}  // namespace

bool is_staging_name(const std::string& entry_name, const std::string& name, long* pid) {
  const std::string prefix = "." + name + ".tmp-";
  if (entry_name.size() <= prefix.size() || entry_name.compare(0, prefix.size(), prefix) != 0) {
    return false;
  }
  std::size_t i = prefix.size();
  long value = 0;
  while (i < entry_name.size() && entry_name[i] >= '0' && entry_name[i] <= '9') {
    if (value > 100'000'000) {
      return false;
    }
    value = value * 10 + (entry_name[i] - '0');
    ++i;
  }
  if (i == prefix.size() || (i < entry_name.size() && entry_name[i] != '-')) {
    return false;
  }
  *pid = value;
  return true;
}

StagedFolder::StagedFolder(const std::string& output_dir) {
  std::string path = output_dir;
  while (path.size() > 1 && path.back() == '/') {
    path.pop_back();
  }
  const fs::path given(path);
  const std::string name = given.filename().string();
  if (name.empty() || name == "." || name == ".." || path == "/") {
    throw ReportError("cannot write the report into '" + output_dir +
                      "': the report is built beside its folder and swapped in whole, so the "
                      "folder must be given by its own name (e.g. 'report/', not '.' or '..')");
  }
  target_ = given;
  std::error_code ec;
  const fs::file_status link = fs::symlink_status(given, ec);
  if (fs::is_symlink(link)) {
    // Replace the folder the link names, and keep the link.
    target_ = fs::canonical(given, ec);
    if (ec) {
      throw ReportError("cannot write the report into '" + output_dir +
                        "': it is a symbolic link to a folder that does not exist (" +
                        ec.message() + ")");
    }
    if (target_.filename().empty() || target_ == target_.root_path()) {
      throw ReportError("cannot write the report into '" + output_dir +
                        "': it is a symbolic link to '" + target_.string() +
                        "', which cannot be replaced");
    }
  }
  const fs::file_status st = fs::symlink_status(target_, ec);
  existed_ = fs::exists(st);
  if (existed_ && !fs::is_directory(st)) {
    throw ReportError("cannot write the report into '" + output_dir +
                      "': it exists and is not a folder");
  }
  name_ = target_.filename().string();
  parent_ = target_.parent_path();
  if (parent_.empty()) {
    parent_ = ".";
  }
  if (existed_) {
    struct stat self {};
    struct stat up {};
    if (::stat(target_.c_str(), &self) == 0 && ::stat(parent_.c_str(), &up) == 0 &&
        self.st_dev != up.st_dev) {
      throw ReportError("cannot write the report into '" + output_dir +
                        "': it is a mount point, which cannot be swapped for a new folder; give "
                        "a folder inside it");
    }
    std::error_code here_ec;
    const fs::path here = fs::current_path(here_ec);  // the kernel's path, links resolved
    const fs::path whole = fs::canonical(target_, ec);
    if (!ec && !here_ec && inside(here, whole)) {
      throw ReportError("cannot write the report into '" + output_dir +
                        "': it holds the current directory, which would be removed with the old "
                        "report; run from outside it or give another folder");
    }
  }
}

StagedFolder::~StagedFolder() {
  if (committed_ || staging_.empty()) {
    return;
  }
  std::error_code ec;
  fs::remove_all(staging_, ec);
}

void StagedFolder::begin() {
  std::error_code ec;
  fs::create_directories(parent_, ec);
  if (ec) {
    throw ReportError("cannot create the folder " + parent_.string() +
                      " for the report: " + ec.message());
  }
  // Staging folders of runs that were killed (their process is gone); a live one is left alone.
  for (fs::directory_iterator it(parent_, ec), end; !ec && it != end; it.increment(ec)) {
    long pid = 0;
    if (!is_staging_name(it->path().filename().string(), name_, &pid)) {
      continue;
    }
    if (pid == static_cast<long>(::getpid())) {
      continue;
    }
    if (pid > 0 && ::kill(static_cast<pid_t>(pid), 0) != 0 && errno == ESRCH) {
      std::error_code ignored;
      fs::remove_all(it->path(), ignored);
    }
  }
  // Temporaries that older versions wrote inside the folder itself.
  if (existed_) {
    std::error_code dir_ec;
    for (fs::directory_iterator it(target_, dir_ec), end; !dir_ec && it != end;
         it.increment(dir_ec)) {
      std::error_code ignored;
      if (it->path().filename().string().starts_with(kLegacyTmpPrefix) &&
          fs::is_regular_file(it->symlink_status(ignored))) {
        fs::remove(it->path(), ignored);
      }
    }
  }
  const std::string base = "." + name_ + ".tmp-" + std::to_string(::getpid());
  for (int n = 0; n < 100 && staging_.empty(); ++n) {
    const fs::path candidate = parent_ / (n == 0 ? base : base + "-" + std::to_string(n));
    if (::mkdir(candidate.c_str(), 0777) == 0) {
      staging_ = candidate;
    } else if (errno != EEXIST) {
      throw ReportError("cannot create the folder " + candidate.string() +
                        " to build the report in: " + std::strerror(errno));
    }
  }
  if (staging_.empty()) {
    throw ReportError("cannot create a folder to build the report in beside " + target_.string() +
                      ": " + parent_.string() + "/" + base + "-* all exist");
  }
  if (existed_) {
    // The new folder gets the permissions of the one it replaces.
    const fs::file_status old = fs::status(target_, ec);
    if (!ec) {
      fs::permissions(staging_, old.permissions(), ec);
    }
  }
}

std::string StagedFolder::commit() {
  auto fail = [this](int err) {
    return ReportError("cannot put the new report in place of " + target_.string() + ": " +
                       std::strerror(err));
  };
  std::error_code ec;
  if (!fs::exists(fs::symlink_status(target_, ec))) {
    if (rename_at2(staging_, target_, RENAME_NOREPLACE) == 0) {
      committed_ = true;
      return "";
    }
    int err = errno;
    if (unsupported(err)) {
      if (::rename(staging_.c_str(), target_.c_str()) == 0) {
        committed_ = true;
        return "";
      }
      err = errno;
    }
    // Created meanwhile: exchange it like any existing folder.
    if (err != EEXIST && err != ENOTEMPTY) {
      throw fail(err);
    }
  }
  fs::path old = staging_;  // after the exchange, the previous report is there
  if (rename_at2(staging_, target_, RENAME_EXCHANGE) != 0) {
    const int err = errno;
    if (!unsupported(err)) {
      throw fail(err);
    }
    // No atomic exchange on this file system: move the old folder aside, then the new one in.
    old = staging_.string() + "-old";
    if (::rename(target_.c_str(), old.c_str()) != 0) {
      throw fail(errno);
    }
    if (::rename(staging_.c_str(), target_.c_str()) != 0) {
      const int err2 = errno;
      ::rename(old.c_str(), target_.c_str());
      throw fail(err2);
    }
  }
  committed_ = true;
  fs::remove_all(old, ec);
  if (ec) {
    return "the previous report could not be removed from " + old.string() + ": " + ec.message();
  }
  return "";
}

}  // namespace demcal::report::detail
