// The seeds of rows (the atlas search of their cells, on threads), and the existence limits of
// stable intervals along the outer axis of a 2-axis sweep (boundaries.hpp):
// between two neighbouring rows, one with a stable interval and one without, bisection on the
// outer parameter (a row solved at each trial value, its seeds on every thread) to 1e-6 relative;
// the stable runs of a branch and the finish of a row, shared by the 1-D and the 2-D rows.
#include <algorithm>
#include <exception>
#include <memory>
#include <cmath>
#include <cstdio>
#include <map>
#include <mutex>
#include <string>
#include <thread>

#include "boundaries_row.hpp"

namespace slipsweep {

void add_stable_runs(const std::vector<RunItem>& items, double span, double l0, RowBoundaries& out) {
  const RunItem* before = nullptr;  // the last event met
  const RunItem* start = nullptr;   // the event before the run
  bool in_run = false;
  for (const RunItem& it : items) {
    if (it.is_event) {
      if (in_run && start) {
        const Boundary &a = start->event, &b = it.event;
        const bool a_low = a.value <= b.value;
        const Boundary &lo = a_low ? a : b, &hi = a_low ? b : a;
        out.stable.push_back({lo.value, hi.value, lo.kind, hi.kind});
        for (const Boundary* e : {&lo, &hi}) {
          if (e->kind == BoundaryKind::range) continue;
          Boundary bd = *e;
          bd.stable_above = e == &lo;
          const bool dup = std::any_of(out.boundaries.begin(), out.boundaries.end(), [&](const Boundary& q) {
            return q.kind == bd.kind && std::abs(q.value - bd.value) < 1e-7 * span &&
                   std::abs(q.apex_height - bd.apex_height) < 1e-6 * l0;
          });
          if (!dup) out.boundaries.push_back(bd);
        }
      }
      in_run = false, before = &it;
      continue;
    }
    if (it.stable && !in_run) in_run = true, start = before;
    else if (!it.stable && in_run) in_run = false;  // lost without a located event
  }
}

void finish_row(RowBoundaries& out, std::uint64_t strides, std::uint64_t steps, std::span<const FixedPointResult> seeds) {
  out.strides = strides;
  out.steps = steps;
  for (const FixedPointResult& sr : seeds) out.steps += sr.steps;
  const auto by_value = [](const Boundary& a, const Boundary& b) { return a.value < b.value; };
  std::sort(out.boundaries.begin(), out.boundaries.end(), by_value);
  std::sort(out.bifurcations.begin(), out.bifurcations.end(), by_value);
  std::sort(out.stable.begin(), out.stable.end(), [](const StableInterval& a, const StableInterval& b) { return a.lo < b.lo; });
  std::vector<StableInterval> merged;
  for (const StableInterval& iv : out.stable) {
    if (!merged.empty() && iv.lo <= merged.back().hi) {
      if (iv.hi > merged.back().hi) merged.back().hi = iv.hi, merged.back().hi_kind = iv.hi_kind;
    } else {
      merged.push_back(iv);
    }
  }
  out.stable = merged;
}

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

namespace {

/// The limits already computed in this process, by grid and rows' flags: a complete result file
/// stores them (its summary, computed from the rows) and the command's report prints them, from
/// one computation.
std::string limits_key(const Sweep& grid, const std::vector<char>& has_stable) {
  std::string key = grid.normalized_json;
  char b[32];
  for (const Axis& a : grid.axes) {
    key += "|" + a.name;
    for (double v : a.values) std::snprintf(b, sizeof b, ",%.17g", v), key += b;
  }
  key += "|";
  for (char c : has_stable) key += c ? '1' : '0';
  return key;
}
std::mutex limits_mutex;
std::map<std::string, std::vector<ExistenceLimit>> limits_done;

}  // namespace

std::vector<ExistenceLimit> existence_limits(const Sweep& grid, const std::vector<RowBoundaries>& rows, int threads) {
  std::vector<char> has_stable;
  for (const RowBoundaries& r : rows) has_stable.push_back(!r.stable.empty());
  return existence_limits(grid, has_stable, threads);
}

std::vector<ExistenceLimit> existence_limits(const Sweep& grid, const std::vector<char>& rows, int threads) {
  const std::string key = limits_key(grid, rows);
  {
    const std::lock_guard<std::mutex> lock(limits_mutex);
    if (const auto it = limits_done.find(key); it != limits_done.end()) return it->second;
  }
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
    const bool si = rows[i] != 0, sj = rows[j] != 0;
    if (si == sj) continue;
    double lo = outer.values[i], hi = outer.values[j];  // si at lo, sj at hi
    while (hi - lo > 1e-6 * std::max(std::abs(lo), std::abs(hi))) {
      const double mid = 0.5 * (lo + hi);
      (has_stable(mid) == si ? lo : hi) = mid;
    }
    out.push_back({0.5 * (lo + hi), outer.values[i], outer.values[j], sj});
  }
  const std::lock_guard<std::mutex> lock(limits_mutex);
  limits_done[key] = out;
  return out;
}

}  // namespace slipsweep
