// Engine tests: closed forms, conservation laws, convergence order, a second
// implementation of the damped/torque stance, and one case per outcome reason.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>
#include <type_traits>
#include <numbers>

#include "slipsweep/engine.hpp"
#include "support/reference.hpp"

using namespace slipsweep;
using slipsweep::test::apex_map;
using slipsweep::test::one_stance;
using slipsweep::test::touchdown_from_apex;

namespace {

ModelParams seyfarth() {
  ModelParams p;  // m 80, l0 1, g 9.81, k 20 kN/m, gamma_td 22 deg, E 1860 J, y0 1 m
  return p;
}
double relative(double a, double b) { return std::abs(a - b) / std::abs(b); }
}  // namespace

TEST_CASE("vertical hopping matches the closed-form stance time and liftoff speed", "[engine]") {
  ModelParams p = seyfarth();
  p.gamma_td = 0.0;
  const double v0 = 2.5;
  const test::VerticalHop hop{p.m, p.k, p.g, p.l0, v0};
  IntegratorOptions o;  // dt = 1e-4, event_tol = 1e-12
  StanceState<double> lo{};
  double t = 0;
  REQUIRE(one_stance(p, o, stance_state(0.0, p.l0, 0.0, -v0), lo, t) == StanceEndKind::liftoff);
  CHECK(relative(t, hop.stance_time()) < 1e-9);
  CHECK(relative(lo.vy, v0) < 1e-9);
  CHECK(std::abs(lo.x) == 0.0);
  CHECK(std::abs(lo.y - p.l0) < 1e-9);
}

TEST_CASE("the passive model conserves energy over 50 strides", "[engine]") {
  const ModelParams p = seyfarth();
  const StanceCoeffs<double> c = stance_coeffs(p);
  IntegratorOptions o;
  double height = p.apex_height, speed = start_speed(p);
  double worst = 0.0;
  for (int stride = 0; stride < 50; ++stride) {
    const StanceState<double> td = touchdown_from_apex(p, height, speed);
    std::uint64_t steps = 0;
    StanceState<double> lo{};
    const auto kind = integrate_stance(c, td, false, o, 1u << 30, steps, lo,
                                       [&](double, const StanceState<double>& s) {
                                         worst = std::max(worst, relative(mechanical_energy(p, s), p.energy));
                                       });
    REQUIRE(kind == StanceEndKind::liftoff);
    const Apex a = apex_after_liftoff(lo, p.g);
    height = a.height;
    speed = a.speed;
    // Energy at the apex: all kinetic energy is forward, the spring is at rest length.
    worst = std::max(worst, relative(0.5 * p.m * speed * speed + p.m * p.g * height, p.energy));
  }
  INFO("worst relative energy error " << worst);
  CHECK(worst < 1e-10);
}

TEST_CASE("the inverse leg length state stays 1/l to fourth order in dt", "[engine]") {
  // u is integrated (u' = -l ldot u^3), not computed from the position: its drift from
  // 1/sqrt(x'^2 + y^2) over a stance is truncation error, O(dt^4).
  ModelParams p = seyfarth();
  const auto [c, tau] = GENERATE(std::pair{0.0, 0.0}, std::pair{150.0, 0.0}, std::pair{300.0, -25.0});
  p.c = c;
  p.tau = tau;
  const auto worst_drift = [&](double dt) {
    IntegratorOptions o;
    o.dt = dt;
    double worst = 0.0;
    std::uint64_t steps = 0;
    StanceState<double> lo{};
    const auto kind = integrate_stance(stance_coeffs(p), touchdown_from_apex(p, 1.0, start_speed(p)), false, o,
                                       1u << 30, steps, lo, [&](double, const StanceState<double>& s) {
                                         worst = std::max(worst, std::abs(s.u * leg_length(s) - 1.0));
                                       });
    REQUIRE(kind == StanceEndKind::liftoff);
    return worst;
  };
  const double coarse = worst_drift(2e-3), fine = worst_drift(1e-3), standard = worst_drift(1e-4);
  INFO("c " << c << " tau " << tau << ": max |u l - 1| " << coarse << " (dt 2e-3), " << fine << " (1e-3), "
            << standard << " (1e-4)");
  CHECK(std::log2(coarse / fine) == Approx(4.0).margin(0.3));
  CHECK(standard < 1e-13);
}

TEST_CASE("the apex map converges at fourth order with event bisection", "[engine]") {
  const ModelParams p = seyfarth();
  auto map_at = [&](double dt) {
    IntegratorOptions o;
    o.dt = dt;
    o.event_tol = 1e-14;
    return apex_map(p, o, 1.0);
  };
  const double h = 4e-3;
  const double y1 = map_at(h), y2 = map_at(h / 2), y3 = map_at(h / 4);
  const double order = std::log2(std::abs(y1 - y2) / std::abs(y2 - y3));
  INFO("apex map " << y1 << " " << y2 << " " << y3 << ", observed order " << order);
  CHECK(order == Approx(4.0).margin(0.3));
}

TEST_CASE("the Seyfarth running example has a period-1 orbit near 0.937 m", "[engine]") {
  const ModelParams p = seyfarth();
  const RunOptions o;
  // Independent truth: the fixed point of the apex map, by the secant method on map(y) - y.
  const auto residual = [&](double y) { return apex_map(p, o.integrator, y) - y; };
  double a = 0.93, b = 0.945, fa = residual(a), fb = residual(b);
  for (int i = 0; i < 30 && std::abs(b - a) > 1e-13; ++i) {
    const double next = b - fb * (b - a) / (fb - fa);
    a = b, fa = fb, b = next, fb = residual(b);
  }
  const double fixed_point = b;
  CHECK(fixed_point == Approx(0.937).margin(5e-4));

  const RunResult r = simulate(p, o);
  CHECK(r.outcome == Outcome::periodic);
  CHECK(r.reason == Reason::periodic);
  CHECK(r.period == 1);
  CHECK(r.strides > 2);
  CHECK(r.strides < o.classify.max_strides);
  CHECK(std::abs(r.apex_height - fixed_point) < 1e-8);
  // At a fixed energy the speed follows from the height.
  CHECK(relative(r.apex_speed, std::sqrt(2.0 * (p.energy / p.m - p.g * r.apex_height))) < 1e-9);
  CHECK(r.steps > r.strides * 1000ull);
}

TEST_CASE("damper and hip torque obey the work-energy balance over a stance", "[engine]") {
  ModelParams p = seyfarth();
  const auto [c, tau] = GENERATE(std::pair{150.0, 0.0}, std::pair{0.0, 40.0}, std::pair{300.0, -25.0},
                                 std::pair{80.0, 60.0});
  p.c = c;
  p.tau = tau;
  IntegratorOptions o;
  const StanceState<double> td = touchdown_from_apex(p, 1.0, start_speed(p));
  StanceState<double> lo{};
  double t_lo = 0;
  REQUIRE(one_stance(p, o, td, lo, t_lo) == StanceEndKind::liftoff);

  // Second implementation: polar forces plus the dissipated energy, over the same stance time.
  test::DampedState s{td.x, td.y, td.vx, td.vy, 0.0};
  const int n = 20000;
  for (int i = 0; i < n; ++i)
    s = rk4_step([&](const test::DampedState& z) { return test::damped_rhs(p, z); }, s, t_lo / n);
  CHECK(std::abs(s.x - lo.x) < 1e-9);
  CHECK(std::abs(s.y - lo.y) < 1e-9);
  CHECK(std::abs(s.vx - lo.vx) < 1e-8);
  CHECK(std::abs(s.vy - lo.vy) < 1e-8);

  const double torque_work = tau * (std::atan2(lo.x, lo.y) - std::atan2(td.x, td.y));
  const double dE = mechanical_energy(p, lo) - mechanical_energy(p, td);
  INFO("c " << c << " tau " << tau << ": dE " << dE << " torque work " << torque_work << " dissipated "
            << s.dissipated);
  if (c > 0) CHECK(s.dissipated > 1.0);
  CHECK(std::abs(dE - (torque_work - s.dissipated)) < 1e-8 * p.energy);
}

TEST_CASE("every fall and diverging reason comes from a case built for it", "[engine]") {
  RunOptions o;
  SECTION("invalid: energy below m g y0") {
    const RunResult r = simulate(test::cases::energy_below_start(), o);
    CHECK(r.outcome == Outcome::invalid);
    CHECK(r.reason == Reason::no_start);
    CHECK(r.strides == 0);
    CHECK(r.steps == 0);
  }
  SECTION("flight_ground: the start apex is below the touchdown height") {
    const RunResult r = simulate(test::cases::apex_below_touchdown(), o);
    CHECK(r.outcome == Outcome::fall);
    CHECK(r.reason == Reason::flight_ground);
    CHECK(r.strides == 1);
    CHECK(r.steps == 0);
  }
  SECTION("flight_ground after a stride: a steep leg vaults the body low") {
    const ModelParams p = test::cases::steep_leg();
    const RunResult r = simulate(p, o);
    CHECK(r.outcome == Outcome::fall);
    CHECK(r.reason == Reason::flight_ground);
    CHECK(r.strides >= 2);
    CHECK(r.apex_height <= p.l0 * std::cos(p.gamma_td));
  }
  SECTION("stance_ground: a very soft leg lets the body reach y = 0") {
    const RunResult r = simulate(test::cases::soft_vertical_leg(), o);
    CHECK(r.outcome == Outcome::fall);
    CHECK(r.reason == Reason::stance_ground);
    CHECK(r.strides == 1);
  }
  SECTION("backward: a slow run into a flat leg bounces back") {
    const RunResult r = simulate(test::cases::slow_run(), o);
    CHECK(r.outcome == Outcome::fall);
    CHECK(r.reason == Reason::backward);
    CHECK(r.strides == 1);
    CHECK(r.apex_speed <= 0.0);
  }
  SECTION("backward at the start: no forward speed") {
    const RunResult r = simulate(test::cases::no_forward_speed(), o);
    CHECK(r.reason == Reason::backward);
    CHECK(r.strides == 1);
  }
  SECTION("unbounded: an apex above max_apex_height") {
    ModelParams p = seyfarth();
    o.classify.max_apex_height = 0.9;  // l0; the first apex of this run is near 0.95 m
    const RunResult r = simulate(p, o);
    CHECK(r.outcome == Outcome::diverging);
    CHECK(r.reason == Reason::unbounded);
    CHECK(r.strides == 1);
    CHECK(r.apex_height > 0.9);
  }
  SECTION("budget: too few strides to see the period") {
    ModelParams p = seyfarth();
    o.classify.max_strides = 3;
    const RunResult r = simulate(p, o);
    CHECK(r.outcome == Outcome::diverging);
    CHECK(r.reason == Reason::budget);
    CHECK(r.strides == 3);
  }
  SECTION("stance_timeout: an overdamped vertical leg settles and never lifts off") {
    const ModelParams p = test::cases::overdamped_vertical_leg();
    const RunResult r = simulate(p, o);
    CHECK(r.outcome == Outcome::diverging);
    CHECK(r.reason == Reason::stance_timeout);
    CHECK(r.strides == 1);
    const double timeout_steps = std::ceil(o.integrator.stance_timeout_periods * std::numbers::pi *
                                           std::sqrt(p.m / p.k) / o.integrator.dt);
    CHECK(static_cast<double>(r.steps) == timeout_steps);
  }
}

TEST_CASE("bad parameters and options are refused with the value named", "[engine]") {
  ModelParams p;
  p.k = -3;
  CHECK_THROWS_WITH(validate(p), Catch::Contains("k = -3") && Catch::Contains("> 0"));
  p = ModelParams{};
  p.gamma_td = 2.0;
  CHECK_THROWS_WITH(validate(p), Catch::Contains("gamma_td = 2"));
  RunOptions o;
  o.integrator.event_tol = 1e-3;
  CHECK_THROWS_WITH(validate(o), Catch::Contains("event_tol") && Catch::Contains("< dt"));
  o = RunOptions{};
  o.classify.max_period = 65;
  CHECK_THROWS_WITH(validate(o), Catch::Contains("max_period = 65"));
}

TEST_CASE("the bisection walk takes the same midpoints for any look-ahead depth", "[engine]") {
  // The first full step of a vertical hop's stance after which the leg has unloaded, then the
  // event located with 1 (the scalar engine), 2, 3 and 4 tree levels per trial batch.
  ModelParams p = seyfarth();
  p.gamma_td = 0.0;
  const double v0 = 2.5;
  const StanceCoeffs<double> c = stance_coeffs(p);
  const auto f = [&c](const StanceState<double>& y) { return stance_rhs(c, y); };
  const IntegratorOptions o;
  StanceState<double> s = stance_state(0.0, p.l0, 0.0, -v0), next{};
  std::uint64_t n = 0;
  bool loaded = false;
  for (;; ++n) {
    REQUIRE(n < 100000);
    next = rk4_step(f, s, o.dt);
    if (event_predicate(c, next, loaded)) break;
    loaded = loaded || ground_reaction_y(c, next) > 0.0;
    s = next;
  }
  const EventLocation scalar = locate_event(c, s, next, loaded, o.dt, o.event_tol);
  // the event time agrees with the closed form to the RK4 error, the bracket to event_tol
  const test::VerticalHop hop{p.m, p.k, p.g, p.l0, v0};
  CHECK(std::abs(static_cast<double>(n) * o.dt + scalar.s - hop.stance_time()) < 1e-8);
  CHECK_FALSE(scalar.ground);
  CHECK(scalar.steps == static_cast<std::uint32_t>(std::ceil(std::log2(o.dt / o.event_tol))));  // 27 halvings
  const auto with_levels = [&]<int L>(std::integral_constant<int, L>) {
    std::uint64_t batches = 0;
    const EventLocation ev = bisect_event<L>(next, loaded, o.dt, o.event_tol, [&](const auto& mid, auto& out) {
      ++batches;
      for (std::size_t i = 0; i < mid.size(); ++i) {
        const StanceState<double> trial = rk4_step(f, s, mid[i]);
        out[i] = {trial, ground_reaction_y(c, trial)};
      }
    });
    INFO("levels " << L);
    CHECK(ev.s == scalar.s);
    CHECK(ev.steps == scalar.steps);
    CHECK(ev.ground == scalar.ground);
    CHECK(std::memcmp(&ev.state, &scalar.state, sizeof ev.state) == 0);
    CHECK(batches == (scalar.steps + L - 1) / L);  // L decisions per batch
  };
  with_levels(std::integral_constant<int, 2>{});
  with_levels(std::integral_constant<int, 3>{});
  with_levels(std::integral_constant<int, 4>{});
}
