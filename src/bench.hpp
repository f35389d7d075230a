#pragma once
// The throughput benchmark and the run-time estimate of `validate` (internal to the CLI).

#include <string>

#include "slipsweep/sweep.hpp"

namespace slipsweep {

struct BenchOptions {
  std::string sweep_path = "sweeps/bench.json";
  std::string json_path;  ///< also write the table as JSON when not empty
  int threads = 0;        ///< 0: all cores
};

/// Measure and print: the bare stance kernel (ceiling), scalar and batch engines on the
/// workload at 1 thread and at all threads, ratios. Returns the exit code.
int run_bench(const BenchOptions& options);

struct RunTimeEstimate {
  double seconds = 0;        ///< estimated wall time of the whole sweep [s]
  int threads = 1;
  std::size_t sampled_cells = 0;
  std::string run_class;     ///< "seconds", "minutes", "hours" or "days"
};

/// Time the batch engine on an evenly strided sample of the sweep's cells (at most 64) and
/// extrapolate to the whole grid on all cores.
RunTimeEstimate estimate_run_time(const Sweep& sweep);

}  // namespace slipsweep
