// The batch (SIMD) engine against the scalar reference, cell by cell over whole sweeps.
#include <catch2/catch.hpp>

#include <array>
#include <cstring>
#include <vector>

#include "slipsweep/batch.hpp"
#include "slipsweep/engine.hpp"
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
  // The sweep exercises more than one class, so lanes end and refill at different times.
  CHECK(counts[0] > 0);
  CHECK(counts[1] > 0);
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
