// The rows of a boundaries computation on threads (boundaries.hpp): in memory (find_boundaries)
// or streamed into a result file unit by unit (run_boundaries); the report lines.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>
#include <tuple>

#include "boundaries_row.hpp"
#include "slipsweep/boundaries.hpp"
#include "slipsweep/batch.hpp"
#include "slipsweep/output.hpp"
#include "text_format.hpp"

namespace slipsweep {

namespace {

int thread_count(int threads) {
  return threads > 0 ? threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}

using search::Scheduler;
using search::Task;

/// No cells: the schedulers of the rows run root tasks only.
struct NoCells final : FixedPointQueue {
  bool next(std::size_t&, ModelParams&) override { return false; }
  void done(std::size_t, const FixedPointResult&) override {}
};

/// The row `row` of the setup as one task: the atlas search of its cells (child searches side
/// by side, the same bits as the atlas's: a search sees only its own strides), then its
/// continuation; the result goes to report(i, ...).
Task row_task(Scheduler& s, const Sweep& grid, std::size_t row, bool two_d, std::size_t i,
              const std::function<void(std::size_t, RowBoundaries&&)>& report) {
  const std::size_t n = grid.axes.back().values.size();
  std::vector<ApexMap> maps;
  maps.reserve(n);  // the searches refer to their maps and results
  std::vector<FixedPointResult> seeds(n);
  std::vector<Task> cells;
  for (std::size_t j = 0; j < n; ++j) {
    const ApexMap& map = maps.emplace_back(grid.cell_params(row * n + j), grid.options);
    cells.push_back(map.conservative() ? search::search_1d(s, map, grid.fixed_points, seeds[j])
                                       : search::search_2d(s, map, grid.fixed_points, seeds[j]));
  }
  co_await search::All{s, cells};
  cells.clear();
  RowBoundaries r;
  const std::span<const FixedPointResult> mine(seeds);
  {
    search::Task sub = two_d ? solve_row_2d_task(s, grid, row, mine, r) : solve_row_task(s, grid, row, mine, r);
    co_await search::Call{s, sub};
  }
  r.two_dimensional = two_d;
  report(i, std::move(r));
}

/// Solve the rows `rows` (drawn in that order from one cursor by `threads` threads): each thread
/// runs one scheduler on the batch engine, which takes the next row whenever its lanes would
/// idle, so that the seeds and the continuations of many rows fill the lanes together.
/// done(i, r) is called for row rows[i] from the thread that solved it (concurrently: the caller
/// locks). `stop(i)` is polled before row rows[i] is drawn, in order: true stops the drawing.
/// The first exception is rethrown once every thread has stopped.
template <class Done, class Stop>
void solve_rows(const BoundarySetup& s, const std::vector<std::size_t>& rows, int threads, Done&& done, Stop&& stop) {
  const std::size_t n = std::min<std::size_t>(rows.size(), std::size_t(thread_count(threads)));
  std::size_t next = 0;
  std::exception_ptr error;
  std::atomic<bool> failed{false};
  std::mutex draw_mutex;
  const std::function<void(std::size_t, RowBoundaries&&)> report = [&](std::size_t i, RowBoundaries&& r) {
    done(i, std::move(r));
  };
  std::vector<std::thread> pool;
  for (std::size_t t = 0; t < n; ++t)
    pool.emplace_back([&] {
      try {
        NoCells none;
        Scheduler sched(s.grid.options, s.grid.fixed_points, none);
        sched.set_roots([&](Scheduler& sc) {
          std::size_t i;
          {
            const std::lock_guard<std::mutex> lock(draw_mutex);
            if (next >= rows.size() || failed || stop(next)) return false;
            i = next++;
          }
          sc.spawn(row_task(sc, s.grid, rows[i], s.two_d[rows[i]] != 0, i, report));
          return true;
        });
        run_strides_batch(s.grid.options, sched);
      } catch (...) {
        if (!failed.exchange(true)) error = std::current_exception();
      }
    });
  for (std::thread& t : pool) t.join();
  if (error) std::rethrow_exception(error);
}

}  // namespace

void solve_rows_batch(const BoundarySetup& s, const std::vector<std::size_t>& rows, int threads,
                      const std::function<void(std::size_t, RowBoundaries&&)>& done,
                      const std::function<bool(std::size_t)>& stop) {
  solve_rows(s, rows, threads, done, stop);
}

void run_task(const Sweep& grid, const std::function<search::Task(search::Scheduler&)>& make, bool batched) {
  NoCells none;
  Scheduler s(grid.options, grid.fixed_points, none);
  bool started = false;
  s.set_roots([&](Scheduler& sc) {
    if (started) return false;
    started = true;
    sc.spawn(make(sc));
    return true;
  });
  if (batched) run_strides_batch(grid.options, s);
  else run_strides_scalar(grid.options, s);
}

namespace {

/// A result with the names and range of `s` and no row.
BoundaryResult empty_result(const BoundarySetup& s) {
  const Axis& last = s.grid.axes.back();
  BoundaryResult r;
  r.param = last.name, r.units = last.units;
  std::tie(r.lo, r.hi) = continuation_range(s.grid);
  for (const Axis& a : s.rows.axes) r.row_params.push_back(a.name);
  return r;
}

}  // namespace

BoundaryResult boundary_report(const BoundarySetup& s, std::vector<std::pair<std::size_t, RowBoundaries>> session,
                               int threads) {
  BoundaryResult r = empty_result(s);
  std::sort(session.begin(), session.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  for (auto& [i, row] : session) r.rows.push_back(std::move(row));
  if (s.grid.axes.size() == 2 && r.rows.size() == s.two_d.size())
    r.existence = existence_limits(s.grid, r.rows, thread_count(threads));
  return r;
}

BoundaryResult find_boundaries(const Sweep& sweep, const BoundaryOptions& options) {
  const BoundarySetup s = boundaries_setup(sweep);
  BoundaryResult r = empty_result(s);
  const std::size_t rows = s.two_d.size();
  r.rows.resize(rows);
  std::vector<std::size_t> all(rows);
  for (std::size_t i = 0; i < rows; ++i) all[i] = i;
  std::atomic<std::size_t> done{0};
  solve_rows(
      s, all, options.threads,
      [&](std::size_t i, RowBoundaries&& b) {
        b.row_values = row_values(s.grid, i);
        r.rows[i] = std::move(b);
        const std::size_t d = ++done;
        if (!options.quiet) std::fprintf(stderr, "\rboundaries: %zu/%zu rows", d, rows);
      },
      [](std::size_t) { return false; });
  if (!options.quiet) std::fprintf(stderr, "\n");
  if (s.grid.axes.size() == 2) r.existence = existence_limits(s.grid, r.rows, thread_count(options.threads));
  return r;
}

SweepSummary run_boundaries(const BoundarySetup& setup, ResultFile& file, const RunnerOptions& options,
                            std::vector<std::pair<std::size_t, RowBoundaries>>& session) {
  return stream_units(file, options, setup.rows.cell_count(), [&](const auto& todo, const auto& stop, const auto& written) {
    const ChunkLayout& layout = file.layout();
    // The rows of the units in todo order, and per unit the rows still missing.
    std::vector<std::size_t> rows, unit_of, opened;
    std::vector<std::size_t> left(todo.size());
    std::vector<std::vector<RowBoundaries>> results(todo.size());
    for (std::size_t k = 0; k < todo.size(); ++k) {
      const WorkUnit& w = layout.units[todo[k]];
      left[k] = w.end - w.begin;
      results[k].resize(w.end - w.begin);
      for (std::size_t c = w.begin; c < w.end; ++c) rows.push_back(c), unit_of.push_back(k);
    }
    std::mutex write_mutex;
    std::size_t polled = 0;  // units opened (stop() is polled once before each opens)
    bool stopped = false;
    solve_rows(
        setup, rows, options.threads,
        [&](std::size_t i, RowBoundaries&& b) {
          const std::size_t k = unit_of[i];
          const auto t_write = std::chrono::steady_clock::now();
          const std::lock_guard<std::mutex> lock(write_mutex);
          b.row_values = row_values(setup.grid, rows[i]);
          results[k][rows[i] - layout.units[todo[k]].begin] = b;
          session.push_back({rows[i], std::move(b)});
          if (--left[k] > 0) return;
          file.write_columns(todo[k], boundary_columns(results[k]));
          results[k].clear();
          written(layout.units[todo[k]].end - layout.units[todo[k]].begin, t_write);
        },
        [&](std::size_t i) {  // called under solve_rows' lock, rows in order
          if (stopped) return true;
          if (unit_of[i] >= polled) {  // the first row of a unit: the unit opens
            ++polled;
            stopped = stop();
          }
          return stopped;
        });
  });
}

std::string describe_row(const BoundaryResult& r, std::size_t row) {
  const RowBoundaries& b = r.rows[row];
  std::string s;
  for (std::size_t a = 0; a < r.row_params.size(); ++a)
    s += (a ? ", " : "") + r.row_params[a] + " = " + significant(b.row_values[a], 6);
  if (s.empty()) s = "the row";
  if (b.stable.empty())
    return s + ": no stable fixed point for " + r.param + " in [" + significant(r.lo, 6) + ", " + significant(r.hi, 6) + "]";
  s += ": stable for " + r.param + " in ";
  for (std::size_t i = 0; i < b.stable.size(); ++i) {
    const StableInterval& iv = b.stable[i];
    s += (i ? ", [" : "[") + significant(iv.lo, 6) + ", " + significant(iv.hi, 6) + "] (" + boundary_kind_name(iv.lo_kind) +
         " .. " + boundary_kind_name(iv.hi_kind) + ")";
  }
  return s;
}

std::string describe_limit(const BoundaryResult& r, const ExistenceLimit& e) {
  char b[256];
  std::snprintf(b, sizeof b, "%s: a stable interval of %s exists %s %s = %.9g (between the rows at %s and %s)",
                r.row_params.at(0).c_str(), r.param.c_str(), e.stable_above ? "above" : "below",
                r.row_params.at(0).c_str(), e.value, significant(e.row_lo, 6).c_str(), significant(e.row_hi, 6).c_str());
  return b;
}

}  // namespace slipsweep
