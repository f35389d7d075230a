// The batch (SIMD) engine against the scalar reference, cell by cell over whole sweeps.
#include <catch2/catch.hpp>

#include <algorithm>
#include <array>
#include <cstring>
#include <vector>

#include "slipsweep/batch.hpp"
#include "slipsweep/engine.hpp"
#include "slipsweep/runner.hpp"
#include "support/reference.hpp"
#include "support/sweeps.hpp"

using namespace slipsweep;

namespace {
void require_same_as_scalar(const Sweep& sweep) {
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
    ++counts[static_cast<std::size_t>(b.outcome)];
  }
  // The sweep exercises several classes, so lanes end and refill at different times.
  INFO("periodic " << counts[0] << ", fall " << counts[1] << ", diverging " << counts[2]);
  CHECK(std::count_if(counts.begin(), counts.end(), [](std::size_t c) { return c > 0; }) >= 2);
}
}  // namespace

TEST_CASE("batch engine equals the scalar engine on the passive plane", "[batch]") {
  Sweep sweep = test::passive_plane(12, 11);
  sweep.options.classify.max_strides = 40;
  require_same_as_scalar(sweep);
}

TEST_CASE("batch engine equals the scalar engine with damper and hip torque", "[batch]") {
  Sweep sweep = test::damped_torque_cube(4, 5, 4);
  sweep.options.classify.max_strides = 30;
  require_same_as_scalar(sweep);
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
                                         cases::overdamped_vertical_leg(), ModelParams{}};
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
    REQUIRE(std::memcmp(&batch[i].apex_height, &scalar.apex_height, sizeof(double)) == 0);
    seen[static_cast<std::size_t>(scalar.reason)] = true;
  }
  for (const Reason r : {Reason::periodic, Reason::flight_ground, Reason::stance_ground, Reason::backward,
                         Reason::stance_timeout, Reason::no_start})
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
