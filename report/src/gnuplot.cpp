#include "gnuplot.hpp"

#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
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

  int out_pipe[2];
  int err_pipe[2];  // carries errno of a failed chdir/exec; closed on exec
  if (::pipe(out_pipe) != 0) {
    throw ReportError("cannot start " + what + ": pipe failed");
  }
  if (::pipe2(err_pipe, O_CLOEXEC) != 0) {
    ::close(out_pipe[0]);
    ::close(out_pipe[1]);
    throw ReportError("cannot start " + what + ": pipe failed");
  }
  const pid_t pid = ::fork();
  if (pid < 0) {
    for (int fd : {out_pipe[0], out_pipe[1], err_pipe[0], err_pipe[1]}) {
      ::close(fd);
    }
    throw ReportError("cannot start " + what + ": fork failed: " + std::strerror(errno));
  }
  if (pid == 0) {
    ::close(out_pipe[0]);
    ::close(err_pipe[0]);
    const int devnull = ::open("/dev/null", O_RDONLY);
    if (devnull >= 0) {
      ::dup2(devnull, 0);
    }
    ::dup2(out_pipe[1], 1);
    ::dup2(out_pipe[1], 2);
    int code = 0;
    if (::chdir(dir.c_str()) != 0) {
      code = errno;
    } else {
      ::execv(argv[0], argv.data());
      code = errno;
    }
    [[maybe_unused]] const ssize_t n = ::write(err_pipe[1], &code, sizeof code);
    ::_exit(127);
  }
  ::close(out_pipe[1]);
  ::close(err_pipe[1]);
  ProcessResult result;
  char buf[4096];
  while (true) {
    const ssize_t n = ::read(out_pipe[0], buf, sizeof buf);
    if (n > 0) {
      result.output.append(buf, static_cast<std::size_t>(n));
    } else if (n < 0 && errno == EINTR) {
      continue;
    } else {
      break;
    }
  }
  ::close(out_pipe[0]);
  int child_errno = 0;
  ssize_t got = 0;
  do {
    got = ::read(err_pipe[0], &child_errno, sizeof child_errno);
  } while (got < 0 && errno == EINTR);
  ::close(err_pipe[0]);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) {
      break;
    }
  }
  if (got == static_cast<ssize_t>(sizeof child_errno)) {
    throw ReportError("cannot run " + what + " (" + exe + ") in " + dir + ": " +
                      std::strerror(child_errno));
  }
  if (WIFEXITED(status)) {
    result.exit_code = WEXITSTATUS(status);
  } else if (WIFSIGNALED(status)) {
    result.exit_code = 128 + WTERMSIG(status);
  }
  return result;
}

Gnuplot probe_gnuplot(const std::string& name_or_path, const fs::path& workdir, bool need_png,
                      bool need_svg) {
  Gnuplot gp;
  if (name_or_path.empty()) {
    throw ReportError("no gnuplot executable given");
  }
  if (name_or_path.find('/') != std::string::npos) {
    if (!is_executable_file(name_or_path)) {
      throw ReportError("gnuplot not found: " + name_or_path +
                        " is not an executable file (install gnuplot, e.g. the Debian package "
                        "gnuplot-nox, or point --gnuplot at it)");
    }
    gp.path = name_or_path;
  } else {
    gp.path = find_on_path(name_or_path);
    if (gp.path.empty()) {
      throw ReportError("gnuplot not found: no executable '" + name_or_path +
                        "' on PATH (install gnuplot, e.g. the Debian package gnuplot-nox, or "
                        "point --gnuplot at it)");
    }
  }
  // Absolute: scripts run with the report folder as the working directory.
  std::error_code ec;
  const fs::path absolute = fs::absolute(gp.path, ec);
  if (!ec) {
    gp.path = absolute.lexically_normal().string();
  }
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
