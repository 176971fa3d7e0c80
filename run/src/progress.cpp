#include "demcal/run/progress.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <sstream>

namespace demcal::run {

std::string hms(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) {
    return "--:--:--";
  }
  const long long s = std::llround(seconds);
  char buf[32];
  std::snprintf(buf, sizeof buf, "%lld:%02lld:%02lld", s / 3600, (s / 60) % 60, s % 60);
  return buf;
}

void Printer::line(const std::string& s) {
  if (quiet_) {
    return;
  }
  always(s);
}

void Printer::always(const std::string& s) {
  std::lock_guard<std::mutex> lock(mu_);
  std::cout << s << std::endl;
}

void Printer::warn(const std::string& s) {
  std::lock_guard<std::mutex> lock(mu_);
  std::cerr << "demcal: warning: " << s << std::endl;
}

RunEnd run_end(const std::vector<TestState>& states, bool stop_requested) {
  if (stop_requested || std::count(states.begin(), states.end(), TestState::kStopped) > 0) {
    return RunEnd::kInterrupted;
  }
  if (std::any_of(states.begin(), states.end(),
                  [](TestState s) { return s != TestState::kDone; })) {
    return RunEnd::kIncomplete;
  }
  return RunEnd::kComplete;
}

namespace {

const char* state_word(TestState s, const Outcome& o) {
  switch (s) {
    case TestState::kDone:
      return o.wall > 0 ? "done" : "kept";
    case TestState::kFailed:
      return "FAILED";
    case TestState::kStopped:
      return "stopped";
    case TestState::kPending:
    case TestState::kRunning:
      break;
  }
  return "not run";
}

}  // namespace

std::string summary_text(const std::vector<ScheduledTest>& tests,
                         const std::vector<TestState>& states, const std::vector<Outcome>& outcomes,
                         double wall, const std::string& output) {
  std::ostringstream os;
  os << "\nsummary (" << hms(wall) << " wall):\n";
  for (std::size_t i = 0; i < tests.size(); ++i) {
    char buf[200];
    std::snprintf(buf, sizeof buf, "  %-14s %-8s %10lld steps  %s  %zu warning(s)\n",
                  tests[i].name.c_str(), state_word(states[i], outcomes[i]),
                  static_cast<long long>(outcomes[i].steps), hms(outcomes[i].wall).c_str(),
                  outcomes[i].warnings.size());
    os << buf;
  }
  os << "records: " << output;
  return os.str();
}

EndReport end_report(RunEnd end, const std::vector<TestState>& states,
                     const std::vector<Outcome>& outcomes, const std::string& output,
                     const std::string& resume_hint, int interrupted_code) {
  std::size_t n_warn = 0;
  for (const Outcome& o : outcomes) {
    n_warn += o.warnings.size();
  }
  const auto n_bad = std::count_if(states.begin(), states.end(),
                                   [](TestState s) { return s != TestState::kDone; });
  std::ostringstream os;
  EndReport r;
  if (end == RunEnd::kInterrupted) {
    os << "demcal: interrupted; every finished test and a checkpoint of each running test are in "
       << output << ". Resume with:\n  " << resume_hint << "\n";
    r.code = interrupted_code;
  } else if (end == RunEnd::kIncomplete) {
    os << "demcal: " << n_bad << " test(s) did not complete; fix the cause and rerun with "
       << "--resume to keep the finished tests\n";
    r.code = 1;
  } else if (n_warn > 0) {
    os << "demcal: " << n_warn << " warning(s); see above and the records\n";
  }
  r.message = os.str();
  return r;
}

}  // namespace demcal::run
