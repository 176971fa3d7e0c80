#pragma once
// Running gnuplot as a subprocess (fork/exec, no shell). Internal to report/.
#include <filesystem>
#include <string>
#include <vector>

namespace demcal::report::detail {

struct ProcessResult {
  int exit_code = -1;  // exit status, or 128 + signal number when killed by a signal
  std::string output;  // stdout and stderr together
};

// Runs `exe` (a path) with `args` in working directory `cwd`, stdin from /dev/null; waits for it.
// Throws ReportError when it cannot be started (the message names `what` and the path).
ProcessResult run_process(const std::string& exe, const std::vector<std::string>& args,
                          const std::filesystem::path& cwd, const std::string& what);

// The gnuplot to use: resolved path, version and PNG terminal.
struct Gnuplot {
  std::string path;          // absolute
  std::string version;       // e.g. "5.4 patchlevel 4"
  std::string png_terminal;  // "pngcairo" when available, else "png"
  bool has_svg = false;
};

// Finds gnuplot (a name is looked up on PATH, a path is used as is), checks that it runs, and
// which terminals it has. Throws ReportError with a clear message when it is missing or broken,
// or lacks a terminal needed for `need_png` / `need_svg`.
Gnuplot probe_gnuplot(const std::string& name_or_path, const std::filesystem::path& workdir,
                      bool need_png, bool need_svg);

// Runs `gnuplot -e SETTINGS SCRIPT` in `dir` and returns its output. Throws ReportError naming
// the script as `shown_as`, the exit status and gnuplot's output when it fails.
std::string run_gnuplot_script(const Gnuplot& gp, const std::filesystem::path& dir,
                               const std::string& script, const std::string& settings,
                               const std::string& shown_as);

// The end of a process's output for a message: trailing blanks dropped, at most `max_chars`.
std::string output_tail(const std::string& text, std::size_t max_chars);

}  // namespace demcal::report::detail
