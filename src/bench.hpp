#pragma once
// The throughput benchmark and the run-time estimate of `validate` (internal to the CLI).

#include <cstdint>
#include <string>
#include <vector>

#include "slipsweep/fields.hpp"
#include "slipsweep/sweep.hpp"

namespace slipsweep {

struct BenchOptions {
  std::string sweep_path;  ///< the workload; empty: default_bench_sweep()
  std::string json_path;   ///< also write the table as JSON when not empty
  int threads = 0;         ///< 0: all cores
};

/// The default workload, sweeps/bench.json of the source tree this binary was built from
/// (SLIPSWEEP_SOURCE_DIR), else sweeps/bench.json or ../sweeps/bench.json next to the
/// executable. InputError naming the places looked at when none exists.
std::string default_bench_sweep();

/// Measure and print: the bare stance kernel (ceiling), scalar and batch engines on the
/// workload at 1 thread and at all threads, ratios. Returns the exit code (1 when the engines
/// or thread counts gave different results).
int run_bench(const BenchOptions& options);

/// One row of the benchmark table.
struct BenchRow {
  std::string name;
  int threads = 1;
  double seconds = 0;      ///< best of the rounds [s]
  std::uint64_t runs = 0;  ///< cells run (0 for the bare kernel: runs/s does not apply)
  std::uint64_t steps = 0; ///< RK4 lane-steps
};

/// Everything `bench` prints, for --json.
struct BenchReport {
  std::string sweep_path, cpu, compiler, flags;
  std::size_t cells = 0;
  int simd_doubles = 0, lanes = 0, rounds = 0;
  std::vector<BenchRow> rows;
  /// The ceilings: passive kernel and sqrt kernel, each at 1 thread and at all threads.
  std::vector<BenchRow> ceilings;
  /// Batch engine at all threads over the passive / the sqrt kernel at all threads.
  double batch_fraction_of_kernel_all = 0, batch_fraction_of_sqrt_kernel = 0;
  double batch_fraction_of_kernel = 0, batch_speedup_over_scalar = 0, batch_thread_scaling = 0,
         scalar_thread_scaling = 0;
  /// The atlas row: cells of the thinned grid, its steps/s over the batch engine's (1 thread, all).
  std::size_t atlas_cells = 0;
  double atlas_fraction_of_batch_1 = 0, atlas_fraction_of_batch = 0;
  bool identical = false;
};

/// Write the report as JSON (nlohmann; bench_json.cpp): via a temporary file renamed into
/// place, RuntimeError when it cannot be written.
void write_bench_json(const std::string& path, const BenchReport& report);

struct RunTimeEstimate {
  double seconds = 0;        ///< estimated computing time of the whole sweep at the current load [s]
  double idle_seconds = 0;   ///< the same on otherwise idle cores (from CPU time) [s]
  double load_factor = 1;    ///< seconds / idle_seconds: wall over CPU time of the sample (>= 1)
  int threads = 1;
  std::size_t sampled_cells = 0;
  bool upper_bound = false;  ///< sampled runs were cut at a stride cap and scaled up
  double coarsened = 1;      ///< the sample ran at integrator.dt times this (> 1 for a tiny dt)
  std::string run_class;     ///< of idle_seconds: "seconds", "minutes", "hours" or "days" (+ " (upper bound)")
};

/// Time the batch engine on a sample of the sweep's cells (at most 1024, spread over the
/// grid) and extrapolate: mean RK4 steps per cell x cells, at the step rate of full lanes
/// (from CPU time), on `threads` threads (0: all cores), times the load factor. About
/// `budget_steps` RK4 steps of work whatever the sweep.
inline constexpr double kEstimateBudgetSteps = 2e7;
RunTimeEstimate estimate_run_time(const Sweep& sweep, int threads = 0, double budget_steps = kEstimateBudgetSteps);

/// The estimated time of `fixedpoints` or `boundaries` on a sweep.
struct ProductTimeEstimate {
  double seconds = 0;       ///< at the machine's current load [s]
  double idle_seconds = 0;  ///< on otherwise idle cores (from CPU time) [s]
  int threads = 1;
  std::size_t sampled = 0;  ///< cells (atlas) or rows (boundaries) computed for the estimate
};

/// `fixedpoints`: the atlas search (batched, as the command runs it) of a sample of the atlas
/// grid's cells spread over the grid (the walk of estimate_run_time), on min(threads, cores)
/// threads for about `budget_cpu_seconds` of CPU time each; the mean CPU time per cell times
/// the cells over the threads, times the sample's wall over CPU time for the current load.
ProductTimeEstimate estimate_atlas_time(const Sweep& sweep, int threads = 0, double budget_cpu_seconds = 0.5);

/// `boundaries`: whole rows (the first, the last, the middle one, the quarters, then rows spread
/// over the grid, while the CPU time spent stays under `budget_cpu_seconds`, at most 261) on
/// min(threads, cores) threads, one row per
/// thread at a time; the mean CPU time per row times the
/// rows over min(threads, rows), plus, on a 2-axis grid, 20 serial row solves per existence
/// limit (a change of "has a stable interval" between consecutive sampled rows).
ProductTimeEstimate estimate_boundaries_time(const Sweep& sweep, int threads = 0, double budget_cpu_seconds = 3.0);

}  // namespace slipsweep
