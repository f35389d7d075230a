#pragma once
// The command line's signal handling for the streamed commands (run, fixedpoints, boundaries):
// the first SIGINT / SIGTERM stops at the next unit boundary, a second one (or the end of the
// grace period) at once, with a message saying how to resume.
#include <atomic>
#include <string>

namespace slipsweep {

/// Install the handlers for the file `out`, which `resume_command` continues; `grace_seconds`
/// after a first signal (0: no limit) the process stops at once.
void install_signal_handlers(const std::string& out, const std::string& resume_command, unsigned grace_seconds);
/// The signal received (0: none yet): the stop flag of the runner options.
const std::atomic<int>& stop_signal();

}  // namespace slipsweep
