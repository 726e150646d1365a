#include "apps/common/terminal_progress.hpp"

#include <unistd.h>

#include <cmath>
#include <csignal>
#include <cstdio>
#include <iomanip>
#include <sstream>
#include <utility>

namespace nlgeo::app {
namespace {

using Clock = std::chrono::steady_clock;

volatile std::sig_atomic_t g_signal = 0;
struct sigaction g_old_int {
}, g_old_term{};

extern "C" void on_signal(int sig) {
  g_signal = sig;
  // A second Ctrl-C kills the process the usual way.
  std::signal(sig, SIG_DFL);
}

std::string duration_text(double seconds) {
  std::ostringstream s;
  if (!(seconds >= 0.0) || !std::isfinite(seconds)) return "?";
  if (seconds < 60.0)
    s << std::fixed << std::setprecision(seconds < 10.0 ? 1 : 0) << seconds << " s";
  else if (seconds < 3600.0)
    s << static_cast<int>(seconds / 60) << " min " << static_cast<int>(std::fmod(seconds, 60.0)) << " s";
  else
    s << std::fixed << std::setprecision(1) << seconds / 3600.0 << " h";
  return s.str();
}

}  // namespace

ProgressMode progress_mode(bool quiet) {
  if (quiet) return ProgressMode::quiet;
  return ::isatty(STDERR_FILENO) ? ProgressMode::live : ProgressMode::plain;
}

void interrupt_on_signal(const ProgressEvent& where) {
  if (InterruptGuard::requested()) InterruptGuard::check(describe(where));
}

Progress::Progress(ProgressMode mode, std::ostream& out, ProgressFn interrupt)
    : mode_(mode), out_(out), interrupt_(interrupt ? std::move(interrupt) : ProgressFn(interrupt_on_signal)) {}

ProgressFn Progress::hook() {
  return [this](const ProgressEvent& event) { report(event); };
}

void Progress::report(const ProgressEvent& event) {
  interrupt_(event);
  std::unique_lock<std::mutex> lock(draw_, std::try_to_lock);
  if (!lock.owns_lock()) return;
  if (event.stage != part_) {  // a new part of the stage: its own time left
    part_ = std::string(event.stage);
    restart();
  }
  if (due(event.fraction)) update(event.fraction, describe(event), static_cast<double>(event.done), std::string(event.unit));
}

void Progress::clear_bar() {
  if (bar_shown_) out_ << "\r\033[K" << std::flush;
  bar_shown_ = false;
}

void Progress::begin(const std::string& stage) {
  stage_ = stage;
  part_.clear();
  begun_ = stage_start_ = Clock::now();
  last_draw_ = stage_start_;
  last_fraction_ = 0.0;
  if (mode_ == ProgressMode::quiet) return;
  clear_bar();
  if (mode_ == ProgressMode::live) {
    out_ << "  " << stage << " ..." << std::flush;
    bar_shown_ = true;
  } else {
    out_ << "  " << stage << " ...\n" << std::flush;
  }
}

void Progress::restart() {
  stage_start_ = Clock::now();
  last_fraction_ = 0.0;
}

bool Progress::due(double fraction) const {
  if (mode_ == ProgressMode::quiet) return false;
  const auto now = Clock::now();
  if (mode_ == ProgressMode::live) return std::chrono::duration<double>(now - last_draw_).count() >= 0.1;
  if (std::chrono::duration<double>(now - stage_start_).count() < 2.0) return false;
  return (fraction >= 0.0 && std::floor(10.0 * std::min(1.0, fraction)) > std::floor(10.0 * last_fraction_)) ||
         std::chrono::duration<double>(now - last_draw_).count() >= 30.0;
}

void Progress::update(double fraction, const std::string& status, double count, const std::string& unit) {
  if (mode_ == ProgressMode::quiet) return;
  const auto now = Clock::now();
  const double elapsed = std::chrono::duration<double>(now - stage_start_).count();
  if (fraction >= 0.0) fraction = std::min(1.0, fraction);
  std::ostringstream text;
  text << "  " << stage_ << " ";
  if (fraction >= 0.0) {
    constexpr int width = 24;
    const int filled = static_cast<int>(fraction * width);
    text << '[' << std::string(static_cast<std::size_t>(filled), '#') << std::string(static_cast<std::size_t>(width - filled), '.') << "] "
         << std::setw(3) << static_cast<int>(100.0 * fraction) << "%, ";
  }
  text << status;
  if (count > 0.0 && elapsed > 0.0) text << ", " << std::setprecision(3) << count / elapsed << ' ' << unit << "/s";
  if (fraction > 0.0 && fraction < 1.0 && elapsed > 0.5) text << ", " << duration_text(elapsed * (1.0 - fraction) / fraction) << " left";
  if (!due(fraction)) return;
  if (mode_ == ProgressMode::live) {
    last_draw_ = now;
    out_ << "\r\033[K" << text.str() << std::flush;
    bar_shown_ = true;
  } else {
    // Plain (logs): quiet for short stages, then a line per 10% or per 30 s (see due()).
    last_draw_ = now;
    last_fraction_ = fraction;
    out_ << text.str() << '\n' << std::flush;
  }
}

void Progress::end(const std::string& summary) {
  if (mode_ == ProgressMode::quiet) return;
  const double elapsed = std::chrono::duration<double>(Clock::now() - begun_).count();
  clear_bar();
  out_ << "  " << stage_ << ": " << summary << (summary.empty() ? "" : ", ") << duration_text(elapsed) << '\n' << std::flush;
}

void Progress::line(const std::string& text) {
  if (mode_ == ProgressMode::quiet) return;
  clear_bar();
  out_ << text << '\n' << std::flush;
}

InterruptGuard::InterruptGuard() {
  g_signal = 0;
  struct sigaction action {};
  action.sa_handler = on_signal;
  sigemptyset(&action.sa_mask);
  action.sa_flags = 0;
  sigaction(SIGINT, &action, &g_old_int);
  sigaction(SIGTERM, &action, &g_old_term);
}

InterruptGuard::~InterruptGuard() {
  sigaction(SIGINT, &g_old_int, nullptr);
  sigaction(SIGTERM, &g_old_term, nullptr);
}

bool InterruptGuard::requested() { return g_signal != 0; }

void InterruptGuard::check(const std::string& where) {
  if (g_signal != 0)
    throw Interrupted(std::string("interrupted by ") + (g_signal == SIGTERM ? "SIGTERM" : "Ctrl-C (SIGINT)") + " during " + where +
                          "; no results were written",
                      static_cast<int>(g_signal));
}

}  // namespace nlgeo::app
