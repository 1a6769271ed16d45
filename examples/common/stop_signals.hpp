// StopSignals: SIGINT and SIGTERM end an example's run at the next controller period instead of
// killing the process mid-write, so that its log holds whole rows, its plans and a _meta.json
// marked as interrupted; Interrupted carries that outcome to guarded_main's exit status.
#pragma once

#include <csignal>
#include <stdexcept>
#include <string>

namespace amppi::examples {

/// The run was stopped by a signal after its records were written; guarded_main exits with
/// 128 + the signal's number (130 for SIGINT, 143 for SIGTERM), as a shell reports a process
/// the signal ended.
class Interrupted : public std::runtime_error {
 public:
  Interrupted(int signal, const std::string& what) : std::runtime_error(what), signal_(signal) {}
  [[nodiscard]] int signal() const noexcept { return signal_; }
  [[nodiscard]] int exit_status() const noexcept { return 128 + signal_; }

 private:
  int signal_;
};

/// While one exists, SIGINT and SIGTERM set a flag (requested()) instead of ending the process;
/// a second signal ends it as the default action would, for a run that does not stop in time.
/// One at a time in a process (the flag is process-wide, as signals are); the previous actions
/// come back when it is destroyed.
class StopSignals {
 public:
  StopSignals() {
    received_ = 0;
    struct sigaction action {};
    action.sa_handler = &StopSignals::handle;
    sigemptyset(&action.sa_mask);
    // SA_RESETHAND: the second signal finds the default action back and ends the process.
    action.sa_flags = SA_RESETHAND | SA_RESTART;
    sigaction(SIGINT, &action, &previous_int_);
    sigaction(SIGTERM, &action, &previous_term_);
  }
  ~StopSignals() {
    sigaction(SIGINT, &previous_int_, nullptr);
    sigaction(SIGTERM, &previous_term_, nullptr);
  }
  StopSignals(const StopSignals&) = delete;
  StopSignals& operator=(const StopSignals&) = delete;

  /// Whether SIGINT or SIGTERM arrived; safe to poll from any thread.
  [[nodiscard]] static bool requested() noexcept { return received_ != 0; }
  /// The signal that arrived first, 0 when none.
  [[nodiscard]] static int signal() noexcept { return received_; }
  /// "SIGINT", "SIGTERM", or "" when none arrived.
  [[nodiscard]] static std::string name() {
    switch (received_) {
      case SIGINT: return "SIGINT";
      case SIGTERM: return "SIGTERM";
      default: return "";
    }
  }

 private:
  static void handle(int signal) noexcept {
    // Only a store to a sig_atomic_t is safe here; the run polls it once per period.
    if (received_ == 0) received_ = signal;
  }

  static inline volatile std::sig_atomic_t received_ = 0;
  struct sigaction previous_int_ {};
  struct sigaction previous_term_ {};
};

}  // namespace amppi::examples
