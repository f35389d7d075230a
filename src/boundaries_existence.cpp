// The seeds of rows (the atlas search of their cells, on threads), and the existence limits of
// stable intervals along the outer axis of a 2-axis sweep (boundaries.hpp):
// between two neighbouring rows, one with a stable interval and one without, bisection on the
// outer parameter (a row solved at each trial value, its seeds on every thread) to 1e-6 relative.
#include <algorithm>
#include <exception>
#include <memory>
#include <cmath>
#include <thread>

#include "boundaries_row.hpp"

namespace slipsweep {

std::vector<FixedPointResult> row_seeds(const Sweep& grid, const std::vector<std::size_t>& rows, int threads) {
  const std::size_t n = grid.axes.back().values.size();
  const std::size_t t_count = std::max<std::size_t>(1, std::min<std::size_t>(threads, rows.size() * n));
  // thread t searches the cells t, t + T, t + 2T, ... of the rows' cells (an even share of costs)
  std::vector<std::vector<std::size_t>> cells(t_count);
  for (std::size_t i = 0; i < rows.size() * n; ++i) cells[i % t_count].push_back(rows[i / n] * n + i % n);
  std::vector<std::unique_ptr<RowSeedQueue>> queues;
  for (auto& c : cells) queues.push_back(std::make_unique<RowSeedQueue>(grid, std::move(c)));
  const auto search = [&](std::size_t t) { find_fixed_points(grid.options, grid.fixed_points, *queues[t], true); };
  if (t_count == 1) {
    search(0);
  } else {
    std::vector<std::thread> pool;
    std::vector<std::exception_ptr> errors(t_count);
    for (std::size_t t = 0; t < t_count; ++t)
      pool.emplace_back([&, t] {
        try {
          search(t);
        } catch (...) {
          errors[t] = std::current_exception();
        }
      });
    for (std::thread& th : pool) th.join();
    for (const auto& e : errors)
      if (e) std::rethrow_exception(e);
  }
  std::vector<FixedPointResult> out(rows.size() * n);
  for (std::size_t i = 0; i < out.size(); ++i) out[i] = std::move(queues[i % t_count]->results[i / t_count]);
  return out;
}

std::vector<ExistenceLimit> existence_limits(const Sweep& grid, const std::vector<RowBoundaries>& rows, int threads) {
  std::vector<ExistenceLimit> out;
  const Axis& outer = grid.axes.front();
  // rows in ascending order of the outer value
  std::vector<std::size_t> order(rows.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return outer.values[a] < outer.values[b]; });
  const auto has_stable = [&](double v) {
    Sweep one = grid;
    one.axes.front().values = {v};
    const ModelParams q = one.cell_params(0);
    const std::vector<FixedPointResult> seeds = row_seeds(one, {0}, threads);  // the trial row alone: on every thread
    return !(q.c != 0.0 || q.tau != 0.0 ? solve_row_2d(one, 0, seeds) : solve_row(one, 0, seeds)).stable.empty();
  };
  for (std::size_t k = 0; k + 1 < order.size(); ++k) {
    const std::size_t i = order[k], j = order[k + 1];
    const bool si = !rows[i].stable.empty(), sj = !rows[j].stable.empty();
    if (si == sj) continue;
    double lo = outer.values[i], hi = outer.values[j];  // si at lo, sj at hi
    while (hi - lo > 1e-6 * std::max(std::abs(lo), std::abs(hi))) {
      const double mid = 0.5 * (lo + hi);
      (has_stable(mid) == si ? lo : hi) = mid;
    }
    out.push_back({0.5 * (lo + hi), outer.values[i], outer.values[j], sj});
  }
  return out;
}

}  // namespace slipsweep
