#pragma once
/// @file runner.hpp
/// The grid runner: work units (HDF5 chunks) handed to OpenMP threads with dynamic
/// scheduling; each unit runs on the batch (SIMD) or the scalar engine and is written by
/// one thread at a time. Only runner_parallel.cpp includes omp.h.

#include <array>
#include <atomic>
#include <cstdint>
#include <string>

#include "slipsweep/output.hpp"
#include "slipsweep/sweep.hpp"

namespace slipsweep {

enum class EngineKind : std::uint8_t { batch, scalar };

struct RunnerOptions {
  int threads = 0;                 ///< 0: all cores
  EngineKind engine = EngineKind::batch;
  bool quiet = false;              ///< no progress line
  double checkpoint_seconds = 5.0; ///< flush the file at least this often
  /// Set (from a signal handler) to stop at the next unit boundary; nullptr: never.
  const std::atomic<int>* stop = nullptr;
};

struct SweepSummary {
  std::array<std::uint64_t, 4> outcome_counts{};  ///< cells per Outcome computed in this run
  std::uint64_t cells = 0;      ///< cells computed in this run
  std::uint64_t cells_total = 0;  ///< cells of the run: the sweep, or its shard
  std::uint64_t rk4_steps = 0;
  double wall_seconds = 0.0;
  bool interrupted = false;  ///< stopped before every cell was done (signal or low disk)
  bool low_disk = false;     ///< stopped because the disk was nearly full (16 MiB reserve)
  /// Human-readable multi-line report.
  std::string report() const;
};

/// Compute every work unit of `file` not yet done and write it. Thread count never changes a
/// cell's result.
SweepSummary run_sweep(const Sweep& sweep, ResultFile& file, const RunnerOptions& options);

/// Run every cell of the sweep into out[0 .. cell_count) with `threads` threads (0: all),
/// in memory (for benchmarks and tests; sweeps go through run_sweep).
void run_cells_parallel(const Sweep& sweep, EngineKind engine, int threads, RunResult* out);

/// Threads used when 0 is asked for.
int default_threads();

}  // namespace slipsweep
