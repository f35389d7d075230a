#pragma once
/// @file runner.hpp
/// The grid runner: the cells of the work units (HDF5 chunks) are handed out one at a time,
/// in order, to the lanes of every OpenMP thread (batch/SIMD or scalar engine), so no thread
/// idles while a cell is left; a finished unit is written by one thread at a time. Only
/// runner_parallel.cpp includes omp.h.

#include <array>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "slipsweep/batch.hpp"
#include "slipsweep/fixedpoints.hpp"
#include "slipsweep/output.hpp"
#include "slipsweep/sweep.hpp"

namespace slipsweep {

enum class EngineKind : std::uint8_t { batch, scalar };

struct RunnerOptions {
  int threads = 0;                 ///< 0: all cores
  EngineKind engine = EngineKind::batch;
  bool quiet = false;              ///< no progress line
  double checkpoint_seconds = 5.0; ///< flush the file at least this often
  /// Estimated time of the whole sweep [s] (e.g. `validate`'s estimate): the progress line
  /// shows it, scaled to the cells left, as its ETA at start; < 0: no estimate.
  double estimated_seconds = -1.0;
  /// Set (from a signal handler) to stop at the next unit boundary; nullptr: never.
  const std::atomic<int>* stop = nullptr;
};

struct SweepSummary {
  std::array<std::uint64_t, kOutcomeCount> outcome_counts{};  ///< cells per Outcome computed in this run
  std::uint64_t cells = 0;      ///< cells computed in this run (this session)
  std::uint64_t cells_before = 0;  ///< cells already in the file when this run started (--resume)
  std::uint64_t cells_total = 0;   ///< cells of the run: the sweep, or its shard
  std::uint64_t rk4_steps = 0;
  double wall_seconds = 0.0;
  /// Where wall_seconds went [s] (`slipsweep run --verbose`): computing (from the first cell to
  /// the last one ending; it includes the chunk writes and checkpoints done meanwhile), and in it
  /// the tail (from the opening of the last unit, when threads start to run out of cells), the
  /// chunk writes (one thread at a time) and the checkpoints; then the last checkpoint.
  double compute_seconds = 0.0, tail_seconds = 0.0, write_seconds = 0.0, checkpoint_seconds = 0.0;
  double last_checkpoint_seconds = 0.0;
  bool interrupted = false;  ///< stopped before every cell was done (signal or low disk)
  bool low_disk = false;     ///< stopped because the disk was nearly full (16 MiB reserve)
  /// Human-readable multi-line report.
  std::string report() const;
};

/// Told by the writing thread that a unit of `cells` cells, whose write began at
/// `write_start`, is written.
using UnitWritten = std::function<void(std::size_t cells, std::chrono::steady_clock::time_point write_start)>;

/// Computes the units `todo` of a result file for stream_units: polls `stop` before each unit
/// opens (as run_units does) and, once it wrote a unit, calls `written` from the writing thread.
using UnitStreamCompute =
    std::function<void(const std::vector<std::size_t>& todo, const std::function<bool()>& stop,
                       const UnitWritten& written)>;

/// The streaming driver of any result file (basin runs: run_sweep; the atlas: its command):
/// the units of the file (of its shard) not done yet go to `compute`, with a progress line
/// (ETA from options.estimated_seconds, an estimate for all `sweep_cells`), checkpoints at
/// least every options.checkpoint_seconds, a stop at a unit boundary on options.stop or a
/// nearly full disk, and a last checkpoint when stopped early. Fills the cell counts, flags
/// and times of the summary (outcome_counts and rk4_steps are the caller's).
SweepSummary stream_units(ResultFile& file, const RunnerOptions& options, std::size_t sweep_cells,
                          const UnitStreamCompute& compute);

/// Compute every work unit of `file` not yet done and write it. Thread count never changes a
/// cell's result. A sweep that stops early (signal, low disk) ends with a checkpoint; a
/// complete one leaves its last checkpoint to file.finish() (or to the file's destructor).
SweepSummary run_sweep(const Sweep& sweep, ResultFile& file, const RunnerOptions& options);

/// Receives the results of one finished work unit (in the unit's cell order).
using UnitSink = std::function<void(std::size_t unit, std::span<const RunResult> results)>;

/// Compute the units `todo` of `layout` on `threads` OpenMP threads (0: all), every thread
/// drawing cells from one shared cursor over the units in `todo` order (the cells of a unit
/// may run on several threads); `sink` is called once per finished unit, by one thread at a
/// time, from the thread that finished its last cell. `stop()` is polled before each unit is opened: once it is true no new unit
/// starts (the units in flight finish). The first exception thrown anywhere in the parallel
/// region -- by `sink`, by the engine, or while opening a unit (e.g. std::bad_alloc) -- stops
/// every thread at its next unit boundary and is rethrown here once they have stopped.
void run_units(const Sweep& sweep, EngineKind engine, int threads, const ChunkLayout& layout,
               const std::vector<std::size_t>& todo, const std::function<bool()>& stop, const UnitSink& sink);

/// Receives the fixed points of one finished work unit (in the unit's cell order).
using AtlasUnitSink = std::function<void(std::size_t unit, std::span<const FixedPointResult> results)>;

/// As run_units, for the stability atlas: the fixed points of the cells of the units `todo` of
/// `layout` (cells of the atlas sweep `grid`, options grid.fixed_points), the strides of every
/// thread's cells in flight sharing its batch engine's lanes (find_fixed_points with a
/// FixedPointQueue); EngineKind::scalar runs them on the scalar engine. Same threading, stop
/// and exception contract as run_units; a cell's result never depends on the thread count.
void run_atlas_units(const Sweep& grid, int threads, const ChunkLayout& layout, const std::vector<std::size_t>& todo,
                     const std::function<bool()>& stop, const AtlasUnitSink& sink,
                     EngineKind engine = EngineKind::batch);

/// What a finished unit becomes, in two stages: stage(unit, results) runs on the thread that
/// finished the unit, concurrently with the other threads (e.g. encoding its chunk), and returns
/// the part that runs under the writer lock, one thread at a time (writing it); an empty
/// function writes nothing.
template <class Result>
using StagedSink = std::function<std::function<void()>(std::size_t unit, std::span<const Result> results)>;

/// The two-stage sink of a streamed file: on the thread that finished the unit,
/// prepare(unit, results) gives the unit's columns and its bookkeeping (its totals), and the
/// columns are encoded into `file`'s chunk; under the writer lock the encoded bytes are written,
/// then the bookkeeping runs and `written` is told.
template <class Result, class Prepare>
StagedSink<Result> encode_then_write(ResultFile& file, const UnitWritten& written, const Prepare& prepare) {
  return [&file, &written, prepare](std::size_t unit, std::span<const Result> results) {
    auto [columns, bookkeeping] = prepare(unit, results);
    auto encoded = std::make_shared<EncodedUnit>(file.encode_unit(unit, std::move(columns)));
    return std::function<void()>(
        [&file, &written, encoded, bookkeeping = std::move(bookkeeping), cells = results.size()] {
          const auto write_start = std::chrono::steady_clock::now();
          file.write_encoded(std::move(*encoded));
          bookkeeping();
          written(cells, write_start);
        });
  };
}

/// run_units with a two-stage sink: only the second stage of each unit is serialized.
void run_units_staged(const Sweep& sweep, EngineKind engine, int threads, const ChunkLayout& layout,
                      const std::vector<std::size_t>& todo, const std::function<bool()>& stop,
                      const StagedSink<RunResult>& stage);

/// run_atlas_units with a two-stage sink: only the second stage of each unit is serialized.
void run_atlas_units_staged(const Sweep& grid, int threads, const ChunkLayout& layout,
                            const std::vector<std::size_t>& todo, const std::function<bool()>& stop,
                            const StagedSink<FixedPointResult>& stage, EngineKind engine = EngineKind::batch);

struct AtlasSummary;

/// The stability atlas of the units of `file` not yet done (of its shard), streamed like a
/// basin run (stream_units over run_atlas_units on the atlas sweep `grid`; `file` has the atlas
/// schema of atlas_setup). `session` receives the totals of the cells computed in this call.
SweepSummary run_atlas(const Sweep& grid, ResultFile& file, const RunnerOptions& options, AtlasSummary& session);

/// Run every cell of the sweep into out[0 .. cell_count) with `threads` threads (0: all),
/// in memory (for benchmarks and tests; sweeps go through run_sweep).
void run_cells_parallel(const Sweep& sweep, EngineKind engine, int threads, RunResult* out);

/// Run queues[t] on the batch engine on OpenMP thread t, all at once (one thread per queue,
/// whether or not the machine has that many free cores). Returns each thread's CPU time [s].
/// The first exception of any thread is rethrown once all have finished.
std::vector<double> run_batch_threads(const RunOptions& options, const std::vector<RunQueue*>& queues);

/// Run body(t) on OpenMP threads t = 0 .. n-1 at once (for the benchmark's kernels). The
/// first exception of any thread is rethrown once all have finished.
void run_on_threads(int n, const std::function<void(int)>& body);

/// Threads used when 0 is asked for.
int default_threads();

}  // namespace slipsweep
