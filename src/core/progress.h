// A progress bar on stderr for long work: done/total, rate and ETA.
//
// On a terminal it redraws one line at most 10 times a second; when stderr is
// a file or pipe it prints a plain line every 10 s, so logs stay readable.
// Disabled (prints nothing) under --quiet.
#pragma once

#include <chrono>
#include <cstdint>
#include <string>

namespace posetalk {

class ProgressBar {
 public:
  // `total` may be an estimate (or 0 if unknown); `unit` names what is counted.
  ProgressBar(std::string label, int64_t total, std::string unit, bool enabled);
  ~ProgressBar();
  void setTotal(int64_t total) { total_ = total; }
  void update(int64_t done);
  // Draws the final state and ends the line (called by the destructor too).
  void finish();

  static void setQuiet(bool quiet);
  static bool quiet();

 private:
  void draw(bool final);

  std::string label_, unit_;
  int64_t total_, done_ = 0;
  bool enabled_, tty_, finished_ = false;
  std::chrono::steady_clock::time_point start_, lastDraw_;
};

// "1:02:03" or "4:05" for a number of seconds.
std::string formatDuration(double seconds);

}  // namespace posetalk
