// The batch (SIMD) engine against the scalar reference, cell by cell over whole sweeps.
#include <catch2/catch.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <span>
#include <vector>

#include "slipsweep/batch.hpp"
#include "slipsweep/engine.hpp"
#include "slipsweep/runner.hpp"
#include "support/reference.hpp"
#include "support/sweeps.hpp"

using namespace slipsweep;

namespace {
/// Periodic cells with gait quantities, of passive and of damped or torqued cells.
struct GaitCounts {
  std::size_t passive = 0, general = 0;
};

GaitCounts require_same_as_scalar(const Sweep& sweep) {
  std::size_t gait_passive = 0, gait_general = 0;
  const std::size_t n = sweep.cell_count();
  std::vector<RunResult> batch(n);
  run_cells_batch(sweep, 0, n, batch.data());
  std::array<std::size_t, 4> counts{};
  for (std::size_t i = 0; i < n; ++i) {
    const RunResult scalar = simulate(sweep.cell_params(i), sweep.options);
    const RunResult& b = batch[i];
    INFO("cell " << i);
    REQUIRE(b.outcome == scalar.outcome);
    REQUIRE(b.reason == scalar.reason);
    REQUIRE(b.period == scalar.period);
    REQUIRE(b.strides == scalar.strides);
    REQUIRE(b.steps == scalar.steps);
    // The same arithmetic in every lane: bit-identical apexes (NaN included).
    REQUIRE(std::memcmp(&b.apex_height, &scalar.apex_height, sizeof(double)) == 0);
    REQUIRE(std::memcmp(&b.apex_speed, &scalar.apex_speed, sizeof(double)) == 0);
    // Every other field too, the gait quantities included, bit for bit.
    for_each_field([&](const FieldInfo& info, auto access) {
      INFO("field " << info.name);
      const auto x = access.get(b), y = access.get(scalar);
      REQUIRE(std::memcmp(&x, &y, sizeof x) == 0);
    });
    ++counts[static_cast<std::size_t>(b.outcome)];
    const ModelParams p = sweep.cell_params(i);
    if (b.outcome == Outcome::periodic && std::isfinite(b.peak_grf) && b.stance_time > 0)
      ++(p.c == 0.0 && p.tau == 0.0 ? gait_passive : gait_general);
  }
  // The sweep exercises several classes, so lanes end and refill at different times.
  INFO("periodic " << counts[0] << ", fall " << counts[1] << ", diverging " << counts[2]);
  CHECK(std::count_if(counts.begin(), counts.end(), [](std::size_t c) { return c > 0; }) >= 2);
  return {gait_passive, gait_general};
}
}  // namespace

TEST_CASE("batch engine equals the scalar engine on the passive plane", "[batch]") {
  Sweep sweep = test::passive_plane(12, 11);
  sweep.options.classify.max_strides = 40;
  CHECK(require_same_as_scalar(sweep).passive > 0);
}

TEST_CASE("batch engine equals the scalar engine with damper and hip torque", "[batch]") {
  Sweep sweep = test::damped_torque_cube(4, 5, 4);
  sweep.options.classify.max_strides = 30;
  require_same_as_scalar(sweep);  // no periodic cell here: tests/test_gait.cpp has damped gaits
}

TEST_CASE("per-cell results do not depend on the thread count", "[batch]") {
  Sweep sweep = test::passive_plane(16, 9);
  sweep.options.classify.max_strides = 30;
  for (const EngineKind engine : {EngineKind::batch, EngineKind::scalar}) {
    std::vector<RunResult> one(sweep.cell_count()), two(sweep.cell_count());
    run_cells_parallel(sweep, engine, 1, one.data());
    run_cells_parallel(sweep, engine, 2, two.data());
    for (std::size_t i = 0; i < one.size(); ++i) {
      INFO("cell " << i);
      REQUIRE(one[i].reason == two[i].reason);
      REQUIRE(one[i].steps == two[i].steps);
      REQUIRE(std::memcmp(&one[i].apex_height, &two[i].apex_height, sizeof(double)) == 0);
    }
  }
}

TEST_CASE("batch engine equals the scalar engine on runs built for each reason", "[batch]") {
  // Lanes that end at the start apex, after one stance, by a stance timeout (the longest
  // stance there is), and periodic runs, all in one batch and refilled from one queue.
  const RunOptions o;
  namespace cases = test::cases;
  const std::vector<ModelParams> runs = {cases::overdamped_vertical_leg(), ModelParams{},
                                         cases::steep_leg(),                cases::soft_vertical_leg(),
                                         cases::slow_run(),                 cases::apex_below_touchdown(),
                                         cases::no_forward_speed(),         cases::energy_below_start(),
                                         cases::overdamped_vertical_leg(), ModelParams{},
                                         cases::band_edge(),                cases::torque_drift()};
  std::vector<ModelParams> params;  // enough runs to refill every lane a few times
  for (int repeat = 0; repeat < 5; ++repeat) params.insert(params.end(), runs.begin(), runs.end());
  std::vector<RunResult> batch(params.size());
  run_batch(o, params.size(), [&](std::size_t i) { return params[i]; }, batch.data());
  std::array<bool, kReasonCount> seen{};
  for (std::size_t i = 0; i < params.size(); ++i) {
    const RunResult scalar = simulate(params[i], o);
    INFO("run " << i << ", reason " << static_cast<int>(scalar.reason));
    REQUIRE(batch[i].reason == scalar.reason);
    REQUIRE(batch[i].strides == scalar.strides);
    REQUIRE(batch[i].steps == scalar.steps);
    REQUIRE(identical(batch[i], scalar));
    seen[static_cast<std::size_t>(scalar.reason)] = true;
  }
  for (const Reason r : {Reason::periodic, Reason::flight_ground, Reason::stance_ground, Reason::backward,
                         Reason::stance_timeout, Reason::no_start, Reason::converging, Reason::budget})
    CHECK(seen[static_cast<std::size_t>(r)]);
}

TEST_CASE("batch engine on fewer cells than lanes and on a sub-range", "[batch]") {
  const Sweep sweep = test::passive_plane(3, 2);
  std::vector<RunResult> part(3);
  run_cells_batch(sweep, 2, 5, part.data());
  for (std::size_t i = 0; i < 3; ++i) {
    const RunResult scalar = simulate(sweep.cell_params(2 + i), sweep.options);
    CHECK(part[i].reason == scalar.reason);
    CHECK(part[i].steps == scalar.steps);
    CHECK(part[i].apex_height == scalar.apex_height);
  }
}

TEST_CASE("the passive right-hand side gives the bits of the general one at c = tau = 0", "[batch]") {
  // The batch engine takes stance_rhs_passive while every lane is passive, the scalar engine
  // always stance_rhs: they must agree bit for bit, in every lane, on states all over stance.
  ModelParams p;
  p.c = 0.0;
  p.tau = 0.0;
  const StanceCoeffs<double> c = stance_coeffs(p);
  const StanceCoeffs<Lanes> cl = broadcast(c);
  StanceState<Lanes> s{};
  std::uint64_t seed = 12345;
  const auto uniform = [&seed](double lo, double hi) {
    seed = seed * 6364136223846793005ull + 1442695040888963407ull;
    return lo + (hi - lo) * double(seed >> 11) * 0x1.0p-53;
  };
  for (int trial = 0; trial < 64; ++trial) {
    for (int l = 0; l < kLanes; ++l) {
      const double x = uniform(-0.7, 0.7), y = uniform(0.3, 1.0);
      const StanceState<double> v = stance_state(x, y, uniform(-8, 8), uniform(-8, 8));
      s.x[l] = v.x, s.y[l] = v.y, s.vx[l] = v.vx, s.vy[l] = v.vy, s.u[l] = v.u * uniform(0.999, 1.001);
    }
    const StanceState<Lanes> general = stance_rhs(cl, s);
    const RhsAndReaction<Lanes> passive = stance_rhs_and_reaction<true>(cl, s);
    for (int l = 0; l < kLanes; ++l) {
      const StanceState<double> one{s.x[l], s.y[l], s.vx[l], s.vy[l], s.u[l]};
      const StanceState<double> scalar = stance_rhs(c, one);
      const double lanes[] = {general.vx[l], general.vy[l], general.u[l], passive.rhs.vx[l], passive.rhs.vy[l],
                              passive.rhs.u[l]};
      const double ref[] = {scalar.vx, scalar.vy, scalar.u, scalar.vx, scalar.vy, scalar.u};
      INFO("trial " << trial << ", lane " << l);
      REQUIRE(std::memcmp(lanes, ref, sizeof ref) == 0);
      const double grf = ground_reaction_y(c, one);
      REQUIRE(std::memcmp(&passive.ground_reaction_y[l], &grf, sizeof grf) == 0);
      // and the accelerations are those of the force: GRF/m - g, to rounding
      const GroundReaction<double> f = ground_reaction(c, one);
      CHECK(scalar.vx == Approx(f.x / p.m).margin(1e-9));
      CHECK(scalar.vy == Approx(f.y / p.m - p.g).margin(1e-9));
    }
  }
}

TEST_CASE("lane fused multiply-adds round once, like std::fma", "[batch]") {
  // a b + c with a b not representable: a separate multiply and add would round twice.
  Lanes a, b, c;
  for (int l = 0; l < kLanes; ++l) a[l] = 1.0 + 0x1.0p-30 * (l + 1), b[l] = 1.0 - 0x1.0p-30 * (l + 1), c[l] = -1.0;
  const Lanes r = fused(a, b, c), rs = fused(3.0, b, c), rc = fused(a, b, -1.0);
  for (int l = 0; l < kLanes; ++l) {
    INFO("lane " << l);
    CHECK(r[l] == std::fma(a[l], b[l], c[l]));
    CHECK(r[l] == -0x1.0p-60 * (l + 1) * (l + 1));  // exact: 1 - 2^-60 (l+1)^2 - 1
    CHECK(rs[l] == std::fma(3.0, b[l], c[l]));
    CHECK(rc[l] == std::fma(a[l], b[l], -1.0));
  }
}

TEST_CASE("every work unit reaches the sink once, complete, whatever the threads", "[batch]") {
  // Small units (cells handed out one at a time to both threads' lanes): each unit goes to
  // the sink exactly once, with the scalar engine's result for each of its cells.
  Sweep sweep = test::passive_plane(9, 7);
  sweep.options.classify.max_strides = 20;
  const ChunkLayout layout = chunk_layout(sweep.shape(), 5);
  REQUIRE(layout.units.size() > 8);
  std::vector<std::size_t> todo;
  for (std::size_t u = 0; u < layout.units.size(); u += 2) todo.push_back(u);  // every other unit
  for (const int threads : {1, 2, 3}) {
    std::vector<int> sunk(layout.units.size(), 0);
    std::vector<std::vector<RunResult>> got(layout.units.size());
    run_units(sweep, EngineKind::batch, threads, layout, todo, [] { return false; },
              [&](std::size_t unit, std::span<const RunResult> results) {  // one thread at a time
                ++sunk[unit];
                got[unit].assign(results.begin(), results.end());
              });
    for (const std::size_t unit : todo) {
      const WorkUnit& u = layout.units[unit];
      REQUIRE(got[unit].size() == u.end - u.begin);
      for (std::size_t i = 0; i < got[unit].size(); ++i)
        REQUIRE(identical(got[unit][i], simulate(sweep.cell_params(u.begin + i), sweep.options)));
    }
    INFO("threads " << threads);
    for (std::size_t u = 0; u < sunk.size(); ++u) CHECK(sunk[u] == (u % 2 == 0 ? 1 : 0));
  }
}

TEST_CASE("the drain: long runs in the last lanes move mid-stance into the half-width batch", "[batch]") {
  // Short runs in the first lanes, long ones (passive, damped and torqued) in the last: once the
  // queue is empty and half the lanes are idle, the long runs move to a batch of half the
  // width in the middle of a stance, and must end with the scalar engine's bits.
  const RunOptions o;
  namespace cases = test::cases;
  std::vector<ModelParams> params = {cases::no_forward_speed(), cases::energy_below_start(),
                                     cases::apex_below_touchdown(), cases::steep_leg(), cases::soft_vertical_leg()};
  while (params.size() + 3 < static_cast<std::size_t>(kLanes)) params.push_back(cases::steep_leg());
  const std::size_t short_runs = params.size();
  // A stance that runs into its timeout (moved in the middle of its only stance), a periodic
  // run and a torqued one.
  for (const ModelParams& p : {cases::overdamped_vertical_leg(), cases::band_edge(), cases::torque_drift()})
    params.push_back(p);
  std::vector<RunResult> batch(params.size());
  run_batch(
      o, params.size(), [&](std::size_t i) { return params[i]; }, batch.data());
  std::uint64_t longest_short = 0, shortest_long = ~std::uint64_t{0};
  for (std::size_t i = 0; i < params.size(); ++i) {
    const RunResult scalar = simulate(params[i], o);
    INFO("run " << i << ", reason " << static_cast<int>(scalar.reason));
    REQUIRE(identical(batch[i], scalar));
    if (i < short_runs)
      longest_short = std::max(longest_short, scalar.steps);
    else
      shortest_long = std::min(shortest_long, scalar.steps);
  }
  // The long runs outlive the short ones by many stances: they were moved mid-run.
  INFO("longest short run " << longest_short << " steps, shortest long run " << shortest_long);
  CHECK(shortest_long > 4 * longest_short);
}
