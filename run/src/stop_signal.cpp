#include "demcal/run/stop_signal.hpp"

#include <atomic>
#include <csignal>

namespace demcal::run {

namespace {

// Lock-free, so the signal handler may store to it.
std::atomic<bool> g_stop{false};
static_assert(std::atomic<bool>::is_always_lock_free);

extern "C" void on_signal(int) {
  g_stop.store(true);
}

}  // namespace

bool stop_requested() {
  return g_stop.load();
}
void request_stop() {
  g_stop.store(true);
}
void clear_stop() {
  g_stop.store(false);
}

SignalScope::SignalScope()
    : old_int_(std::signal(SIGINT, on_signal)), old_term_(std::signal(SIGTERM, on_signal)) {}

SignalScope::~SignalScope() {
  std::signal(SIGINT, old_int_);
  std::signal(SIGTERM, old_term_);
}

}  // namespace demcal::run
