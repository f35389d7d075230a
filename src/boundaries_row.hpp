#pragma once
// The boundaries of one row (boundaries.cpp) and the existence limits along an outer axis
// (boundaries_existence.cpp); internal to the library.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <span>
#include <utility>
#include <vector>

#include "slipsweep/boundaries.hpp"
#include "slipsweep/fixedpoints.hpp"
#include "fixedpoint_search.hpp"

namespace slipsweep {

/// The seeds of rows: the atlas search (batched strides) of every cell of the rows `rows` of
/// `grid` (each n = the last axis' size cells), on `threads` threads (0 or 1: the caller's); the
/// results of row rows[i] at [i * n, (i + 1) * n). Several rows in one search keep the lanes of
/// the batch engine full longer than one row does (its last cells run alone); a cell's result
/// does not depend on the rows searched with it nor on the threads.
std::vector<FixedPointResult> row_seeds(const Sweep& grid, const std::vector<std::size_t>& rows, int threads = 1);

/// The boundaries of row `row` of `grid` (an atlas sweep, at least one axis) from its seeds
/// (row_seeds, the row's n results): branches, events, stable intervals.
RowBoundaries solve_row(const Sweep& grid, std::size_t row, std::span<const FixedPointResult> seeds);

/// The same for a row of non-conservative cells, on the 2-D map P(y, vx) (boundaries_2d.cpp).
RowBoundaries solve_row_2d(const Sweep& grid, std::size_t row, std::span<const FixedPointResult> seeds);

/// The same as coroutines whose strides come from the scheduler `s` (solve_row and solve_row_2d
/// run them on the scalar engine; the rows of a command run them side by side on the batch
/// engine): the row's boundaries into `out`. `seeds` must outlive the task.
search::Task solve_row_task(search::Scheduler& s, const Sweep& grid, std::size_t row,
                            std::span<const FixedPointResult> seeds, RowBoundaries& out);
search::Task solve_row_2d_task(search::Scheduler& s, const Sweep& grid, std::size_t row,
                               std::span<const FixedPointResult> seeds, RowBoundaries& out);

/// The rows `rows` of `s` as `slipsweep boundaries` solves them: on `threads` threads, each a
/// batch-engine scheduler that draws the next row whenever its lanes would idle. done(i, r)
/// receives row rows[i] (from the thread that solved it: concurrently); stop(i), polled before
/// rows[i] is drawn, stops the drawing. The first exception is rethrown at the end.
void solve_rows_batch(const BoundarySetup& s, const std::vector<std::size_t>& rows, int threads,
                      const std::function<void(std::size_t, RowBoundaries&&)>& done,
                      const std::function<bool(std::size_t)>& stop);

/// Run the task that `make(s)` returns to its end on a scheduler of its own, strides on the
/// scalar engine (one after another) or the batch engine.
void run_task(const Sweep& grid, const std::function<search::Task(search::Scheduler&)>& make, bool batched = false);

/// The existence limits along the outer axis of a 2-axis grid whose rows are `rows`; each trial
/// row's seeds on `threads` threads.
std::vector<ExistenceLimit> existence_limits(const Sweep& grid, const std::vector<RowBoundaries>& rows,
                                             int threads = 1);
/// The same from the rows' "has a stable interval" flags (in row order). A result is computed
/// once per process for a grid and flags (the file's summary and the report share it).
std::vector<ExistenceLimit> existence_limits(const Sweep& grid, const std::vector<char>& has_stable, int threads = 1);

/// The cells `cells` of `grid` for the atlas search of seeds, the results by position.
class RowSeedQueue final : public FixedPointQueue {
 public:
  RowSeedQueue(const Sweep& grid, std::vector<std::size_t> cells)
      : grid_(grid), cells_(std::move(cells)), results(cells_.size()) {}
  bool next(std::size_t& id, ModelParams& params) override {
    if (next_ == results.size()) return false;
    id = next_++;
    params = grid_.cell_params(cells_[id]);
    return true;
  }
  void done(std::size_t id, const FixedPointResult& r) override { results[id] = r; }

 private:
  const Sweep& grid_;
  std::vector<std::size_t> cells_;
  std::size_t next_ = 0;

 public:
  std::vector<FixedPointResult> results;
};

/// One item along a traced branch, in the order met, for the stable-run logic shared by the 1-D
/// and the 2-D rows: a point of the branch (stable or not) or a located event (its boundary
/// record in `event`: value, kind, fixed point, critical multiplier; stable_above is set here).
struct RunItem {
  bool is_event = false;
  bool stable = false;  ///< a point: its fixed point is stable
  Boundary event;
};

/// The stable runs of one branch, from event to event: each run between two located events is
/// a stable interval of `out` and its ends that are events (not `range`) boundary records (a
/// record equal to one already there, the same kind within 1e-7 span and 1e-6 l0, is not added
/// twice). A run lost without a located event, or not begun at one, gives nothing.
void add_stable_runs(const std::vector<RunItem>& items, double span, double l0, RowBoundaries& out);

/// Sort the boundaries and bifurcations by value and merge the stable intervals into their union;
/// the row's counters: the map's strides and RK4 steps plus the seeds' steps.
void finish_row(RowBoundaries& out, std::uint64_t strides, std::uint64_t steps, std::span<const FixedPointResult> seeds);

/// The ends lo <= hi of the last axis of `grid` (the continuation parameter's range).
inline std::pair<double, double> continuation_range(const Sweep& grid) {
  const Axis& axis = grid.axes.back();
  return std::minmax(axis.values.front(), axis.values.back());
}

/// The branch through `seed` traced both ways side by side (into `back` and `fwd`), then the
/// events of all its segments located side by side: the 1-D and the 2-D rows' solvers.
template <class Solver, class Node, class Piece>
search::Task trace_both_ways(search::Scheduler& s, Solver& solver, const Node& seed, std::vector<Piece>& back,
                             std::vector<Piece>& fwd) {
  std::vector<search::Task> tasks;
  tasks.push_back(solver.trace(s, seed, -1.0, back));
  tasks.push_back(solver.trace(s, seed, +1.0, fwd));
  co_await search::All{s, tasks};
  tasks.clear();
  tasks.push_back(solver.locate_events(s, back));
  tasks.push_back(solver.locate_events(s, fwd));
  co_await search::All{s, tasks};
}

/// Root of f by the Illinois method in [a, b] (f(a) f(b) < 0) to |b - a| <= tol, into `root`;
/// NaN when an evaluation fails. f(x, v, ok) is a task that sets v and ok (false: it failed).
/// The 1-D and the 2-D rows locate their events with it.
template <class F>
search::Task illinois(search::Scheduler& s, F& f, double a, double fa, double b, double fb, double tol, double& root) {
  int side = 0;
  for (int it = 0; it < 200 && std::abs(b - a) > tol; ++it) {
    double m = (a * fb - b * fa) / (fb - fa);
    if (!(m > std::min(a, b) && m < std::max(a, b))) m = 0.5 * (a + b);
    double fm = 0;
    bool ok = false;
    { search::Task sub = f(m, fm, ok); co_await search::Call{s, sub}; }
    if (!ok) {
      root = std::numeric_limits<double>::quiet_NaN();
      co_return;
    }
    if (fm == 0) {
      root = m;
      co_return;
    }
    if ((fm < 0) == (fa < 0)) {
      a = m, fa = fm;
      if (side == -1) fb *= 0.5;
      side = -1;
    } else {
      b = m, fb = fm;
      if (side == +1) fa *= 0.5;
      side = +1;
    }
  }
  root = 0.5 * (a + b);
}

/// The values of the other axes (all but the last) of row `row`.
inline std::vector<double> row_values(const Sweep& grid, std::size_t row) {
  const std::vector<std::size_t> idx = grid.unravel(row * grid.axes.back().values.size());
  std::vector<double> values;
  for (std::size_t a = 0; a + 1 < grid.axes.size(); ++a) values.push_back(grid.axes[a].values[idx[a]]);
  return values;
}

}  // namespace slipsweep
