#pragma once
// The console output of `demcal simulate`: progress lines, warnings, and the summary with the
// way the run ended.
#include <mutex>
#include <string>
#include <vector>

#include "demcal/run/job.hpp"
#include "demcal/run/scheduler.hpp"

namespace demcal::run {

// "H:MM:SS" of a duration in seconds, rounded; "--:--:--" for a negative or non-finite one.
[[nodiscard]] std::string hms(double seconds);

// Whole lines on stdout and stderr from many threads, each line under one lock. line() is
// dropped when quiet; always() and warn() ("demcal: warning: ...") never are.
class Printer {
 public:
  explicit Printer(bool quiet) : quiet_(quiet) {}
  void line(const std::string& s);
  void always(const std::string& s);
  void warn(const std::string& s);

 private:
  bool quiet_;
  std::mutex mu_;
};

// How a run ended: every test complete; some test failed or did not run; interrupted (a stop
// was requested, or a test stopped by a signal on its own rank), resumable.
enum class RunEnd { kComplete, kIncomplete, kInterrupted };

[[nodiscard]] RunEnd run_end(const std::vector<TestState>& states, bool stop_requested);

// The summary: one line per test (state, steps, wall time, warnings) and the records path. A
// test completed in the run resumed is "kept"; a pending one "not run".
[[nodiscard]] std::string summary_text(const std::vector<ScheduledTest>& tests,
                                       const std::vector<TestState>& states,
                                       const std::vector<Outcome>& outcomes, double wall,
                                       const std::string& output);

// The stderr lines after the summary ("" for a complete run without warnings), and the exit
// code: 0 complete, 1 incomplete, `interrupted_code` interrupted.
struct EndReport {
  std::string message;
  int code = 0;
};
[[nodiscard]] EndReport end_report(RunEnd end, const std::vector<TestState>& states,
                                   const std::vector<Outcome>& outcomes, const std::string& output,
                                   const std::string& resume_hint, int interrupted_code);

}  // namespace demcal::run
