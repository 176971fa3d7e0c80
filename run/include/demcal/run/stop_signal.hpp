#pragma once
// The process-wide request to stop a run: set by SIGINT and SIGTERM while a SignalScope is alive,
// by rank 0's "halt" message on the other MPI ranks, and by the testing aid that stops after N
// checkpoints. Running tests poll it (TestObserver::should_stop) and checkpoint at their next
// sample; the scheduler then starts no more tests.
namespace demcal::run {

[[nodiscard]] bool stop_requested();
void request_stop();
void clear_stop();

// Installs the SIGINT and SIGTERM handlers that request a stop; restores the previous handlers
// on destruction.
class SignalScope {
 public:
  SignalScope();
  ~SignalScope();
  SignalScope(const SignalScope&) = delete;
  SignalScope& operator=(const SignalScope&) = delete;

 private:
  void (*old_int_)(int);
  void (*old_term_)(int);
};

}  // namespace demcal::run
