#include "progress.hpp"

#include <unistd.h>

#include <cstdio>
#include <string>

namespace slipsweep {

std::string format_duration(double seconds) {
  char text[48];
  if (!(seconds < 1e9)) return "more than 30 years";
  if (seconds < 10) std::snprintf(text, sizeof text, "%.2g s", seconds);
  else if (seconds < 120) std::snprintf(text, sizeof text, "%.0f s", seconds);
  else if (seconds < 7200) std::snprintf(text, sizeof text, "%.0f min", seconds / 60);
  else if (seconds < 172800) std::snprintf(text, sizeof text, "%.1f h", seconds / 3600);
  else std::snprintf(text, sizeof text, "%.1f days", seconds / 86400);
  return text;
}

Progress::Progress(std::uint64_t total, std::uint64_t already_done, bool quiet, double eta_seconds)
    : total_(total), done_(already_done), start_done_(already_done), quiet_(quiet),
      tty_(isatty(STDERR_FILENO) != 0), eta_estimate_(eta_seconds), start_(Clock::now()), last_draw_(start_) {
  if (!quiet_ && eta_estimate_ >= 0 && done_ < total_) draw(false);
}

void Progress::advance(std::uint64_t cells) {
  done_ += cells;
  if (quiet_) return;
  const auto now = Clock::now();
  const auto interval = tty_ ? std::chrono::milliseconds(200) : std::chrono::milliseconds(5000);
  if (now - last_draw_ >= interval) {
    last_draw_ = now;
    draw(false);
  }
}

void Progress::finish() {
  if (!quiet_ && tty_) draw(true);
}

void Progress::draw(bool final_line) {
  const double seconds = std::chrono::duration<double>(Clock::now() - start_).count();
  const double rate = seconds > 0 ? static_cast<double>(done_ - start_done_) / seconds : 0.0;
  // The measured rate once cells were done, the estimate before.
  const double eta = done_ == start_done_ && eta_estimate_ >= 0 ? eta_estimate_
                     : rate > 0                                  ? static_cast<double>(total_ - done_) / rate
                                                                 : 0.0;
  const double fraction = total_ ? static_cast<double>(done_) / static_cast<double>(total_) : 1.0;
  if (tty_) {
    constexpr int width = 30;
    char bar[width + 1];
    const int filled = static_cast<int>(fraction * width);
    for (int i = 0; i < width; ++i) bar[i] = i < filled ? '#' : '.';
    bar[width] = '\0';
    std::fprintf(stderr, "\r[%s] %llu/%llu cells  %.0f cells/s  ETA %s   %s", bar,
                 static_cast<unsigned long long>(done_), static_cast<unsigned long long>(total_), rate,
                 format_duration(eta).c_str(), final_line ? "\n" : "");
  } else {
    std::fprintf(stderr, "progress: %llu/%llu cells (%.1f%%), %.0f cells/s, ETA %s\n",
                 static_cast<unsigned long long>(done_), static_cast<unsigned long long>(total_),
                 100.0 * fraction, rate, format_duration(eta).c_str());
  }
  std::fflush(stderr);
}

}  // namespace slipsweep
