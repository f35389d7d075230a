#pragma once
// Progress line on stderr: a redrawn bar on a terminal, a plain line every few seconds
// otherwise, nothing when quiet.

#include <chrono>
#include <cstdint>
#include <string>

namespace slipsweep {

/// "0.15 s", "42 s", "17 min", "3.2 h", "4.5 days": the ETA of the progress line and of validate.
std::string format_duration(double seconds);

class Progress {
 public:
  /// `eta_seconds` >= 0: an estimate of the time the remaining cells take, shown at once (as
  /// the ETA of a first line) until cells have been done this run; < 0: none.
  Progress(std::uint64_t total, std::uint64_t already_done, bool quiet, double eta_seconds = -1.0);
  /// Report that `cells` more cells are done (call from one thread at a time).
  void advance(std::uint64_t cells);
  /// Final line (ends the redrawn bar).
  void finish();

 private:
  void draw(bool final_line);
  using Clock = std::chrono::steady_clock;
  std::uint64_t total_, done_, start_done_;
  bool quiet_, tty_;
  double eta_estimate_;
  Clock::time_point start_, last_draw_;
};

}  // namespace slipsweep
