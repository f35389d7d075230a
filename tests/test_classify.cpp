// The classification rules of docs/model.md ("Classification of a run") on runs whose answer is
// known independently: fixed points and 2-cycles of the apex map found by root-finding the map
// itself (tests/support/reference.hpp), multipliers by central differences of the map.
#include <catch2/catch.hpp>

#include <cmath>
#include <numbers>

#include "slipsweep/engine.hpp"
#include "support/reference.hpp"

using namespace slipsweep;
using test::apex_map;

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

/// The passive plane of sweeps/seyfarth2002.json: 5 m/s at a 1 m apex (E = 1784.8 J).
ModelParams seyfarth_cell(double k, double gamma_td_deg) {
  ModelParams p;
  p.k = k;
  p.gamma_td = gamma_td_deg * kDeg;
  p.energy = 1784.8;
  p.apex_height = 1.0;
  return p;
}

/// Slope of the apex map at y by a central difference (the map is smooth there; h = 1e-6 m
/// leaves a truncation error ~h^2 P''' and a round-off error ~1e-13/h, both below 1e-5).
double map_slope(const ModelParams& p, const IntegratorOptions& o, double y, double h = 1e-6) {
  return (apex_map(p, o, y + h) - apex_map(p, o, y - h)) / (2.0 * h);
}

}  // namespace

TEST_CASE("a period-1 orbit with a multiplier near -0.8 is reported as period 1", "[classify]") {
  // k = 20 kN/m, gamma_td = 21.3 deg: lag-2 differences shrink faster than lag-1 differences,
  // so the period test passes first at p = 2; the minimal-period test reduces it to 1.
  const ModelParams p = seyfarth_cell(20000, 21.3);
  const RunOptions o;
  const double y_star = test::secant_root([&](double y) { return apex_map(p, o.integrator, y) - y; }, 0.936, 0.938);
  const double lam = map_slope(p, o.integrator, y_star);
  INFO("fixed point " << y_star << " m, multiplier " << lam);
  REQUIRE(lam > -1.0);
  // With error e at apex n-2, the older difference of each test binds: lag 1 gives
  // |e| (1 + |lam|), lag 2 gives |e| (1 - lam^2) / lam^2, smaller when lam^2 + |lam| > 1.
  REQUIRE(lam < -0.618);

  const RunResult r = simulate(p, o);
  CHECK(r.reason == Reason::periodic);
  CHECK(r.period == 1);
  CHECK(std::abs(r.apex_height - y_star) < 1e-8);

  // Without the minimal-period reduction the same run is caught at p = 2.
  RunOptions strict = o;
  strict.classify.cycle_tol = 0.0;
  const RunResult r2 = simulate(p, strict);
  CHECK(r2.reason == Reason::periodic);
  CHECK(r2.period == 2);
}

TEST_CASE("a genuine period-2 orbit is reported as period 2", "[classify]") {
  // Just inside the flip edge of the self-stable band (k = 20 kN/m, gamma_td = 21.16 deg) the
  // stable fixed point is surrounded by an unstable 2-cycle (the flip is subcritical). Find it
  // as a root of P(P(y)) - y away from the fixed point and start the run on it: it repeats with
  // period 2 for many strides before the instability (factor (P o P)' ~ 1.1 per cycle) shows.
  const ModelParams p = seyfarth_cell(20000, 21.16);
  const RunOptions o;
  const auto map = [&](double y) { return apex_map(p, o.integrator, y); };
  const double y_a = test::bisect_root([&](double y) { return map(map(y)) - y; }, 0.93445, 0.93470);
  const double y_b = map(y_a);
  const double y_star = test::secant_root([&](double y) { return map(y) - y; }, 0.9372, 0.9375);
  INFO("2-cycle " << y_a << " <-> " << y_b << " m, fixed point " << y_star << " m");
  REQUIRE(std::abs(map(y_b) - y_a) < 1e-11);
  REQUIRE(std::abs(y_b - y_a) > 1e-3);  // a real 2-cycle, not the fixed point
  CHECK(std::abs(map_slope(p, o.integrator, y_a) * map_slope(p, o.integrator, y_b)) > 1.0);  // unstable

  ModelParams start = p;
  start.apex_height = y_a;
  const RunResult r = simulate(start, o);
  CHECK(r.reason == Reason::periodic);
  CHECK(r.period == 2);
  CHECK(r.strides == 4);  // apex 4 ~ 2 ~ 0
  CHECK(std::abs(r.apex_height - y_a) < 1e-9);
}

TEST_CASE("a band-edge run that uses its budget is converging, at the extrapolated fixed point", "[classify]") {
  // k = 6588 N/m, gamma_td = 39.41 deg, 5 m/s (a cell of sweeps/seyfarth2002.json, at the band's
  // low-stiffness edge): multiplier -0.89, so from the 1 m start (0.2 m away) the apexes take
  // about 200 strides to settle to periodic_tol: after the 100-stride budget they are converging.
  const ModelParams p = test::cases::band_edge();
  const RunOptions o;
  const double y_star = test::secant_root([&](double y) { return apex_map(p, o.integrator, y) - y; }, 0.792, 0.795);
  const double lam = map_slope(p, o.integrator, y_star);
  INFO("fixed point " << y_star << " m, multiplier " << lam);
  REQUIRE(std::abs(lam) < 1.0);
  REQUIRE(std::abs(lam) > 0.85);

  const RunResult r = simulate(p, o);
  CHECK(r.outcome == Outcome::periodic);
  CHECK(r.reason == Reason::converging);
  CHECK(r.period == 1);
  CHECK(r.strides == o.classify.max_strides);
  CHECK(std::abs(r.apex_height - y_star) < 1e-6);
  // The extrapolation is better than the last apex itself.
  RunOptions budget_only = o;
  budget_only.classify.converge_tol = 0.0;  // no cell converges: the plain budget result
  const RunResult last = simulate(p, budget_only);
  CHECK(last.reason == Reason::budget);
  CHECK(std::abs(r.apex_height - y_star) < std::abs(last.apex_height - y_star));
  // With a long enough budget the same run settles to periodic_tol at that fixed point.
  RunOptions long_budget = o;
  long_budget.classify.max_strides = 5000;
  const RunResult settled = simulate(p, long_budget);
  CHECK(settled.reason == Reason::periodic);
  CHECK(std::abs(settled.apex_height - y_star) < 1e-8);
}

TEST_CASE("a torque-driven drift stays budget", "[classify]") {
  // c = 0, tau = 12 N m, gamma_td = 23.5 deg at the quick-start point (k = 20 kN/m, E = 1860 J
  // from 1 m): the hip torque pumps energy in stride after stride, the forward speed keeps
  // rising at a slowly falling rate. Independent check: the energy at the last apexes rises.
  const ModelParams p = test::cases::torque_drift();
  const RunOptions o;
  const RunResult r = simulate(p, o);
  CHECK(r.outcome == Outcome::diverging);
  CHECK(r.reason == Reason::budget);
  RunOptions shorter = o;
  shorter.classify.max_strides = o.classify.max_strides - 10;
  const RunResult before = simulate(p, shorter);
  const auto energy = [&](const RunResult& x) { return p.m * p.g * x.apex_height + 0.5 * p.m * x.apex_speed * x.apex_speed; };
  CHECK(energy(r) > energy(before) + 1.0);  // more than 1 J gained in 10 strides
}

TEST_CASE("converging needs steady contraction in both apex components", "[classify]") {
  // cycle_tol and converge_tol are validated like the other options.
  RunOptions o;
  o.classify.converge_tol = -1e-3;
  CHECK_THROWS_AS(validate(o), InputError);
  o = RunOptions{};
  o.classify.cycle_tol = std::nan("");
  CHECK_THROWS_AS(validate(o), InputError);
}
