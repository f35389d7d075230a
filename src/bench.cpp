#include "bench.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <vector>

#include "slipsweep/batch.hpp"
#include "slipsweep/engine.hpp"
#include "slipsweep/output.hpp"
#include "slipsweep/runner.hpp"

namespace slipsweep {
namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

struct Measurement {
  std::string name;
  int threads = 1;
  double seconds = 0;
  std::uint64_t runs = 0;
  std::uint64_t steps = 0;  // RK4 lane-steps
  double runs_per_s() const { return double(runs) / seconds; }
  double steps_per_s() const { return double(steps) / seconds; }
};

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

/// The ceiling: W-lane RK4 stance steps with no events and no branches, on one thread.
struct Kernel {
  StanceCoeffs<Lanes> coeffs;
  StanceState<Lanes> state;
  double dt;
  std::uint64_t steps = 1 << 16;
  double checksum = 0;

  explicit Kernel(const Sweep& sweep) : dt(sweep.options.integrator.dt) {
    const ModelParams p = sweep.cell_params(sweep.cell_count() / 2);
    coeffs = broadcast(stance_coeffs(p));
    state = broadcast(stance_state(-p.l0 * std::sin(p.gamma_td), p.l0 * std::cos(p.gamma_td), 5.0, -1.0));
    for (int l = 0; l < kLanes; ++l) state.vx[l] += 1e-3 * l;  // distinct lanes
    while (time() < 0.3) steps *= 2;  // one measurement lasts at least 0.3 s
  }
  double time() {
    const auto t0 = Clock::now();
    checksum += stance_kernel(coeffs, state, dt, steps);
    return seconds_since(t0);
  }
};

bool same_results(const std::vector<RunResult>& a, const std::vector<RunResult>& b) {
  for (std::size_t i = 0; i < a.size(); ++i)
    if (a[i].reason != b[i].reason || a[i].strides != b[i].strides || a[i].steps != b[i].steps ||
        std::memcmp(&a[i].apex_height, &b[i].apex_height, sizeof(double)) != 0)
      return false;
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

int run_bench(const BenchOptions& options) {
  const Sweep sweep = load_sweep(options.sweep_path);
  const int all = options.threads > 0 ? options.threads : default_threads();
  std::printf("slipsweep bench: %s, %zu cells, dt %g s\n", options.sweep_path.c_str(), sweep.cell_count(),
              sweep.options.integrator.dt);
  std::printf("CPU %s, %d threads, SIMD %d doubles, %d lanes per batch, %s, flags %s\n", cpu_model().c_str(), all,
              kSimdWidth, kLanes,
              compiler().c_str(), SLIPSWEEP_CXX_FLAGS);
  std::fflush(stdout);

  std::vector<Measurement> rows(5);
  Kernel kernel(sweep);
  const EngineKind engines[] = {EngineKind::scalar, EngineKind::scalar, EngineKind::batch, EngineKind::batch};
  const int threads[] = {1, all, 1, all};
  std::vector<RunResult> reference, other;
  bool identical = true;
  for (int round = 0; round < kRounds; ++round) {
    const double t = kernel.time();
    rows[0] = {"bare stance kernel", 1, round == 0 ? t : std::min(rows[0].seconds, t), 0, kernel.steps * kLanes};
    for (int i = 0; i < 4; ++i) {
      std::vector<RunResult>& out = i == 0 ? reference : other;
      const double seconds = time_engine(sweep, engines[i], threads[i], out);
      Measurement& m = rows[i + 1];
      if (round == 0) {
        m = {engines[i] == EngineKind::batch ? "batch engine" : "scalar engine", threads[i], seconds, out.size(), 0};
        for (const RunResult& r : out) m.steps += r.steps;
      }
      m.seconds = std::min(m.seconds, seconds);
      if (i > 0) identical = identical && same_results(reference, other);
    }
  }
  if (kernel.checksum == 0.125) std::printf(" ");  // keep the kernel's result alive

  std::printf("\n%-20s %7s %10s %12s %14s   (best of %d)\n", "", "threads", "seconds", "runs/s",
              "RK4 steps/s", kRounds);
  for (const Measurement& m : rows)
    std::printf("%-20s %7d %10.3f %12.1f %14.4g\n", m.name.c_str(), m.threads, m.seconds,
                m.runs ? m.runs_per_s() : 0.0, m.steps_per_s());
  const double ceiling = rows[0].steps_per_s();
  const double batch_of_ceiling = rows[3].steps_per_s() / ceiling;
  const double speedup = rows[3].runs_per_s() / rows[1].runs_per_s();
  const double scaling = rows[4].runs_per_s() / rows[3].runs_per_s();
  const double scalar_scaling = rows[2].runs_per_s() / rows[1].runs_per_s();
  std::printf("\nbatch engine, 1 thread: %.0f%% of the bare kernel's steps/s\n", 100.0 * batch_of_ceiling);
  std::printf("batch over scalar, 1 thread: %.2fx\n", speedup);
  std::printf("thread scaling 1 -> %d: batch %.2fx, scalar %.2fx\n", all, scaling, scalar_scaling);
  std::printf("every cell identical across engines and thread counts: %s\n", identical ? "yes" : "NO");

  if (!options.json_path.empty()) {
    std::ofstream out(options.json_path);
    out.precision(6);
    out << "{\"sweep\": \"" << options.sweep_path << "\", \"cells\": " << sweep.cell_count()
        << ", \"cpu\": \"" << cpu_model() << "\", \"simd_doubles\": " << kSimdWidth << ", \"lanes\": " << kLanes << ", \"compiler\": \"" << compiler()
        << "\", \"flags\": \"" << SLIPSWEEP_CXX_FLAGS << "\", \"rows\": [";
    for (std::size_t i = 0; i < rows.size(); ++i)
      out << (i ? ", " : "") << "{\"name\": \"" << rows[i].name << "\", \"threads\": " << rows[i].threads
          << ", \"seconds\": " << rows[i].seconds << ", \"runs\": " << rows[i].runs
          << ", \"rk4_steps\": " << rows[i].steps << "}";
    out << "], \"batch_fraction_of_kernel\": " << batch_of_ceiling << ", \"batch_speedup_over_scalar\": " << speedup
        << ", \"batch_thread_scaling\": " << scaling << ", \"identical\": " << (identical ? "true" : "false")
        << "}\n";
    if (!out) throw RuntimeError(options.json_path + ": cannot write");
  }
  return identical ? 0 : 1;
}

RunTimeEstimate estimate_run_time(const Sweep& sweep) {
  // Keep the sample to about kBudgetSteps RK4 steps even for pathological sweeps (a tiny dt,
  // a huge max_strides): fewer cells, then fewer strides per cell, scaled back up (an upper
  // bound then, since runs that end early would have ended early anyway).
  constexpr double kBudgetSteps = 2e7;
  const std::size_t cells = sweep.cell_count();
  const ModelParams mid = sweep.cell_params(cells / 2);
  const double stance_steps = std::numbers::pi * std::sqrt(mid.m / mid.k) / sweep.options.integrator.dt;
  const double strides = sweep.options.classify.max_strides;
  std::size_t sample = std::min<std::size_t>(cells, 64);
  sample = std::max<std::size_t>(1, std::min<std::size_t>(sample, kBudgetSteps / (strides * stance_steps)));
  RunOptions options = sweep.options;
  options.classify.max_strides =
      static_cast<std::uint32_t>(std::clamp(kBudgetSteps / (double(sample) * stance_steps), 1.0, strides));
  const double stride_scale = strides / options.classify.max_strides;

  std::vector<RunResult> out(sample);
  const auto t0 = Clock::now();
  // Cells spread over the grid by the golden-ratio sequence (an even stride would alias with
  // the grid's rows and sample one column only).
  const auto cell = [&](std::size_t i) {
    const double u = std::fmod(0.5 + double(i) * 0.6180339887498949, 1.0);
    return std::min(cells - 1, static_cast<std::size_t>(u * double(cells)));
  };
  run_batch(options, sample, [&](std::size_t i) { return sweep.cell_params(cell(i)); }, out.data());
  RunTimeEstimate est;
  est.threads = default_threads();
  est.sampled_cells = sample;
  est.seconds = seconds_since(t0) * stride_scale / double(sample) * double(cells) / est.threads;
  est.run_class = est.seconds < 60 ? "seconds" : est.seconds < 3600 ? "minutes" : est.seconds < 86400 ? "hours" : "days";
  if (stride_scale > 1.0) est.run_class += " (upper bound)";
  return est;
}

}  // namespace slipsweep
