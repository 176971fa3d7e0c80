// The stop request: SIGINT and SIGTERM set it inside a SignalScope, the scope restores the
// handlers it replaced, and clear_stop() resets it.
#include <gtest/gtest.h>

#include <csignal>

#include "demcal/run/stop_signal.hpp"

namespace demcal::run {
namespace {

volatile std::sig_atomic_t g_own = 0;
extern "C" void own_handler(int) {
  g_own = 1;
}

TEST(StopSignal, SignalsRequestAStopInsideTheScopeOnly) {
  clear_stop();
  const auto before_int = std::signal(SIGINT, own_handler);
  const auto before_term = std::signal(SIGTERM, own_handler);
  {
    const SignalScope scope;
    EXPECT_FALSE(stop_requested());
    ASSERT_EQ(std::raise(SIGINT), 0);
    EXPECT_TRUE(stop_requested());
    clear_stop();
    ASSERT_EQ(std::raise(SIGTERM), 0);
    EXPECT_TRUE(stop_requested());
    EXPECT_EQ(g_own, 0);
  }
  clear_stop();
  ASSERT_EQ(std::raise(SIGINT), 0);  // our handler again
  EXPECT_EQ(g_own, 1);
  EXPECT_FALSE(stop_requested());
  std::signal(SIGINT, before_int);
  std::signal(SIGTERM, before_term);
}

TEST(StopSignal, RequestAndClear) {
  clear_stop();
  request_stop();
  EXPECT_TRUE(stop_requested());
  clear_stop();
  EXPECT_FALSE(stop_requested());
}

}  // namespace
}  // namespace demcal::run
