// The summary and the end of a run: durations, the state words, how the run ended and the exit
// code with its message.
#include <gtest/gtest.h>

#include <cmath>

#include "demcal/run/progress.hpp"

namespace demcal::run {
namespace {

TEST(Hms, RoundsToSecondsAndMarksUnknownDurations) {
  EXPECT_EQ(hms(0.0), "0:00:00");
  EXPECT_EQ(hms(59.5), "0:01:00");
  EXPECT_EQ(hms(3661.4), "1:01:01");
  EXPECT_EQ(hms(100.0 * 3600.0), "100:00:00");
  EXPECT_EQ(hms(-1.0), "--:--:--");
  EXPECT_EQ(hms(std::nan("")), "--:--:--");
}

using S = TestState;

TEST(RunEnd, InterruptedBeatsIncompleteBeatsComplete) {
  EXPECT_EQ(run_end({S::kDone, S::kDone}, false), RunEnd::kComplete);
  EXPECT_EQ(run_end({S::kDone, S::kFailed}, false), RunEnd::kIncomplete);
  EXPECT_EQ(run_end({S::kDone, S::kPending}, false), RunEnd::kIncomplete);
  EXPECT_EQ(run_end({S::kFailed, S::kStopped}, false), RunEnd::kInterrupted);
  EXPECT_EQ(run_end({S::kDone, S::kDone}, true), RunEnd::kInterrupted);
}

TEST(Summary, OneLinePerTestWithItsStateWord) {
  const std::vector<ScheduledTest> tests{
      {"ran", ""}, {"kept", ""}, {"bad", ""}, {"stop", ""}, {"never", ""}};
  std::vector<Outcome> outcomes(5);
  outcomes[0].wall = 61.0;
  outcomes[0].steps = 1234;
  outcomes[0].warnings = {"w"};
  const std::string text =
      summary_text(tests, {S::kDone, S::kDone, S::kFailed, S::kStopped, S::kPending}, outcomes,
                   3600.0, "out.h5");
  EXPECT_NE(text.find("summary (1:00:00 wall):"), std::string::npos) << text;
  EXPECT_NE(text.find("ran            done           1234 steps  0:01:01  1 warning(s)"),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("kept           kept"), std::string::npos) << text;
  EXPECT_NE(text.find("bad            FAILED"), std::string::npos) << text;
  EXPECT_NE(text.find("stop           stopped"), std::string::npos) << text;
  EXPECT_NE(text.find("never          not run"), std::string::npos) << text;
  EXPECT_EQ(text.substr(text.size() - 15), "records: out.h5");
}

TEST(EndReport, ExitCodesAndMessages) {
  std::vector<Outcome> outcomes(2);
  const EndReport clean = end_report(RunEnd::kComplete, {S::kDone, S::kDone}, outcomes, "o.h5",
                                     "demcal simulate -o o.h5 --resume", 3);
  EXPECT_EQ(clean.code, 0);
  EXPECT_TRUE(clean.message.empty());
  outcomes[1].warnings = {"a", "b"};
  const EndReport warned =
      end_report(RunEnd::kComplete, {S::kDone, S::kDone}, outcomes, "o.h5", "hint", 3);
  EXPECT_EQ(warned.code, 0);
  EXPECT_EQ(warned.message, "demcal: 2 warning(s); see above and the records\n");
  const EndReport bad =
      end_report(RunEnd::kIncomplete, {S::kFailed, S::kPending}, outcomes, "o.h5", "hint", 3);
  EXPECT_EQ(bad.code, 1);
  EXPECT_NE(bad.message.find("2 test(s) did not complete"), std::string::npos);
  const EndReport stopped = end_report(RunEnd::kInterrupted, {S::kStopped, S::kDone}, outcomes,
                                       "o.h5", "demcal simulate -o o.h5 --resume", 7);
  EXPECT_EQ(stopped.code, 7);
  EXPECT_NE(stopped.message.find("are in o.h5. Resume with:\n  demcal simulate -o o.h5 --resume"),
            std::string::npos)
      << stopped.message;
}

}  // namespace
}  // namespace demcal::run
