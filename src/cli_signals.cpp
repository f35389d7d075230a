// The command line's signal handling (cli_signals.hpp).
#include "cli_signals.hpp"

#include <signal.h>
#include <unistd.h>

#include <cstdio>
#include <cstring>

namespace slipsweep {
namespace {

// SIGINT / SIGTERM during a streamed command: the first one stops it at the next unit boundary
// (chunks in flight finish and are written); a second one, or the end of the grace period
// after the first (SIGALRM), ends the process at once with _exit, like SIGKILL: the file
// keeps every chunk whose done flag reached the disk at a checkpoint (a flag on disk always
// follows its data), and --resume recomputes the rest.
std::atomic<int> g_signal{0};
unsigned g_grace_seconds = 20;
char g_first_message[512], g_second_message[8192], g_grace_message[8192];

void write_message(const char* text) {
  std::size_t n = std::strlen(text);
  while (n > 0) {
    const ssize_t w = ::write(STDERR_FILENO, text, n);
    if (w <= 0) return;
    text += w, n -= std::size_t(w);
  }
}

extern "C" void on_signal(int sig) {  // async-signal-safe only: atomics, alarm, write, _exit
  if (sig == SIGALRM) {
    write_message(g_grace_message);
    _exit(128 + g_signal.load());
  }
  int none = 0;
  if (g_signal.compare_exchange_strong(none, sig)) {
    write_message(g_first_message);
    if (g_grace_seconds > 0) alarm(g_grace_seconds);
    return;
  }
  write_message(g_second_message);
  _exit(128 + sig);
}

}  // namespace

void install_signal_handlers(const std::string& out, const std::string& resume_command, unsigned grace_seconds) {
  g_grace_seconds = grace_seconds;
  const std::string limit =
      grace_seconds > 0 ? "at most " + std::to_string(grace_seconds) + " s, see --grace-seconds" : "no time limit";
  const std::string resume =
      "; chunks flushed at the last checkpoint stay in " + out + ".partial: resume with: " + resume_command + "\n";
  std::snprintf(g_first_message, sizeof g_first_message,
                "slipsweep: signal received: stopping after the chunks in flight (%s); a second signal stops at "
                "once\n",
                limit.c_str());
  std::snprintf(g_second_message, sizeof g_second_message, "slipsweep: second signal: stopped at once%s",
                resume.c_str());
  std::snprintf(g_grace_message, sizeof g_grace_message,
                "slipsweep: the chunks in flight did not finish within %u s of the signal: stopped at once%s",
                grace_seconds, resume.c_str());
  struct sigaction action {};
  action.sa_handler = on_signal;
  sigemptyset(&action.sa_mask);
  action.sa_flags = SA_RESTART;
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
  sigaction(SIGALRM, &action, nullptr);
}

const std::atomic<int>& stop_signal() { return g_signal; }

}  // namespace slipsweep
