// Library-level checks of the command line's pieces: exceptions inside the parallel runner,
// the benchmark's result comparison and JSON, traces against the sweep engine, and the
// run-time estimate against a measured run.
#include <time.h>

#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <mutex>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <vector>

#include "../src/bench.hpp"
#include "slipsweep/engine.hpp"
#include "slipsweep/output.hpp"
#include "slipsweep/runner.hpp"
#include "slipsweep/trace.hpp"
#include "support/sweeps.hpp"

using namespace slipsweep;

namespace {

double thread_cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
}

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

/// Runs the units `todo` (with one bogus unit of `bogus_cells` cells after the first) and
/// checks every unit the sink received against the scalar engine.
void run_with_bogus_unit(EngineKind engine, std::size_t bogus_cells) {
  Sweep sweep = test::passive_plane(8, 8);
  sweep.options.classify.max_strides = 20;
  ChunkLayout layout = chunk_layout(sweep.shape(), 16);
  REQUIRE(layout.units.size() == 4);
  layout.units.push_back({0, bogus_cells});  // opening it allocates bogus_cells results
  const std::vector<std::size_t> todo{0, 4, 1, 2, 3};
  std::mutex m;
  std::vector<std::size_t> received;
  const auto sink = [&](std::size_t unit, std::span<const RunResult> results) {
    const std::lock_guard<std::mutex> lock(m);  // run_units calls one at a time; checked anyway
    received.push_back(unit);
    REQUIRE(unit < 4);
    const WorkUnit& u = layout.units[unit];
    REQUIRE(results.size() == u.end - u.begin);
    for (std::size_t i = 0; i < results.size(); ++i)
      REQUIRE(identical(results[i], simulate(sweep.cell_params(u.begin + i), sweep.options)));
  };
  for (const int threads : {1, 2}) {
    received.clear();
    INFO("threads " << threads);
    // An exception outside the sink inside the OpenMP region is std::terminate unless the
    // runner catches it there: here it must reach the caller.
    try {
      run_units(sweep, engine, threads, layout, todo, [] { return false; }, sink);
      FAIL("no exception");
    } catch (const std::length_error&) {
      CHECK(bogus_cells > std::vector<RunResult>().max_size());
    } catch (const std::bad_alloc&) {
      CHECK(bogus_cells <= std::vector<RunResult>().max_size());
    }
    // The thread that failed stops; units are never delivered twice.
    std::sort(received.begin(), received.end());
    CHECK(std::adjacent_find(received.begin(), received.end()) == received.end());
  }
}

}  // namespace

TEST_CASE("run_units: an exception while a unit is opened reaches the caller", "[runner]") {
  // vector::resize beyond max_size throws length_error before any allocation.
  for (const EngineKind e : {EngineKind::batch, EngineKind::scalar}) run_with_bogus_unit(e, SIZE_MAX);
#if !defined(__SANITIZE_ADDRESS__)
  // 2^50 results (45 PB): below max_size, so operator new itself fails with bad_alloc.
  for (const EngineKind e : {EngineKind::batch, EngineKind::scalar}) run_with_bogus_unit(e, std::size_t(1) << 50);
#endif
}

TEST_CASE("run_units: a failing sink stops the run and is rethrown", "[runner]") {
  Sweep sweep = test::passive_plane(8, 8);
  sweep.options.classify.max_strides = 20;
  const ChunkLayout layout = chunk_layout(sweep.shape(), 8);
  std::vector<std::size_t> todo(layout.units.size());
  for (std::size_t u = 0; u < todo.size(); ++u) todo[u] = u;
  int calls = 0;
  const auto sink = [&](std::size_t, std::span<const RunResult>) {
    if (++calls == 2) throw RuntimeError("disk full");
  };
  REQUIRE_THROWS_WITH(run_units(sweep, EngineKind::batch, 2, layout, todo, [] { return false; }, sink), "disk full");
  CHECK(calls == 2);  // no sink call after the failure
}

TEST_CASE("identical() compares every member, doubles bit for bit", "[bench]") {
  RunResult a;
  a.outcome = Outcome::periodic;
  a.reason = Reason::periodic;
  a.period = 2;
  a.strides = 17;
  a.apex_height = 0.93;
  a.apex_speed = 5.3;
  a.steps = 123456;
  CHECK(identical(a, a));
  const std::vector<void (*)(RunResult&)> changes{
      [](RunResult& r) { r.outcome = Outcome::fall; },
      [](RunResult& r) { r.reason = Reason::budget; },
      [](RunResult& r) { r.period = 1; },
      [](RunResult& r) { r.strides = 18; },
      [](RunResult& r) { r.apex_height = std::nextafter(r.apex_height, 1.0); },
      [](RunResult& r) { r.apex_speed = std::nextafter(r.apex_speed, 6.0); },
      [](RunResult& r) { r.steps = 123457; },
  };
  for (std::size_t i = 0; i < changes.size(); ++i) {
    RunResult b = a;
    changes[i](b);
    INFO("change " << i);
    CHECK_FALSE(identical(a, b));
    CHECK_FALSE(identical(b, a));
  }
  RunResult n = a, m = a;
  n.apex_speed = m.apex_speed = std::nan("");
  CHECK(identical(n, m));  // the same NaN
  m.apex_height = -0.0, n.apex_height = 0.0;
  CHECK_FALSE(identical(n, m));  // equal as numbers, not as bits
}

TEST_CASE("bench JSON: any string round-trips, runs/s is null for the kernel", "[bench]") {
  BenchReport r;
  r.sweep_path = "dir/we\"ird\\name\n\x01.json";
  r.cpu = "CPU \xff model";  // not UTF-8
  r.compiler = "g++ 12.2.0";
  r.flags = "-O3 -DX=\"y\"";
  r.cells = 16;
  r.simd_doubles = 8;
  r.lanes = 16;
  r.rounds = 3;
  r.rows = {{"bare stance kernel", 1, 0.5, 0, 1000}, {"batch engine", 2, 0.25, 16, 400}};
  r.identical = true;
  const std::string path = "bench_json_test.json";
  write_bench_json(path, r);
  std::ifstream in(path);
  const nlohmann::json j = nlohmann::json::parse(in);
  CHECK(j["sweep"] == r.sweep_path);
  CHECK(j["flags"] == r.flags);
  CHECK(j["cpu"] == "CPU \xef\xbf\xbd model");  // the bad byte replaced by U+FFFD
  CHECK(j["cells"] == 16);
  CHECK(j["identical"] == true);
  REQUIRE(j["rows"].size() == 2);
  CHECK(j["rows"][0]["runs_per_s"].is_null());
  CHECK(j["rows"][0]["rk4_steps_per_s"] == 2000.0);
  CHECK(j["rows"][1]["runs_per_s"] == 64.0);
  CHECK(j["rows"][1]["threads"] == 2);
  std::remove(path.c_str());
  CHECK_THROWS_AS(write_bench_json("no/such/dir/x.json", r), RuntimeError);
}

TEST_CASE("trace: the recorded strides are capped, the result is the cell's own", "[trace]") {
  Sweep sweep = test::passive_plane(7, 6);
  sweep.options.classify.max_strides = 60;
  std::size_t cut = 0;
  for (std::size_t cell = 0; cell < sweep.cell_count(); ++cell) {
    const ModelParams p = sweep.cell_params(cell);
    const RunResult ref = simulate(p, sweep.options);
    for (const bool samples : {true, false}) {
      TraceOptions o;
      o.strides = 3;
      o.samples = samples;
      const Trace t = trace_run(p, sweep.options, o);
      INFO("cell " << cell << " samples " << samples);
      REQUIRE(identical(t.result, ref));
      CHECK(t.strides_recorded == std::min<std::uint32_t>(3, ref.strides));
      CHECK(t.apexes.size() <= 4);
      CHECK(samples == !t.samples.empty());
      cut += ref.strides > 3;
      // Uncapped: the last apex recorded is the one the run ended with.
      const Trace full = trace_run(p, sweep.options, TraceOptions{2e-3, 0, false});
      REQUIRE(identical(full.result, ref));
      if (ref.reason != Reason::no_start) {
        REQUIRE(!full.apexes.empty());
        CHECK(same_bits(full.apexes.back().height, ref.apex_height));
        CHECK(same_bits(full.apexes.back().speed, ref.apex_speed));
        for (std::size_t i = 0; i < full.apexes.size(); ++i) CHECK(full.apexes[i].index == i);
      }
    }
  }
  CHECK(cut > 10);  // the cap cut many runs
}

TEST_CASE("trace: apex energy is conserved without damper and torque, lost with a damper", "[trace]") {
  ModelParams p;  // k = 20 kN/m, gamma_td = 22 deg, E = 1860 J: a periodic run
  RunOptions o;
  const Trace t = trace_run(p, o, TraceOptions{2e-3, 0, false});
  REQUIRE(t.result.outcome == Outcome::periodic);
  REQUIRE(t.apexes.size() > 10);
  for (const ApexRecord& a : t.apexes) CHECK(std::abs(a.energy - p.energy) < 1e-9 * p.energy);
  p.c = 20;  // a damper only takes energy out, at every stance
  const Trace d = trace_run(p, o, TraceOptions{2e-3, 0, false});
  REQUIRE(d.apexes.size() > 2);
  for (std::size_t i = 1; i < d.apexes.size(); ++i) CHECK(d.apexes[i].energy < d.apexes[i - 1].energy);
}

TEST_CASE("trace: flight sample times are i * flight_dt, the sample count is bounded", "[trace]") {
  const ModelParams p;
  const RunOptions o;
  const double dt = 1e-3;
  const Trace t = trace_run(p, o, TraceOptions{dt, 1, true});
  const double y_td = p.l0 * std::cos(p.gamma_td);
  const double t_fall = std::sqrt(2 * (p.apex_height - y_td) / p.g);
  // The first flight: samples at exactly 0, dt, 2 dt, ... below t_fall, then the touchdown.
  std::size_t i = 0;
  for (; i < t.samples.size() && t.samples[i].phase == 0; ++i) CHECK(t.samples[i].t == double(i) * dt);
  CHECK(i == std::size_t(std::ceil(t_fall / dt)));
  CHECK(t.samples[i].t == t_fall);
  // Bad or excessive flight_dt, and a trace beyond max_samples, are refused.
  for (const double bad : {0.0, -1e-3, std::nan(""), std::numeric_limits<double>::infinity(), 1e-12})
    CHECK_THROWS_AS(trace_run(p, o, TraceOptions{bad, 0, true}), InputError);
  TraceOptions small{dt, 0, true, 1000};
  CHECK_THROWS_WITH(trace_run(p, o, small), Catch::Contains("more than 1000 samples") && Catch::Contains("--apexes"));
  small.samples = false;  // apexes only: no sample cap
  CHECK(trace_run(p, o, small).apexes.size() == t.result.strides + 1);
}

TEST_CASE("run-time estimate: within 1.5x of a measured run, bounded for pathological sweeps", "[estimate]") {
  const Sweep sweep = load_sweep(std::string(SLIPSWEEP_SOURCE_DIR) + "/sweeps/quickstart.json");
  // CPU time of the calling thread (a one-thread OpenMP region runs on it): the figure the
  // estimate predicts, independent of other processes on the machine.
  std::vector<RunResult> out(sweep.cell_count());
  double best = 1e300;
  for (int i = 0; i < 2; ++i) {
    const double c0 = thread_cpu_seconds();
    run_cells_parallel(sweep, EngineKind::batch, 1, out.data());
    best = std::min(best, thread_cpu_seconds() - c0);
  }
  const RunTimeEstimate est = estimate_run_time(sweep, 1);
  INFO("estimated " << est.idle_seconds << " s, measured " << best << " s");
  CHECK(est.threads == 1);
  CHECK_FALSE(est.upper_bound);
  CHECK(est.idle_seconds < 1.5 * best);
  CHECK(est.idle_seconds > best / 1.5);
  CHECK(est.load_factor >= 1);
  CHECK(est.seconds == est.idle_seconds * est.load_factor);
  CHECK(estimate_run_time(sweep, 4).idle_seconds < est.idle_seconds / 2);

  // A tiny dt: the sample runs coarser and scales back (cheap, and about 1e4 x the dt = 1e-5 figure).
  Sweep fine = test::passive_plane(8, 8);
  fine.options.integrator.dt = 1e-5;
  const double coarse = estimate_run_time(fine, 1).idle_seconds;
  fine.options.integrator.dt = 1e-9;
  const double c0 = thread_cpu_seconds();
  const RunTimeEstimate tiny = estimate_run_time(fine, 1);
  CHECK(thread_cpu_seconds() - c0 < 3.0);
  CHECK(tiny.coarsened > 1000);
  CHECK(tiny.idle_seconds / coarse > 1e4 / 3);
  CHECK(tiny.idle_seconds / coarse < 1e4 * 3);
  // A huge stride budget: finite, flagged as an upper bound, no overflow on the way.
  fine.options.classify.max_strides = std::numeric_limits<std::uint32_t>::max();
  fine.options.classify.periodic_tol = 0;  // no run ends as periodic: the stable ones hit the cap
  const RunTimeEstimate huge = estimate_run_time(fine, 1);
  CHECK(std::isfinite(huge.seconds));
  CHECK(huge.upper_bound);
  CHECK(huge.run_class == "days (upper bound)");
}
