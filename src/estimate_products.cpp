// Time estimates of `fixedpoints` and `boundaries` for `validate` (bench.hpp): a timed sample
// of the real work (atlas cells, whole rows), extrapolated to the sweep.
#include "bench.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <mutex>
#include <numeric>
#include <optional>
#include <thread>

#include "slipsweep/atlas.hpp"
#include "slipsweep/boundaries.hpp"
#include "slipsweep/fixedpoints.hpp"
#include "slipsweep/runner.hpp"
#include "boundaries_row.hpp"
#include "cpu_clock.hpp"

namespace slipsweep {

namespace {

double thread_cpu_seconds() { return cpu_seconds(CLOCK_THREAD_CPUTIME_ID); }
double process_cpu_seconds() { return cpu_seconds(CLOCK_PROCESS_CPUTIME_ID); }

double wall_seconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

/// Thread `part` of `parts` of a walk (N/2 + i s) mod N over the cells, s near N / golden ratio
/// and coprime to N; hands out cells until its thread's CPU time passes the budget (at least
/// 2 lanes' worth of cells first, so that the batch engine runs full).
class AtlasSample final : public FixedPointQueue {
 public:
  AtlasSample(const Sweep& grid, double budget, std::size_t part, std::size_t parts)
      : grid_(grid), n_(grid.cell_count()), budget_(budget) {
    std::size_t s = std::max<std::size_t>(1, static_cast<std::size_t>(0.6180339887498949 * double(n_)));
    while (s > 1 && std::gcd(s, n_) != 1) --s;
    cell_ = (n_ / 2 + (part % n_) * s % n_) % n_;
    stride_ = std::max<std::size_t>(1, (parts % n_) * s % n_);
  }
  bool next(std::size_t& id, ModelParams& params) override {
    if (cpu0_ < 0) cpu0_ = thread_cpu_seconds();
    if (handed_ >= n_ || (handed_ >= 32 && thread_cpu_seconds() - cpu0_ > budget_)) return false;
    id = handed_++;
    params = grid_.cell_params(cell_);
    cell_ = (cell_ + stride_) % n_;
    return true;
  }
  void done(std::size_t, const FixedPointResult&) override { ++finished; }
  std::size_t finished = 0;
  double cpu() const { return thread_cpu_seconds() - cpu0_; }

 private:
  const Sweep& grid_;
  std::size_t n_, cell_ = 0, stride_ = 1, handed_ = 0;
  double budget_, cpu0_ = -1;
};

}  // namespace

ProductTimeEstimate estimate_atlas_time(const Sweep& sweep, int threads, double budget_cpu_seconds) {
  const AtlasSetup setup = atlas_setup(sweep);
  const Sweep& grid = setup.grid;
  ProductTimeEstimate est;
  est.threads = threads > 0 ? threads : default_threads();
  const std::size_t parts = static_cast<std::size_t>(std::max(1, std::min(est.threads, default_threads())));
  std::vector<AtlasSample> queues;
  for (std::size_t t = 0; t < parts; ++t) queues.emplace_back(grid, budget_cpu_seconds, t, parts);
  std::vector<double> cpu(parts, 0.0);
  const double w0 = wall_seconds();
  std::vector<std::thread> pool;
  for (std::size_t t = 0; t < parts; ++t)
    pool.emplace_back([&, t] {
      find_fixed_points(grid.options, grid.fixed_points, queues[t], true);
      cpu[t] = queues[t].cpu();
    });
  for (std::thread& th : pool) th.join();
  const double wall = wall_seconds() - w0;
  double cpu_sum = 0, cells = 0;
  for (std::size_t t = 0; t < parts; ++t) cpu_sum += cpu[t], cells += double(queues[t].finished);
  est.sampled = static_cast<std::size_t>(cells);
  const double per_cell = cpu_sum / std::max(cells, 1.0);
  est.idle_seconds = per_cell * double(grid.cell_count()) / double(est.threads);
  est.seconds = est.idle_seconds * std::max(1.0, wall / (cpu_sum / double(parts)));
  return est;
}

ProductTimeEstimate estimate_boundaries_time(const Sweep& sweep, int threads, double budget_cpu_seconds) {
  ProductTimeEstimate est;
  est.threads = threads > 0 ? threads : default_threads();
  std::optional<BoundarySetup> setup;
  try {
    setup.emplace(boundaries_setup(sweep));
  } catch (const InputError&) {  // no estimate for a sweep the command refuses (a mixed row, ...)
    return est;
  }
  const Sweep& grid = setup->grid;
  const std::size_t n = grid.axes.back().values.size(), rows = grid.cell_count() / n;
  // the rows to sample: first, last, middle, the quarters, then a walk (N/2 + i s) mod N with s
  // near N / golden ratio and coprime to N over the others, until the CPU budget is spent
  std::vector<std::size_t> order{0, rows - 1, rows / 2, rows / 4, 3 * rows / 4};
  std::size_t step = std::max<std::size_t>(1, static_cast<std::size_t>(0.6180339887498949 * double(rows)));
  while (step > 1 && std::gcd(step, rows) != 1) --step;
  for (std::size_t i = 0, r = rows / 2; i < std::min<std::size_t>(rows, 256); ++i, r = (r + step) % rows) order.push_back(r);
  std::vector<std::size_t> picked;
  for (std::size_t r : order)
    if (std::find(picked.begin(), picked.end(), r) == picked.end()) picked.push_back(r);
  // the rows solved as the command solves them (solve_rows_batch: batch-engine schedulers on
  // min(threads, cores) threads drawing rows as their lanes idle) until the budget is spent, and
  // at least kMinRowsPerThread rows per thread: the last rows' continuations run on nearly empty
  // lanes, a cost the command spreads over all of its rows; wall over CPU time per thread is the
  // share of a core each of its threads gets now
  constexpr std::size_t kMinRowsPerThread = 4;
  const std::size_t parts = std::min(picked.size(), static_cast<std::size_t>(std::max(1, std::min(est.threads, default_threads()))));
  std::vector<std::pair<std::size_t, bool>> has_stable;
  std::mutex mutex;
  const double w0 = wall_seconds(), c0 = process_cpu_seconds();
  try {
    solve_rows_batch(
        *setup, picked, int(parts),
        [&](std::size_t i, RowBoundaries&& b) {
          const std::lock_guard<std::mutex> lock(mutex);
          has_stable.emplace_back(picked[i], !b.stable.empty());
        },
        [&](std::size_t i) { return i >= kMinRowsPerThread * parts && process_cpu_seconds() - c0 > budget_cpu_seconds; });
  } catch (const std::exception&) {  // no estimate when a row fails (the command reports it)
    return est;
  }
  const double wall = wall_seconds() - w0, cpu = process_cpu_seconds() - c0;
  est.sampled = has_stable.size();
  const double per_row = cpu / double(std::max<std::size_t>(1, est.sampled));
  double limits = 0;
  if (grid.axes.size() == 2) {
    std::sort(has_stable.begin(), has_stable.end());
    for (std::size_t i = 0; i + 1 < has_stable.size(); ++i) limits += has_stable[i].second != has_stable[i + 1].second;
  }
  const double parallel = double(std::min<std::size_t>(rows, static_cast<std::size_t>(est.threads)));
  // whole rows per thread; an existence limit: 20 trial rows one after the other, the seeds of
  // each (nearly all of its cost) on every thread
  const double trial = 0.1 + 0.9 / double(std::max(1, est.threads));
  est.idle_seconds = per_row * (std::ceil(double(rows) / parallel) + 20.0 * limits * trial);
  est.seconds = est.idle_seconds * std::max(1.0, wall / std::max(cpu / double(parts), 1e-9));
  return est;
}

}  // namespace slipsweep
