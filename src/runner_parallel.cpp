// The only file that includes omp.h: work units handed to threads, one writer at a time.
#include <omp.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <exception>
#include <functional>
#include <latch>
#include <memory>
#include <mutex>
#include <span>
#include <stdexcept>
#include <sstream>
#include <string>
#include <system_error>
#include <thread>
#include <vector>

#include "cpu_clock.hpp"
#include "progress.hpp"
#include "slipsweep/batch.hpp"
#include "slipsweep/engine.hpp"
#include "slipsweep/fixedpoints.hpp"
#include "slipsweep/runner.hpp"

namespace slipsweep {

namespace {

/// The cells of the work units `todo`, with results of type Result (RunResult: basin runs;
/// FixedPointResult: the atlas), handed out one at a time to every thread's lanes from
/// one shared cursor (under a mutex: well under a microsecond per cell of tens of
/// microseconds). No thread idles while any cell is left, not even in the last unit, and the
/// cells in flight stay a window of about threads x lanes consecutive cells, so only the
/// units overlapping it hold result buffers. The thread that finishes a unit's last cell
/// hands the unit to `sink` (outside the mutex).
template <class Result>
class SharedUnits {
 public:
  using Sink = std::function<void(std::size_t unit, std::span<const Result> results)>;
  SharedUnits(const Sweep& sweep, const ChunkLayout& layout, const std::vector<std::size_t>& todo,
              const std::function<bool()>& stop, const Sink& sink)
      : sweep_(sweep), layout_(layout), todo_(todo), stop_(stop), sink_(sink) {}

  bool next(std::size_t& id, ModelParams& params) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (cell_ == end_ && !open_unit()) return false;
      id = cell_++;
    }
    params = sweep_.cell_params(id);
    return true;
  }

  void done(std::size_t id, const Result& result) {
    InFlight finished;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      for (std::size_t i = 0; i < flight_.size(); ++i) {
        InFlight& f = flight_[i];
        const WorkUnit& u = layout_.units[f.unit];
        if (id < u.begin || id >= u.end) continue;
        f.results[id - u.begin] = result;
        if (--f.remaining > 0) return;
        finished = std::move(f);
        flight_.erase(flight_.begin() + static_cast<std::ptrdiff_t>(i));
        break;
      }
    }
    if (finished.results.empty()) return;
    sink_(finished.unit, std::span<const Result>(finished.results.data(), finished.results.size()));
    std::lock_guard<std::mutex> lock(mutex_);
    spare_.push_back(std::move(finished.results));
  }

 private:
  struct InFlight {
    std::size_t unit = 0;
    std::size_t remaining = 0;
    std::vector<Result> results;
  };

  // Under mutex_: open the next unit of `todo` unless stop() says no new unit may start.
  bool open_unit() {
    if (next_todo_ >= todo_.size() || stop_()) return false;
    const std::size_t unit = todo_[next_todo_++];
    const WorkUnit& u = layout_.units[unit];
    std::vector<Result> buffer;
    if (!spare_.empty()) buffer = std::move(spare_.back()), spare_.pop_back();
    buffer.resize(u.end - u.begin);
    flight_.push_back({unit, u.end - u.begin, std::move(buffer)});
    cell_ = u.begin;
    end_ = u.end;
    return true;
  }

  const Sweep& sweep_;
  const ChunkLayout& layout_;
  const std::vector<std::size_t>& todo_;
  const std::function<bool()>& stop_;
  const Sink& sink_;
  std::mutex mutex_;
  std::size_t next_todo_ = 0, cell_ = 0, end_ = 0;
  std::vector<InFlight> flight_;
  std::vector<std::vector<Result>> spare_;
};

/// One thread's view of the shared cells: a RunQueue (Result = RunResult) or a
/// FixedPointQueue (Result = FixedPointResult).
template <class Queue, class Result>
class ThreadQueue final : public Queue {
 public:
  explicit ThreadQueue(SharedUnits<Result>& units) : units_(units) {}
  bool next(std::size_t& id, ModelParams& params) override { return units_.next(id, params); }
  void done(std::size_t id, const Result& result) override { units_.done(id, result); }

 private:
  SharedUnits<Result>& units_;
};

/// RuntimeError, slipsweep's one line, when `n` threads cannot all be alive at once (a memory
/// or process limit): libgomp would print its own message and end the process. Probed with
/// threads that wait until all have started, once per larger count.
void require_threads(int n) {
  static std::atomic<int> started{1};
  if (n <= started.load()) return;
  std::latch all_started(1);
  std::vector<std::thread> probe;
  probe.reserve(static_cast<std::size_t>(n));
  std::string failure;
  try {
    for (int i = 1; i < n; ++i) probe.emplace_back([&] { all_started.wait(); });
  } catch (const std::system_error& e) {
    failure = e.what();
  }
  all_started.count_down();
  for (std::thread& t : probe) t.join();
  if (!failure.empty())
    throw RuntimeError("cannot start " + std::to_string(n) + " threads (the system refused thread " +
                       std::to_string(probe.size() + 1) + ": " + failure + "); ask for fewer with --threads");
  started.store(n);
}

/// A sink that does all of its work under the writer lock.
template <class Result>
StagedSink<Result> locked_only(const std::function<void(std::size_t, std::span<const Result>)>& sink) {
  return [&sink](std::size_t unit, std::span<const Result> results) {
    return std::function<void()>([&sink, unit, results] { sink(unit, results); });
  };
}

/// The body of run_units and run_atlas_units: `compute(queue)` on every thread, each finished
/// unit through `stage` and then, under the writer lock, its second stage, and the first
/// exception anywhere rethrown after the region.
template <class Queue, class Result, class Compute>
void run_units_with(const Sweep& sweep, int threads, const ChunkLayout& layout, const std::vector<std::size_t>& todo,
                    const std::function<bool()>& stop, const StagedSink<Result>& stage, const Compute& compute) {
  std::exception_ptr failure;  // the first exception of any thread, rethrown after the region
  std::atomic<bool> failed{false};
  const auto record_failure = [&] {
#pragma omp critical(slipsweep_failure)
    {
      if (!failure) failure = std::current_exception();
    }
    failed.store(true);
  };
  const std::function<bool()> halt = [&] { return failed.load(std::memory_order_relaxed) || stop(); };
  const typename SharedUnits<Result>::Sink locked_sink = [&](std::size_t unit, std::span<const Result> results) {
    if (failed.load()) return;
    std::function<void()> write;
    try {
      write = stage(unit, results);  // outside the lock
    } catch (...) {
      record_failure();
      return;
    }
    if (!write) return;
#pragma omp critical(slipsweep_writer)
    {
      if (!failed.load()) {
        try {
          write();
        } catch (...) {
          record_failure();
        }
      }
    }
  };
  const int n = threads > 0 ? threads : omp_get_max_threads();
  require_threads(n);
  SharedUnits<Result> units(sweep, layout, todo, halt, locked_sink);
  // No exception may leave the parallel region (that would be std::terminate): an exception of
  // the engine or of the queue (e.g. bad_alloc opening a unit) stops this thread, and the
  // others at their next unit boundary, like a failing sink.
#pragma omp parallel num_threads(n)
  {
    try {
      ThreadQueue<Queue, Result> queue(units);
      compute(queue);
    } catch (...) {
      record_failure();
    }
  }
  if (failure) std::rethrow_exception(failure);
}

void run_engine(EngineKind engine, const RunOptions& options, RunQueue& queue) {
  if (engine == EngineKind::batch) run_batch(options, queue);
  else run_scalar(options, queue);
}

}  // namespace

void run_units(const Sweep& sweep, EngineKind engine, int threads, const ChunkLayout& layout,
               const std::vector<std::size_t>& todo, const std::function<bool()>& stop, const UnitSink& sink) {
  run_units_staged(sweep, engine, threads, layout, todo, stop, locked_only(sink));
}

void run_units_staged(const Sweep& sweep, EngineKind engine, int threads, const ChunkLayout& layout,
                      const std::vector<std::size_t>& todo, const std::function<bool()>& stop,
                      const StagedSink<RunResult>& stage) {
  run_units_with<RunQueue, RunResult>(sweep, threads, layout, todo, stop, stage,
                                      [&](RunQueue& queue) { run_engine(engine, sweep.options, queue); });
}

void run_atlas_units_staged(const Sweep& grid, int threads, const ChunkLayout& layout,
                            const std::vector<std::size_t>& todo, const std::function<bool()>& stop,
                            const StagedSink<FixedPointResult>& stage, EngineKind engine) {
  run_units_with<FixedPointQueue, FixedPointResult>(grid, threads, layout, todo, stop, stage,
                                                    [&](FixedPointQueue& queue) {
                                                      find_fixed_points(grid.options, grid.fixed_points, queue,
                                                                        engine == EngineKind::batch);
                                                    });
}

void run_atlas_units(const Sweep& grid, int threads, const ChunkLayout& layout, const std::vector<std::size_t>& todo,
                     const std::function<bool()>& stop, const AtlasUnitSink& sink, EngineKind engine) {
  run_atlas_units_staged(grid, threads, layout, todo, stop, locked_only(sink), engine);
}

void run_on_threads(int n, const std::function<void(int)>& body) {
  require_threads(n);
  std::exception_ptr failure;
#pragma omp parallel num_threads(n)
  {
    try {
      body(omp_get_thread_num());
    } catch (...) {
#pragma omp critical(slipsweep_failure)
      {
        if (!failure) failure = std::current_exception();
      }
    }
  }
  if (failure) std::rethrow_exception(failure);
}

int default_threads() { return omp_get_max_threads(); }

std::vector<double> run_batch_threads(const RunOptions& options, const std::vector<RunQueue*>& queues) {
  std::vector<double> cpu(queues.size(), 0.0);
  std::exception_ptr failure;
  const int n = static_cast<int>(queues.size());
  require_threads(n);
#pragma omp parallel num_threads(n)
  {
    const int t = omp_get_thread_num();
    try {
      const double before = cpu_seconds(CLOCK_THREAD_CPUTIME_ID);
      run_batch(options, *queues[static_cast<std::size_t>(t)]);
      cpu[static_cast<std::size_t>(t)] = cpu_seconds(CLOCK_THREAD_CPUTIME_ID) - before;
    } catch (...) {
#pragma omp critical(slipsweep_failure)
      {
        if (!failure) failure = std::current_exception();
      }
    }
  }
  if (failure) std::rethrow_exception(failure);
  return cpu;
}

void run_cells_parallel(const Sweep& sweep, EngineKind engine, int threads, RunResult* out) {
  const ChunkLayout layout = chunk_layout(sweep.shape(), default_chunk_target(sweep.cell_count()));
  std::vector<std::size_t> todo(layout.units.size());
  for (std::size_t u = 0; u < todo.size(); ++u) todo[u] = u;
  run_units(sweep, engine, threads, layout, todo, [] { return false; },
            [&](std::size_t unit, std::span<const RunResult> results) {
              std::copy(results.begin(), results.end(), out + layout.units[unit].begin);
            });
}

SweepSummary stream_units(ResultFile& file, const RunnerOptions& options, std::size_t sweep_cells,
                          const UnitStreamCompute& compute) {
  using Clock = std::chrono::steady_clock;
  const auto seconds = [](Clock::time_point a, Clock::time_point b) {
    return std::chrono::duration<double>(b - a).count();
  };
  const auto t0 = Clock::now();
  const ChunkLayout& layout = file.layout();
  std::vector<std::size_t> todo;
  std::size_t done_cells = 0, own_cells = 0;  // of the file's shard (the whole grid if not sharded)
  for (std::size_t u = 0; u < layout.units.size(); ++u) {
    if (!file.shard().owns(u)) continue;
    own_cells += layout.units[u].end - layout.units[u].begin;
    if (file.done()[u]) done_cells += layout.units[u].end - layout.units[u].begin;
    else todo.push_back(u);
  }

  SweepSummary summary;
  summary.cells_total = own_cells;
  summary.cells_before = done_cells;
  const double eta = options.estimated_seconds < 0 || summary.cells_total == 0 || sweep_cells == 0
                         ? -1.0
                         : options.estimated_seconds * double(summary.cells_total - done_cells) /
                               double(sweep_cells);  // the estimate is of the whole sweep
  Progress progress(summary.cells_total, done_cells, options.quiet, eta);
  auto last_flush = Clock::now();
  // A disk about to fill up stops the sweep at a checkpoint, like a signal, so that the file
  // stays consistent (HDF5 cannot recover from a failed metadata write).
  std::atomic<bool> low_disk{file.free_bytes() < kLowDiskReserveBytes};
  // stop() is polled once before each unit opens (runner.hpp): the last poll that lets a unit
  // open starts the tail.
  std::size_t polls = 0;
  Clock::time_point last_open{};
  const std::function<bool()> stop = [&] {
    if (polls++ < todo.size()) last_open = Clock::now();
    return low_disk.load(std::memory_order_relaxed) ||
           (options.stop != nullptr && options.stop->load(std::memory_order_relaxed) != 0);
  };
  const auto t_compute = Clock::now();
  compute(todo, stop, [&](std::size_t cells, Clock::time_point write_start) {
    summary.cells += cells;
    progress.advance(cells);
    const auto now = Clock::now();
    summary.write_seconds += seconds(write_start, now);
    if (seconds(last_flush, now) >= options.checkpoint_seconds) {
      file.flush();
      last_flush = now;
      if (file.free_bytes() < kLowDiskReserveBytes) low_disk = true;
      summary.checkpoint_seconds += seconds(now, Clock::now());
    }
  });
  const auto t_end = Clock::now();
  summary.compute_seconds = seconds(t_compute, t_end);
  summary.tail_seconds = polls > 0 ? seconds(last_open, t_end) : 0.0;
  summary.interrupted = summary.cells + done_cells < summary.cells_total;
  // A stopped run checkpoints here; a complete one at finish() (or when the file closes).
  if (summary.interrupted) file.flush();
  progress.finish();
  summary.last_checkpoint_seconds = seconds(t_end, Clock::now());
  summary.low_disk = low_disk && summary.interrupted;
  summary.wall_seconds = seconds(t0, Clock::now());
  return summary;
}

SweepSummary run_sweep(const Sweep& sweep, ResultFile& file, const RunnerOptions& options) {
  if (!file.schema().kind().empty()) throw std::logic_error("run_sweep: basin results for a file of another schema");
  std::array<std::uint64_t, kOutcomeCount> outcome_counts{};
  std::uint64_t rk4_steps = 0;
  SweepSummary summary =
      stream_units(file, options, sweep.cell_count(), [&](const auto& todo, const auto& stop, const auto& written) {
        // A unit's records are packed, counted and compressed on the thread that finished it,
        // outside the writer lock; only the HDF5 writes of its bytes and the totals' sums are
        // one thread at a time.
        const auto stage =
            encode_then_write<RunResult>(file, written, [&](std::size_t, std::span<const RunResult> results) {
              std::array<std::uint64_t, kOutcomeCount> counts{};
              std::uint64_t steps = 0;
              for (const RunResult& r : results) {
                ++counts[static_cast<std::size_t>(r.outcome)];
                steps += r.steps;
              }
              return std::pair(basin_columns(results), std::function<void()>([&, counts, steps] {
                                 for (std::size_t i = 0; i < kOutcomeCount; ++i) outcome_counts[i] += counts[i];
                                 rk4_steps += steps;
                               }));
            });
        run_units_staged(sweep, options.engine, options.threads, file.layout(), todo, stop, stage);
      });
  summary.outcome_counts = outcome_counts;
  summary.rk4_steps = rk4_steps;
  return summary;
}

std::string SweepSummary::report() const {
  std::ostringstream s;
  const double rate = wall_seconds > 0 ? static_cast<double>(cells) / wall_seconds : 0.0;
  const double step_rate = wall_seconds > 0 ? static_cast<double>(rk4_steps) / wall_seconds : 0.0;
  s << (interrupted ? "interrupted: " : "") << cells << " cells computed";
  if (cells_before > 0) s << " in this session";
  else if (cells != cells_total) s << " (" << cells_total << " in the sweep)";
  s << " in " << wall_seconds << " s: " << rate << " cells/s, " << step_rate << " RK4 steps/s\n";
  if (cells_before > 0) {
    s << "the file has " << cells_before + cells << " of " << cells_total << " cells: " << cells
      << " from this session, " << cells_before << " from earlier ones\n";
    s << "outcomes of this session's " << cells << " cells:\n";
  }
  for (std::size_t i = 0; i < outcome_counts.size(); ++i)
    s << "  " << kOutcomeNames[i] << ": " << outcome_counts[i] << "\n";
  return s.str();
}

}  // namespace slipsweep
