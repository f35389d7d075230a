// The time estimates of `fixedpoints` and `boundaries` (bench.hpp) against the CPU time of the
// commands' own work on one thread (the figure the idle estimate predicts, independent of
// other processes on the machine).
#include <time.h>

#include <catch2/catch.hpp>

#include <algorithm>
#include <string>
#include <vector>

#include "../src/bench.hpp"
#include "slipsweep/atlas.hpp"
#include "slipsweep/boundaries.hpp"
#include "slipsweep/fixedpoints.hpp"

using namespace slipsweep;

namespace {

double thread_cpu(clockid_t clock = CLOCK_THREAD_CPUTIME_ID) {
  timespec t{};
  clock_gettime(clock, &t);
  return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
}

class AllCells final : public FixedPointQueue {
 public:
  explicit AllCells(const Sweep& g) : g_(g) {}
  bool next(std::size_t& id, ModelParams& p) override {
    if (i_ == g_.cell_count()) return false;
    id = i_, p = g_.cell_params(i_++);
    return true;
  }
  void done(std::size_t, const FixedPointResult&) override {}

 private:
  const Sweep& g_;
  std::size_t i_ = 0;
};

std::string plane(int k_values, int gamma_values) {
  return R"({"name": "e", "model": {"m": 80, "l0": 1, "g": 9.81, "c": 0, "tau": 0, "energy": 1784.8, "apex_height": 1},
    "axes": [{"param": "k", "linspace": [10000, 40000, )" + std::to_string(k_values) +
         R"(]}, {"param": "gamma_td_deg", "linspace": [10, 40, )" + std::to_string(gamma_values) + "]}]}";
}

}  // namespace

TEST_CASE("fixedpoints estimate: within 2x of the atlas' CPU time, from a sample", "[estimate]") {
  const Sweep s = parse_sweep(plane(32, 32), "e");
  const AtlasSetup setup = atlas_setup(s);
  double best = 1e300;
  for (int i = 0; i < 2; ++i) {
    AllCells q(setup.grid);
    const double c0 = thread_cpu();
    find_fixed_points(setup.grid.options, setup.grid.fixed_points, q, true);
    best = std::min(best, thread_cpu() - c0);
  }
  const ProductTimeEstimate est = estimate_atlas_time(s, 1, 0.05);
  INFO("estimated " << est.idle_seconds << " s from " << est.sampled << " cells, measured " << best << " s");
  CHECK(est.sampled < s.cell_count() / 2);  // a sample, not the atlas
  CHECK(est.idle_seconds < 2 * best);
  CHECK(est.idle_seconds > best / 2);
  CHECK(est.seconds >= est.idle_seconds);
}

TEST_CASE("boundaries estimate: within 2x of the rows' CPU time, from a sample of rows", "[estimate]") {
  const Sweep s = parse_sweep(plane(9, 31), "e");
  // the rows run on a thread of find_boundaries' own: the process' CPU time
  const double c0 = thread_cpu(CLOCK_PROCESS_CPUTIME_ID);
  const BoundaryResult r = find_boundaries(s, BoundaryOptions{1, true});
  const double measured = thread_cpu(CLOCK_PROCESS_CPUTIME_ID) - c0;
  REQUIRE(r.rows.size() == 9);
  // Both sides are CPU times, but a test process on the other core (ctest -j2) can slow one
  // sample's share of the caches: the median of three estimates.
  std::vector<ProductTimeEstimate> tries;
  for (int i = 0; i < 3; ++i) tries.push_back(estimate_boundaries_time(s, 1, 0.5));
  std::sort(tries.begin(), tries.end(), [](const auto& a, const auto& b) { return a.idle_seconds < b.idle_seconds; });
  const ProductTimeEstimate est = tries[1];
  INFO("estimated " << est.idle_seconds << " s from " << est.sampled << " rows (of " << tries.front().idle_seconds
                    << "-" << tries.back().idle_seconds << " s), measured " << measured << " s");
  CHECK(est.sampled < 9);
  CHECK(est.idle_seconds < 2 * measured);
  CHECK(est.idle_seconds > measured / 2);
}
