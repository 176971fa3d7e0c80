#include "gnuplot.hpp"

#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <optional>
#include <sstream>
#include <string_view>

#include "demcal/report/report.hpp"

namespace demcal::report::detail {

namespace {

namespace fs = std::filesystem;

bool is_executable_file(const fs::path& p) {
  std::error_code ec;
  return fs::is_regular_file(p, ec) && ::access(p.c_str(), X_OK) == 0;
}

// PATH lookup of a bare name; "" when not found.
std::string find_on_path(const std::string& name) {
  const char* path = std::getenv("PATH");
  std::string_view rest = path ? path : "/usr/local/bin:/usr/bin:/bin";
  while (true) {
    const std::size_t colon = rest.find(':');
    std::string_view dir = rest.substr(0, colon);
    if (dir.empty()) {
      dir = ".";
    }
    const fs::path candidate = fs::path(dir) / name;
    if (is_executable_file(candidate)) {
      return candidate.string();
    }
    if (colon == std::string_view::npos) {
      break;
    }
    rest.remove_prefix(colon + 1);
  }
  return {};
}

// The two pipes of a child: out carries its stdout and stderr; err (close-on-exec) carries the
// errno of a failed chdir or exec, and is closed empty by a successful exec.
struct ChildPipes {
  int out[2] = {-1, -1};
  int err[2] = {-1, -1};
};

// Opens both pipes; throws ReportError naming `what` (nothing left open) when it cannot.
ChildPipes open_child_pipes(const std::string& what) {
  ChildPipes p;
  if (::pipe(p.out) != 0) {
    throw ReportError("cannot start " + what + ": pipe failed");
  }
  if (::pipe2(p.err, O_CLOEXEC) != 0) {
    ::close(p.out[0]);
    ::close(p.out[1]);
    throw ReportError("cannot start " + what + ": pipe failed");
  }
  return p;
}

// The child's side after fork(): stdin from /dev/null, stdout and stderr into the out pipe, then
// chdir(dir) and execv(argv); on failure the errno goes to the err pipe and the child exits 127.
// Only async-signal-safe calls: everything it uses was prepared before fork().
[[noreturn]] void exec_child(const ChildPipes& p, const char* dir, char* const* argv) {
  ::close(p.out[0]);
  ::close(p.err[0]);
  const int devnull = ::open("/dev/null", O_RDONLY);
  if (devnull >= 0) {
    ::dup2(devnull, 0);
  }
  ::dup2(p.out[1], 1);
  ::dup2(p.out[1], 2);
  int code = 0;
  if (::chdir(dir) != 0) {
    code = errno;
  } else {
    ::execv(argv[0], argv);
    code = errno;
  }
  [[maybe_unused]] const ssize_t n = ::write(p.err[1], &code, sizeof code);
  ::_exit(127);
}

// Everything readable from fd up to end of file (a read interrupted by a signal is retried).
std::string read_to_end(int fd) {
  std::string text;
  char buf[4096];
  while (true) {
    const ssize_t n = ::read(fd, buf, sizeof buf);
    if (n > 0) {
      text.append(buf, static_cast<std::size_t>(n));
    } else if (n < 0 && errno == EINTR) {
      continue;
    } else {
      break;
    }
  }
  return text;
}

// The errno the child sent through the err pipe; nothing when the pipe closed empty (exec worked).
std::optional<int> read_child_errno(int fd) {
  int child_errno = 0;
  ssize_t got = 0;
  do {
    got = ::read(fd, &child_errno, sizeof child_errno);
  } while (got < 0 && errno == EINTR);
  if (got != static_cast<ssize_t>(sizeof child_errno)) {
    return std::nullopt;
  }
  return child_errno;
}

// Waits for pid; its exit status, 128 + the signal number when a signal killed it, else -1.
int wait_exit_code(pid_t pid) {
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) {
      break;
    }
  }
  if (WIFEXITED(status)) {
    return WEXITSTATUS(status);
  }
  if (WIFSIGNALED(status)) {
    return 128 + WTERMSIG(status);
  }
  return -1;
}

// The absolute path of gnuplot: `name_or_path` as is when it has a '/', else looked up on PATH
// (absolute because scripts run with the report folder as the working directory). Throws
// ReportError when it names no executable file.
std::string resolve_gnuplot(const std::string& name_or_path) {
  std::string path;
  if (name_or_path.empty()) {
    throw ReportError("no gnuplot executable given");
  }
  if (name_or_path.find('/') != std::string::npos) {
    if (!is_executable_file(name_or_path)) {
      throw ReportError("gnuplot not found: " + name_or_path +
                        " is not an executable file (install gnuplot, e.g. the Debian package "
                        "gnuplot-nox, or point --gnuplot at it)");
    }
    path = name_or_path;
  } else {
    path = find_on_path(name_or_path);
    if (path.empty()) {
      throw ReportError("gnuplot not found: no executable '" + name_or_path +
                        "' on PATH (install gnuplot, e.g. the Debian package gnuplot-nox, or "
                        "point --gnuplot at it)");
    }
  }
  std::error_code ec;
  const fs::path absolute = fs::absolute(path, ec);
  if (!ec) {
    path = absolute.lexically_normal().string();
  }
  return path;
}

}  // namespace

std::string output_tail(const std::string& text, std::size_t max_chars) {
  std::string t = text;
  while (!t.empty() && (t.back() == '\n' || t.back() == ' ')) {
    t.pop_back();
  }
  if (t.size() > max_chars) {
    t = "..." + t.substr(t.size() - max_chars);
  }
  return t;
}

ProcessResult run_process(const std::string& exe, const std::vector<std::string>& args,
                          const fs::path& cwd, const std::string& what) {
  // Everything the child needs is prepared before fork(): after it, only async-signal-safe calls.
  std::vector<std::string> storage;
  storage.push_back(exe);
  storage.insert(storage.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& s : storage) {
    argv.push_back(s.data());
  }
  argv.push_back(nullptr);
  const std::string dir = cwd.string();

  const ChildPipes pipes = open_child_pipes(what);
  const pid_t pid = ::fork();
  if (pid < 0) {
    for (int fd : {pipes.out[0], pipes.out[1], pipes.err[0], pipes.err[1]}) {
      ::close(fd);
    }
    throw ReportError("cannot start " + what + ": fork failed: " + std::strerror(errno));
  }
  if (pid == 0) {
    exec_child(pipes, dir.c_str(), argv.data());
  }
  ::close(pipes.out[1]);
  ::close(pipes.err[1]);
  ProcessResult result;
  result.output = read_to_end(pipes.out[0]);
  ::close(pipes.out[0]);
  const std::optional<int> child_errno = read_child_errno(pipes.err[0]);
  ::close(pipes.err[0]);
  result.exit_code = wait_exit_code(pid);
  if (child_errno) {
    throw ReportError("cannot run " + what + " (" + exe + ") in " + dir + ": " +
                      std::strerror(*child_errno));
  }
  return result;
}

Gnuplot probe_gnuplot(const std::string& name_or_path, const fs::path& workdir, bool need_png,
                      bool need_svg) {
  Gnuplot gp;
  gp.path = resolve_gnuplot(name_or_path);
  // One probe: the version, and which of the terminals exist.
  const std::string probe =
      "print sprintf('%g patchlevel %s', GPVAL_VERSION, GPVAL_PATCHLEVEL); "
      "print (strstrt(' '.GPVAL_TERMINALS.' ', ' pngcairo ') > 0 ? 'pngcairo' : 'no-pngcairo'); "
      "print (strstrt(' '.GPVAL_TERMINALS.' ', ' png ') > 0 ? 'png' : 'no-png'); "
      "print (strstrt(' '.GPVAL_TERMINALS.' ', ' svg ') > 0 ? 'svg' : 'no-svg')";
  const ProcessResult r = run_process(gp.path, {"-e", probe}, workdir, "gnuplot");
  if (r.exit_code != 0) {
    throw ReportError("gnuplot (" + gp.path + ") does not run: exit status " +
                      std::to_string(r.exit_code) + ": " + output_tail(r.output, 600));
  }
  std::istringstream lines(r.output);
  std::string version, cairo, png, svg;
  std::getline(lines, version);
  std::getline(lines, cairo);
  std::getline(lines, png);
  std::getline(lines, svg);
  gp.version = version;
  if (cairo == "pngcairo") {
    gp.png_terminal = "pngcairo";
  } else if (png == "png") {
    gp.png_terminal = "png";
  }
  gp.has_svg = svg == "svg";
  if (need_png && gp.png_terminal.empty()) {
    throw ReportError("gnuplot (" + gp.path +
                      ") has neither the pngcairo nor the png terminal; install a gnuplot "
                      "with them (Debian: gnuplot-nox) or turn PNG output off");
  }
  if (need_svg && !gp.has_svg) {
    throw ReportError("gnuplot (" + gp.path +
                      ") has no svg terminal; install a gnuplot with it (Debian: gnuplot-nox) "
                      "or turn SVG output off");
  }
  return gp;
}

std::string run_gnuplot_script(const Gnuplot& gp, const fs::path& dir, const std::string& script,
                               const std::string& settings, const std::string& shown_as) {
  const ProcessResult r =
      run_process(gp.path, {"-e", settings, script}, dir, "gnuplot on " + shown_as);
  if (r.exit_code != 0) {
    throw ReportError("gnuplot failed on " + shown_as + " (exit status " +
                      std::to_string(r.exit_code) + "): " + output_tail(r.output, 1500));
  }
  return r.output;
}

}  // namespace demcal::report::detail
