#include "bench.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <numbers>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <span>
#include <sstream>
#include <vector>

#include "slipsweep/atlas.hpp"
#include "slipsweep/boundaries.hpp"
#include "slipsweep/batch.hpp"
#include "slipsweep/engine.hpp"
#include "slipsweep/fixedpoints.hpp"
#include "slipsweep/output.hpp"
#include "slipsweep/runner.hpp"

namespace slipsweep {
namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }


/// Every row is the best of `kRounds` measurements, taken in interleaved rounds (kernel,
/// scalar 1 thread, scalar all, batch 1 thread, batch all; then again), so that a burst of
/// load from other tenants of a shared machine does not hit all repeats of one row.
constexpr int kRounds = 3;

/// One run of the whole workload: seconds, with the results in `out`.
double time_engine(const Sweep& sweep, EngineKind engine, int threads, std::vector<RunResult>& out) {
  out.assign(sweep.cell_count(), RunResult{});
  const auto t0 = Clock::now();
  run_cells_parallel(sweep, engine, threads, out.data());
  return seconds_since(t0);
}

/// The ceilings: RK4 stance steps with no events and no branches, on 1 or on all threads
/// (each thread the same work). `sqrt_kernel` false: stance_kernel, the batch engine's own
/// passive stance on one batch of lanes; true: sqrt_stance_kernel, the other algorithm
/// (square root per evaluation, 16 blocks of 64 lanes per thread).
struct Kernel {
  bool sqrt_kernel;
  StanceCoeffs<Lanes> coeffs;
  StanceState<Lanes> state;
  double dt, k_m, l0, g;
  static constexpr int kBlocks = 16;
  std::uint64_t steps = 1 << 10;
  std::vector<double> checksum;

  Kernel(const Sweep& sweep, bool sqrt) : sqrt_kernel(sqrt), dt(sweep.options.integrator.dt) {
    const ModelParams p = sweep.cell_params(sweep.cell_count() / 2);
    coeffs = broadcast(stance_coeffs(p));
    k_m = p.k / p.m, l0 = p.l0, g = p.g;
    state = broadcast(stance_state(touchdown_offset(p), touchdown_height(p), 5.0, -1.0));
    for (int l = 0; l < kLanes; ++l) state.vx[l] += 1e-3 * l;  // distinct lanes
    while (time(1) < 0.3) steps *= 2;  // one measurement lasts at least 0.3 s
  }
  std::uint64_t lane_steps(int threads) const {
    return (sqrt_kernel ? steps / 64 * kBlocks * 64 : steps * kLanes) * std::uint64_t(threads);
  }
  double time(int threads) {
    checksum.resize(std::size_t(threads));
    const auto t0 = Clock::now();
    run_on_threads(threads, [&](int t) {
      checksum[std::size_t(t)] = sqrt_kernel ? sqrt_stance_kernel(k_m, l0, g, dt, steps / 64, kBlocks)
                                             : stance_kernel(coeffs, state, dt, steps);
    });
    return seconds_since(t0);
  }
};

/// The workload's grid for the atlas row: every axis thinned to at most 32 of its values
/// (every s-th), so the atlas (about 150 strides per cell) takes about as long as a round of
/// the other rows; an apex_height axis is dropped (it does not change the map).
Sweep atlas_workload(const Sweep& sweep) {
  bool dropped = false;
  Sweep grid = atlas_sweep(sweep, dropped);
  for (Axis& a : grid.axes) {
    const std::size_t step = (a.values.size() + 31) / 32;
    std::vector<double> kept;
    for (std::size_t j = 0; j < a.values.size(); j += step) kept.push_back(a.values[j]);
    a.values = kept;
  }
  return grid;
}

/// One atlas of `grid` on `threads` threads: seconds, with the results in `out`.
double time_atlas(const Sweep& grid, int threads, std::vector<FixedPointResult>& out) {
  out.assign(grid.cell_count(), FixedPointResult{});
  const ChunkLayout layout = chunk_layout(grid.shape(), default_chunk_target(grid.cell_count()));
  std::vector<std::size_t> todo(layout.units.size());
  for (std::size_t u = 0; u < todo.size(); ++u) todo[u] = u;
  const auto t0 = Clock::now();
  run_atlas_units(grid, threads, layout, todo, [] { return false; },
                  [&](std::size_t unit, std::span<const FixedPointResult> r) {
                    std::copy(r.begin(), r.end(), out.begin() + std::ptrdiff_t(layout.units[unit].begin));
                  });
  return seconds_since(t0);
}

bool same_atlas(const std::vector<FixedPointResult>& a, const std::vector<FixedPointResult>& b) {
  if (a.size() != b.size()) return false;
  const auto bits = [](double x, double y) { return std::memcmp(&x, &y, sizeof x) == 0; };
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (a[i].steps != b[i].steps || a[i].found != b[i].found || a[i].points.size() != b[i].points.size()) return false;
    for (std::size_t j = 0; j < a[i].points.size(); ++j) {
      const FixedPoint &p = a[i].points[j], &q = b[i].points[j];
      if (!bits(p.apex_height, q.apex_height) || !bits(p.apex_speed, q.apex_speed) ||
          !bits(p.multiplier[0].real(), q.multiplier[0].real()) || !bits(p.multiplier[1].real(), q.multiplier[1].real()) ||
          !bits(p.multiplier[0].imag(), q.multiplier[0].imag()) || !bits(p.multiplier[1].imag(), q.multiplier[1].imag()))
        return false;
    }
  }
  return true;
}

bool same_results(const std::vector<RunResult>& a, const std::vector<RunResult>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (!identical(a[i], b[i])) return false;
  return true;
}

std::string compiler() {
  std::ostringstream s;
#if defined(__clang__)
  s << "clang " << __clang_major__ << "." << __clang_minor__;
#elif defined(__GNUC__)
  s << "g++ " << __GNUC__ << "." << __GNUC_MINOR__ << "." << __GNUC_PATCHLEVEL__;
#endif
  return s.str();
}

std::string cpu_model() {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("model name", 0) == 0) return line.substr(line.find(':') + 2);
  return "unknown";
}

}  // namespace


std::string default_bench_sweep() {
  namespace fs = std::filesystem;
  std::vector<fs::path> places;
#ifdef SLIPSWEEP_SOURCE_DIR
  places.push_back(fs::path(SLIPSWEEP_SOURCE_DIR) / "sweeps" / "bench.json");
#endif
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    places.push_back(exe.parent_path() / "sweeps" / "bench.json");
    places.push_back(exe.parent_path().parent_path() / "sweeps" / "bench.json");
  }
  std::string looked;
  for (const fs::path& p : places) {
    if (fs::is_regular_file(p, ec)) return p.string();
    looked += (looked.empty() ? "" : ", ") + p.string();
  }
  throw InputError("bench: the default workload sweeps/bench.json is not at " + looked +
                   "; give one with --sweep FILE");
}

int run_bench(const BenchOptions& options) {
  const std::string sweep_path = options.sweep_path.empty() ? default_bench_sweep() : options.sweep_path;
  const Sweep sweep = load_sweep(sweep_path);
  const int all = options.threads > 0 ? options.threads : default_threads();
  BenchReport report;
  report.sweep_path = sweep_path;
  report.cells = sweep.cell_count();
  report.cpu = cpu_model();
  report.compiler = compiler();
  report.flags = SLIPSWEEP_CXX_FLAGS;
  report.simd_doubles = kSimdWidth;
  report.lanes = kLanes;
  report.rounds = kRounds;
  std::printf("slipsweep bench: %s, %zu cells, dt %g s\n", sweep_path.c_str(), sweep.cell_count(),
              sweep.options.integrator.dt);
  std::printf("CPU %s, %d threads, SIMD %d doubles, %d lanes per batch, %s, flags %s\n", report.cpu.c_str(), all,
              kSimdWidth, kLanes, report.compiler.c_str(), report.flags.c_str());
  std::fflush(stdout);

  std::vector<BenchRow>& rows = report.rows;
  rows.resize(5);
  Kernel kernel(sweep, false), roof(sweep, true);
  // The ceilings: the engine's passive kernel and the square-root kernel, 1 and all threads.
  std::vector<BenchRow>& ceilings = report.ceilings;
  ceilings.resize(4);
  Kernel* const ceiling_kernel[] = {&kernel, &kernel, &roof, &roof};
  const int ceiling_threads[] = {1, all, 1, all};
  const EngineKind engines[] = {EngineKind::scalar, EngineKind::scalar, EngineKind::batch, EngineKind::batch};
  const int threads[] = {1, all, 1, all};
  std::vector<RunResult> reference, other;
  const Sweep atlas_grid = atlas_workload(sweep);
  std::vector<FixedPointResult> atlas_reference, atlas_other;
  bool identical = true;
  for (int round = 0; round < kRounds; ++round) {
    for (int i = 0; i < 4; ++i) {
      const double t = ceiling_kernel[i]->time(ceiling_threads[i]);
      const char* name = ceiling_kernel[i] == &kernel ? "passive kernel" : "sqrt kernel";
      BenchRow& c = ceilings[i];
      c = {name, ceiling_threads[i], round == 0 ? t : std::min(c.seconds, t), 0,
           ceiling_kernel[i]->lane_steps(ceiling_threads[i])};
    }
    rows[0] = ceilings[0];
    rows[0].name = "bare stance kernel";
    for (int i = 0; i < 4; ++i) {
      // Every row is compared, every member of every cell, with the first (scalar, 1 thread).
      std::vector<RunResult>& out = round == 0 && i == 0 ? reference : other;
      const double seconds = time_engine(sweep, engines[i], threads[i], out);
      BenchRow& m = rows[i + 1];
      if (round == 0) {
        m = {engines[i] == EngineKind::batch ? "batch engine" : "scalar engine", threads[i], seconds, out.size(), 0};
        for (const RunResult& r : out) m.steps += r.steps;
      }
      m.seconds = std::min(m.seconds, seconds);
      if (&out != &reference) identical = identical && same_results(reference, out);
    }
    // The atlas on the thinned grid, batched strides, at 1 thread (the reference) and all.
    for (int i = 0; i < 2; ++i) {
      std::vector<FixedPointResult>& out = round == 0 && i == 0 ? atlas_reference : atlas_other;
      const int t = i == 0 ? 1 : all;
      const double seconds = time_atlas(atlas_grid, t, out);
      if (rows.size() < 7) rows.resize(7);
      BenchRow& m = rows[5 + i];
      if (round == 0) {
        m = {"atlas (fixedpoints)", t, seconds, out.size(), 0};
        for (const FixedPointResult& r : out) m.steps += r.steps;
      }
      m.seconds = std::min(m.seconds, seconds);
      if (&out != &atlas_reference) identical = identical && same_atlas(atlas_reference, out);
    }
  }
  // Boundaries along the last axis of the thinned grid (its rows side by side), once.
  try {
    const Clock::time_point t0 = Clock::now();
    const BoundaryResult b = find_boundaries(atlas_grid, BoundaryOptions{all, true});
    BenchRow m{"boundaries", all, seconds_since(t0), b.rows.size(), 0};  // runs/s = rows/s
    for (const RowBoundaries& row : b.rows) m.steps += row.steps;
    rows.push_back(m);
  } catch (const InputError& e) {  // a workload with damped or torqued cells
    std::printf("no boundaries row: %s\n", e.what());
  }
  for (const Kernel* k : {&kernel, &roof})
    for (double c : k->checksum)
      if (c == 0.125) std::printf(" ");  // keep the kernels' results alive

  const auto runs_per_s = [](const BenchRow& m) { return double(m.runs) / m.seconds; };
  const auto steps_per_s = [](const BenchRow& m) { return double(m.steps) / m.seconds; };
  std::printf("\n%-20s %7s %10s %12s %14s   (best of %d)\n", "", "threads", "seconds", "runs/s",
              "RK4 steps/s", kRounds);
  for (const BenchRow& m : rows) {
    char runs[32] = "-";  // runs/s does not apply to the bare kernel
    if (m.runs) std::snprintf(runs, sizeof runs, "%.1f", runs_per_s(m));
    std::printf("%-20s %7d %10.3f %12s %14.4g\n", m.name.c_str(), m.threads, m.seconds, runs, steps_per_s(m));
  }
  std::printf("\nceilings (lane-steps/s, no events):\n");
  for (const BenchRow& m : ceilings)
    std::printf("%-20s %7d %10.3f %12s %14.4g\n", m.name.c_str(), m.threads, m.seconds, "-", steps_per_s(m));
  report.batch_fraction_of_kernel = steps_per_s(rows[3]) / steps_per_s(rows[0]);
  report.batch_fraction_of_kernel_all = steps_per_s(rows[4]) / steps_per_s(ceilings[1]);
  report.batch_fraction_of_sqrt_kernel = steps_per_s(rows[4]) / steps_per_s(ceilings[3]);
  report.batch_speedup_over_scalar = runs_per_s(rows[3]) / runs_per_s(rows[1]);
  report.batch_thread_scaling = runs_per_s(rows[4]) / runs_per_s(rows[3]);
  report.scalar_thread_scaling = runs_per_s(rows[2]) / runs_per_s(rows[1]);
  report.identical = identical;
  report.atlas_cells = atlas_grid.cell_count();
  report.atlas_fraction_of_batch = steps_per_s(rows[6]) / steps_per_s(rows[4]);
  report.atlas_fraction_of_batch_1 = steps_per_s(rows[5]) / steps_per_s(rows[3]);
  std::printf("\nbatch engine, 1 thread: %.0f%% of the passive kernel's steps/s\n",
              100.0 * report.batch_fraction_of_kernel);
  std::printf("batch engine, %d threads: %.0f%% of the passive kernel's, %.0f%% of the sqrt kernel's steps/s (%d threads)\n",
              all, 100.0 * report.batch_fraction_of_kernel_all, 100.0 * report.batch_fraction_of_sqrt_kernel, all);
  std::printf("batch over scalar, 1 thread: %.2fx\n", report.batch_speedup_over_scalar);
  std::printf("thread scaling 1 -> %d: batch %.2fx, scalar %.2fx, passive kernel %.2fx, sqrt kernel %.2fx\n", all,
              report.batch_thread_scaling, report.scalar_thread_scaling,
              steps_per_s(ceilings[1]) / steps_per_s(ceilings[0]), steps_per_s(ceilings[3]) / steps_per_s(ceilings[2]));
  std::printf("atlas (%zu cells of the same plane, runs/s = cells/s): %.0f%% of the batch engine's RK4 steps/s at "
              "1 thread, %.0f%% at %d threads\n",
              report.atlas_cells, 100.0 * report.atlas_fraction_of_batch_1, 100.0 * report.atlas_fraction_of_batch, all);
  std::printf("every cell identical across engines and thread counts (all fields, bit for bit): %s\n",
              identical ? "yes" : "NO");
  if (!options.json_path.empty()) write_bench_json(options.json_path, report);
  return identical ? 0 : 1;
}

namespace {

/// The sample of estimate_run_time: the cells (N/2 + i s) mod N, i = 0, 1, ..., with a
/// stride s near N / golden ratio and coprime to N, a low-discrepancy walk over the flat
/// grid that visits every cell once, shared out among threads; each thread's cells are
/// handed out in order until `max_cells` or until its finished ones have taken
/// `budget_steps` RK4 steps. Results are kept in hand-out order.
class SampleQueue final : public RunQueue {
 public:
  /// Thread `part` of `parts` takes the steps part, part + parts, ... of the walk.
  SampleQueue(const Sweep& sweep, std::size_t max_cells, double budget_steps, std::size_t part, std::size_t parts)
      : sweep_(sweep), cells_(sweep.cell_count()), max_cells_(max_cells), budget_(budget_steps) {
    std::size_t stride = std::max<std::size_t>(1, static_cast<std::size_t>(0.6180339887498949 * double(cells_)));
    while (stride > 1 && std::gcd(stride, cells_) != 1) --stride;
    // Positions modulo N (stride < N, parts small): no overflow.
    cell_ = (cells_ / 2 + (part % cells_) * stride % cells_) % cells_;
    stride_ = (parts % cells_) * stride % cells_;
    if (stride_ == 0) stride_ = stride;  // parts a multiple of N: a tiny grid, repeats are fine
  }
  bool next(std::size_t& id, ModelParams& params) override {
    if (results_.size() >= max_cells_ || steps_done_ >= budget_) return false;
    id = results_.size();
    results_.emplace_back();
    params = sweep_.cell_params(cell_);
    cell_ = (cell_ + stride_) % cells_;  // stride_ < cells_: no overflow
    return true;
  }
  void done(std::size_t id, const RunResult& result) override {
    results_[id] = result;
    steps_done_ += double(result.steps);
  }
  const std::vector<RunResult>& results() const { return results_; }

 private:
  const Sweep& sweep_;
  std::size_t cells_, max_cells_, stride_ = 1, cell_ = 0;
  double budget_, steps_done_ = 0;
  std::vector<RunResult> results_;
};

}  // namespace

RunTimeEstimate estimate_run_time(const Sweep& sweep, int threads, double budget_steps) {
  // The sweep's work is the sum of its cells' RK4 steps; the batch engine does it kLanes cells
  // at a time with every lane busy (a thread's lanes take the next cell as soon as one ends).
  // So: (1) run a sample of cells on the batch engine on one thread, timed; (2) replay the
  // sample's lane schedule from each cell's step count to get the step rate of busy lanes,
  // free of the sample's tail where few lanes are still running; (3) extrapolate the mean
  // steps per cell to the whole grid at that rate on `threads` threads; (4) scale by the
  // share of a core the sample got (its wall over its CPU time) for the machine's current load.
  // The sample is about kBudgetSteps (budget_steps) RK4 steps whatever the sweep: it ends once its finished
  // cells took that many. When max_strides strides of one cell per lane would exceed it (a
  // tiny dt), the sample runs at a coarser step dt f, its step counts scaled back by f (RK4
  // keeps the strides of a stance sampled by >= kMinStanceSteps steps nearly the same); when
  // that is not enough (a huge max_strides), runs are also cut at a stride cap and the cut
  // ones scaled up to max_strides (an upper bound then: such a run may end earlier).
  // Everything is computed in double and clamped before a conversion to an integer.
  const double kBudgetSteps = std::max(budget_steps, 1.0);
  constexpr double kMinStanceSteps = 64;
  constexpr std::size_t kMaxSampleCells = 1024;
  const std::size_t cells = sweep.cell_count();
  const ModelParams mid = sweep.cell_params(cells / 2);
  const double dt = sweep.options.integrator.dt;
  const double stance_steps = std::max(1.0, std::numbers::pi * std::sqrt(mid.m / mid.k) / dt);
  const double max_strides = sweep.options.classify.max_strides;
  const double want = double(kLanes) * max_strides * stance_steps / kBudgetSteps;
  const double coarsen = std::clamp(want, 1.0, std::max(1.0, stance_steps / kMinStanceSteps));
  const double sample_stance_steps = stance_steps / coarsen;
  const double cap =
      std::clamp(std::floor(kBudgetSteps / (double(kLanes) * sample_stance_steps)), 1.0, max_strides);
  RunOptions options = sweep.options;
  options.integrator.dt = dt * coarsen;
  options.classify.max_strides = static_cast<std::uint32_t>(cap);

  // The sample runs on `threads` threads at once, as the sweep will, each timed in its CPU
  // time (the machine's speed); wall over CPU time is the share of a core that other
  // processes leave each thread at the moment (the load factor).
  RunTimeEstimate est;
  est.threads = threads > 0 ? threads : default_threads();
  // (At most one sample thread per core: more threads than cores only share them.)
  const std::size_t parts = static_cast<std::size_t>(std::max(1, std::min(est.threads, default_threads())));
  std::vector<SampleQueue> queues;
  std::vector<RunQueue*> handles;
  queues.reserve(parts);
  for (std::size_t t = 0; t < parts; ++t)
    queues.emplace_back(sweep, std::max<std::size_t>(1, std::min(cells, kMaxSampleCells) / parts),
                        kBudgetSteps / double(parts), t, parts);
  for (SampleQueue& q : queues) handles.push_back(&q);
  const auto t0 = Clock::now();
  const std::vector<double> cpu = run_batch_threads(options, handles);
  const double wall = seconds_since(t0);

  // Per thread, replay the lanes: its cells in order, each to the lane that frees first; the
  // busiest lane's steps over the thread's CPU time is the step rate of a busy lane.
  double scaled_steps = 0, sample = 0, rate_sum = 0, cpu_sum = 0, overhead = 0;
  int rated = 0;
  bool capped = false;
  for (std::size_t t = 0; t < parts; ++t) {
    std::vector<double> lane(kLanes, 0.0);
    for (const RunResult& r : queues[t].results()) {
      const double steps = double(r.steps);  // at the sample's dt
      *std::min_element(lane.begin(), lane.end()) += steps;
      const bool cut = cap < max_strides && r.reason == Reason::budget;
      capped = capped || cut;
      scaled_steps += (cut ? steps * max_strides / cap : steps) * coarsen;  // at the sweep's dt
    }
    sample += double(queues[t].results().size());
    const double seconds = std::max(cpu[t], 1e-9);
    cpu_sum += seconds;
    const double makespan = *std::max_element(lane.begin(), lane.end());
    if (makespan > 0) rate_sum += makespan / seconds, ++rated;
    else overhead += seconds;
  }
  est.sampled_cells = static_cast<std::size_t>(sample);
  if (rated > 0) {
    const double lane_steps_per_s = rate_sum / rated;  // per lane, all lanes busy
    est.idle_seconds = scaled_steps / sample * double(cells) / (lane_steps_per_s * kLanes * est.threads);
  } else {  // every sampled run ended at its start apex: the sample's time is all overhead
    est.idle_seconds = overhead / sample * double(cells) / est.threads;
  }
  est.load_factor = std::max(1.0, wall / (cpu_sum / double(parts)));
  est.seconds = est.idle_seconds * est.load_factor;
  est.upper_bound = capped;
  est.coarsened = coarsen;
  est.run_class = est.idle_seconds < 60     ? "seconds"
                  : est.idle_seconds < 3600 ? "minutes"
                  : est.idle_seconds < 86400 ? "hours"
                                             : "days";
  if (capped) est.run_class += " (upper bound)";
  return est;
}

}  // namespace slipsweep
