#include "src/core/progress.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <exception>

#include <fmt/format.h>

namespace posetalk {
namespace {
bool g_quiet = false;
}

void ProgressBar::setQuiet(bool quiet) { g_quiet = quiet; }
bool ProgressBar::quiet() { return g_quiet; }

std::string formatDuration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "?";
  auto s = static_cast<int64_t>(std::llround(seconds));
  if (s >= 3600) return fmt::format("{}:{:02}:{:02}", s / 3600, (s / 60) % 60, s % 60);
  return fmt::format("{}:{:02}", s / 60, s % 60);
}

ProgressBar::ProgressBar(std::string label, int64_t total, std::string unit, bool enabled)
    : label_(std::move(label)),
      unit_(std::move(unit)),
      total_(total),
      enabled_(enabled && !g_quiet),
      tty_(isatty(STDERR_FILENO) != 0),
      start_(std::chrono::steady_clock::now()),
      lastDraw_(start_) {}

ProgressBar::~ProgressBar() {
  if (std::uncaught_exceptions() > 0 && !finished_) {
    // Unwinding for an error: clear the bar so the error is the only line.
    if (enabled_ && tty_) std::fprintf(stderr, "\r\033[K");
    finished_ = true;
    return;
  }
  finish();
}

void ProgressBar::update(int64_t done) {
  done_ = done;
  if (!enabled_) return;
  auto now = std::chrono::steady_clock::now();
  auto interval = tty_ ? std::chrono::milliseconds(100) : std::chrono::milliseconds(10000);
  if (now - lastDraw_ < interval) return;
  lastDraw_ = now;
  draw(false);
}

void ProgressBar::finish() {
  if (finished_) return;
  finished_ = true;
  // Only a terminal needs the final state drawn and the line ended; a log got
  // its periodic lines already and short jobs should stay silent there.
  if (enabled_ && tty_) draw(true);
}

void ProgressBar::draw(bool final) {
  double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  double rate = elapsed > 0 ? static_cast<double>(done_) / elapsed : 0.0;
  int64_t total = std::max(total_, done_);
  std::string line;
  if (total > 0) {
    constexpr int kWidth = 24;
    double frac = static_cast<double>(done_) / static_cast<double>(total);
    int filled = static_cast<int>(frac * kWidth);
    double eta = rate > 0 ? static_cast<double>(total - done_) / rate : NAN;
    line = fmt::format("{} [{}{}] {}/{} {} {:.1f} {}/s ETA {}", label_, std::string(filled, '#'),
                       std::string(kWidth - filled, '.'), done_, total, unit_, rate, unit_,
                       final ? formatDuration(0) : formatDuration(eta));
  } else {
    line = fmt::format("{} {} {} {:.1f} {}/s {}", label_, done_, unit_, rate, unit_,
                       formatDuration(elapsed));
  }
  if (tty_) {
    std::fprintf(stderr, "\r%s\033[K%s", line.c_str(), final ? "\n" : "");
  } else {
    std::fprintf(stderr, "%s\n", line.c_str());
  }
  std::fflush(stderr);
}

}  // namespace posetalk
