// The 1-D atlas search near the ends of the feasible domain and near folds: fixed points that a
// grid of samples steps over, checked against a periodic run (the classifier's own apex) and
// against the polar-coordinate reference stride of tests/support/polar_stride.hpp.
#include <catch2/catch.hpp>

#include <cmath>
#include <numbers>

#include "slipsweep/engine.hpp"
#include "slipsweep/fixedpoints.hpp"
#include "support/polar_stride.hpp"

using namespace slipsweep;

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

/// m 80 kg, l0 1 m, g 9.81, the energy of a `speed` [m/s] apex at 1 m.
ModelParams cell(double k, double gamma_td_deg, double speed) {
  ModelParams p;
  p.m = 80, p.l0 = 1, p.g = 9.81, p.c = 0, p.tau = 0, p.k = k;
  p.gamma_td = gamma_td_deg * kDeg;
  p.apex_height = 1.0;
  p.energy = p.m * p.g * 1.0 + 0.5 * p.m * speed * speed;
  return p;
}

}  // namespace

TEST_CASE("atlas: a stable fixed point 0.59 mm above touchdown height is found with the default options",
          "[fixedpoints][ends]") {
  // 3.5 m/s, k = 21 kN/m, alpha0 = 71.8 deg: the interval's first sample is 0.66 mm above
  // l0 cos gamma_td, above this fixed point.
  const ModelParams p = cell(21000, 18.2, 3.5);
  const RunOptions o;
  const FixedPointResult r = find_fixed_points(p, o, FixedPointOptions{});
  REQUIRE(!r.points.empty());
  const FixedPoint& fp = r.points.front();
  CHECK(fp.stable);
  CHECK(fp.apex_height - touchdown_height(p) > 5e-4);
  CHECK(fp.apex_height - touchdown_height(p) < 6e-4);
  CHECK(std::abs(fp.apex_height - 0.950562) < 1e-6);

  // Independent truth: a run from a start 0.1 mm away settles on the period-1 gait there.
  ModelParams start = p;
  start.apex_height = fp.apex_height + 1e-4;
  RunOptions long_run = o;
  long_run.classify.max_strides = 2000;
  const RunResult run = simulate(start, long_run);
  REQUIRE(run.outcome == Outcome::periodic);
  CHECK(run.period == 1);
  CHECK(std::abs(run.apex_height - fp.apex_height) < 1e-8);

  // and the polar reference stride agrees that it is a fixed point
  CHECK(std::abs(test::polar_residual(p, fp.apex_height)) < 1e-10);
}

TEST_CASE("atlas: two fixed points 27 micrometres apart at a fold, between samples 13.6 mm apart, are both found",
          "[fixedpoints][ends]") {
  // 5 m/s, k = 20 kN/m: the stable and the unstable branch meet near gamma_td = 23.6945048 deg.
  const ModelParams p = cell(20000, 23.69450476, 5.0);
  const FixedPointResult r = find_fixed_points(p, RunOptions{}, FixedPointOptions{});
  REQUIRE(r.points.size() == 2);
  const double y1 = r.points[0].apex_height, y2 = r.points[1].apex_height;
  CHECK(y2 - y1 > 1e-5);
  CHECK(y2 - y1 < 5e-5);  // far below the sample spacing: found as a dip of |g|
  CHECK(r.points[0].stable);
  CHECK(!r.points[1].stable);
  CHECK(r.points[0].multiplier[0].real() < 1.0);
  CHECK(r.points[1].multiplier[0].real() > 1.0);
  CHECK(!r.undecided);
  // The reference map has two sign changes there: g < 0 between the roots, > 0 outside.
  const double mid = 0.5 * (y1 + y2), d = 0.25 * (y2 - y1);
  const double g_below = test::polar_residual(p, y1 - d), g_mid = test::polar_residual(p, mid),
               g_above = test::polar_residual(p, y2 + d);
  CHECK(g_mid * g_below < 0);
  CHECK(g_mid * g_above < 0);
}

TEST_CASE("atlas: closer to the fold, a pair is either resolved or the cell says undecided, never dropped",
          "[fixedpoints][ends]") {
  // Past the fold (no fixed point): the reference's g stays above zero near the fold (its
  // minimum there is about 8e-9 m).
  const ModelParams past = cell(20000, 23.6945049, 5.0);
  const FixedPointResult none = find_fixed_points(past, RunOptions{}, FixedPointOptions{});
  CHECK(none.points.empty());
  double g_min = 1;
  for (double y = 1.0486; y < 1.0493; y += 2e-6) g_min = std::min(g_min, test::polar_residual(past, y));
  CHECK(g_min > 0);
  // Approaching it, separations shrink like sqrt(distance): each cell has its pair or the flag.
  for (double gamma : {23.694504762, 23.694504766, 23.6945047675, 23.6945047677}) {
    INFO("gamma_td_deg " << gamma);
    const FixedPointResult r = find_fixed_points(cell(20000, gamma, 5.0), RunOptions{}, FixedPointOptions{});
    const bool pair = r.points.size() == 2 && r.points[1].apex_height - r.points[0].apex_height < 3e-5;
    CHECK((pair || r.undecided));
  }
  // 4e-12 deg past the fold the dip of g stays within 1e-12 m of zero: the cell says undecided
  // (the reference agrees that g nearly touches zero there) instead of reporting no fixed point.
  const ModelParams at_fold = cell(20000, 23.69450476777, 5.0);
  const FixedPointResult u = find_fixed_points(at_fold, RunOptions{}, FixedPointOptions{});
  CHECK(u.undecided);
  CHECK(u.points.empty());
  double dip = 1;
  for (double y = 1.04890; y < 1.04902; y += 1e-7) dip = std::min(dip, std::abs(test::polar_residual(at_fold, y)));
  CHECK(dip < 1e-10);
}
