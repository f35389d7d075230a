#pragma once
// The CPU-time clocks of the estimates, the benchmark and the report's timing, read one way.
#include <time.h>

namespace slipsweep {

/// CPU time [s] of `clock`: CLOCK_THREAD_CPUTIME_ID (the calling thread) or
/// CLOCK_PROCESS_CPUTIME_ID (all threads of the process).
inline double cpu_seconds(clockid_t clock) {
  timespec t{};
  clock_gettime(clock, &t);
  return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
}

}  // namespace slipsweep
