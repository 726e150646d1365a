// Progress on stderr for long stages, and Ctrl-C handling: what the user sees while a run works.
#pragma once

#include <atomic>
#include <chrono>
#include <mutex>
#include <ostream>
#include <string>
#include <string_view>

#include <nlgeo/geometry/errors.hpp>
#include <nlgeo/geometry/progress.hpp>

namespace nlgeo::app {

/// How progress is shown: a live bar (terminal), sparse plain lines (log files, CI), or nothing.
enum class ProgressMode { live, plain, quiet };

/// live when stderr is a terminal, plain otherwise; quiet when asked.
ProgressMode progress_mode(bool quiet);

/// Stops a run on SIGINT/SIGTERM (InterruptGuard::check naming the event): the default poll.
void interrupt_on_signal(const ProgressEvent& where);

/// Stage lines and a throttled progress bar with rate and time left, and the run's interruption
/// poll: what the libraries' ProgressFn reports becomes a bar (`hook`), and `check` stops the run
/// between stages.
///
/// live: one line redrawn in place at most 10 times a second; plain: for stages that last more
/// than 2 s, a line at every 10% (or every 30 s); quiet: nothing at all.
class Progress {
 public:
  /// `interrupt` is called at every report and check and throws to stop the run.
  Progress(ProgressMode mode, std::ostream& out, ProgressFn interrupt = interrupt_on_signal);
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;
  /// The libraries' progress hook drawing on this bar: safe from worker threads (the interruption
  /// poll runs on every call; drawing is serialised with a try-lock so a busy bar never blocks a
  /// worker); a new event stage restarts the time-left estimate.
  ProgressFn hook();
  /// Between stages: stops the run (the interruption poll throws) if it was asked to stop.
  void check(std::string_view where) const { interrupt_(ProgressEvent{where}); }
  /// A stage starts ("signed distance"): printed at once in live and plain modes.
  void begin(const std::string& stage);
  /// The running stage made progress: `fraction` of it is done (in [0, 1]; negative: unknown,
  /// shown without a bar or time left), `status` says where it is ("step 120 of 1000, t = 0.24").
  /// The time left is extrapolated from the fraction and the time spent; with `count` ≥ 0 units
  /// done so far (`unit`: "steps", "iterations"), the rate is shown too.
  void update(double fraction, const std::string& status, double count = -1.0, const std::string& unit = {});
  /// A new part of the running stage starts (its fractions restart at 0): the time left is then
  /// extrapolated from this part alone. Prints nothing.
  void restart();
  /// Whether update(fraction, ...) would draw now: lets a caller called every step skip building
  /// its status text (a clock read and a comparison).
  bool due(double fraction) const;
  /// The stage finished, with a one-line summary and the time since begin(), all its parts.
  void end(const std::string& summary);
  /// A line that is not progress (echo, warnings); clears a live bar first.
  void line(const std::string& text);
  ProgressMode mode() const { return mode_; }

 private:
  void clear_bar();
  void report(const ProgressEvent& event);
  ProgressMode mode_;
  std::ostream& out_;
  ProgressFn interrupt_;
  std::mutex draw_;
  std::string part_;
  std::string stage_;
  /// When begin() started the stage (end() reports the time since), and when its current part
  /// started (rates and the time left are extrapolated from it).
  std::chrono::steady_clock::time_point begun_{}, stage_start_{}, last_draw_{};
  double last_fraction_ = -1.0;
  bool bar_shown_ = false;
};

/// The run was interrupted by a signal (SIGINT or SIGTERM). apps/ exit with 128 + the signal's
/// number, as a shell reports a process the signal killed: 130 for Ctrl-C, 143 for SIGTERM.
class Interrupted : public Error {
 public:
  Interrupted(const std::string& what, int signal) : Error(what), signal_(signal) {}
  int signal() const { return signal_; }

 private:
  int signal_;
};

/// While alive, SIGINT and SIGTERM set a flag instead of killing the process (a second signal
/// kills it as usual); `check` throws Interrupted once the flag is set. One at a time.
class InterruptGuard {
 public:
  InterruptGuard();
  ~InterruptGuard();
  InterruptGuard(const InterruptGuard&) = delete;
  InterruptGuard& operator=(const InterruptGuard&) = delete;
  /// @throw Interrupted naming `where` when a signal arrived.
  static void check(const std::string& where);
  static bool requested();
};

}  // namespace nlgeo::app
