// The gait quantities of a periodic run's last stride (docs/model.md, "Gait quantities")
// against closed forms (vertical hopping), a second stance integrator (Cartesian forces
// written out with square roots, at a tenth of the step), the symmetry of passive gaits, and
// the trace's apex positions and times; both engines bit for bit on damped and torqued gaits.
#include <catch2/catch.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <numbers>
#include <vector>

#include "slipsweep/atlas.hpp"
#include "slipsweep/batch.hpp"
#include "slipsweep/engine.hpp"
#include "slipsweep/fixedpoints.hpp"
#include "slipsweep/trace.hpp"
#include "support/reference.hpp"

using namespace slipsweep;

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

/// The gait of one stride of the reference integrator (test::damped_rhs, RK4 at 1e-5 s, the
/// liftoff bisected to 1e-15 s): the extremes over its step ends and the liftoff state.
struct ReferenceGait {
  bool lifted_off = false;
  double stance_time = 0, l_min = 0, peak_force = 0, x_lo = 0, y_lo = 0, vx_lo = 0, vy_lo = 0;
};

/// Ground reaction (x, y) of the reference state: axial force along the leg, torque tau/l across it.
std::array<double, 2> reference_grf(const ModelParams& p, const test::DampedState& s) {
  const double l = std::hypot(s.x, s.y);
  const double ldot = (s.x * s.vx + s.y * s.vy) / l;
  const double f_axial = p.k * (p.l0 - l) - p.c * ldot, f_tangential = p.tau / l;
  return {f_axial * s.x / l + f_tangential * s.y / l, f_axial * s.y / l - f_tangential * s.x / l};
}

ReferenceGait reference_stance(const ModelParams& p, double apex_height, double apex_speed) {
  constexpr double dt = 1e-5;
  const auto f = [&](const test::DampedState& s) { return test::damped_rhs(p, s); };
  const double y_td = p.l0 * std::cos(p.gamma_td);
  test::DampedState s{-p.l0 * std::sin(p.gamma_td), y_td, apex_speed, -std::sqrt(2 * p.g * (apex_height - y_td)), 0};
  ReferenceGait g;
  const auto sample = [&](const test::DampedState& at) {
    const auto grf = reference_grf(p, at);
    g.l_min = std::min(g.l_min, std::hypot(at.x, at.y));
    g.peak_force = std::max(g.peak_force, std::hypot(grf[0], grf[1]));
  };
  g.l_min = p.l0;
  sample(s);
  bool loaded = reference_grf(p, s)[1] > 0;
  for (int n = 0; n < 1000000; ++n) {
    const test::DampedState next = rk4_step(f, s, dt);
    if (next.y <= 0) return g;
    if (loaded && reference_grf(p, next)[1] <= 0) {
      double lo = 0, hi = dt;
      test::DampedState at = next;
      while (hi - lo > 1e-15) {
        const double mid = 0.5 * (lo + hi);
        const test::DampedState t = rk4_step(f, s, mid);
        if (reference_grf(p, t)[1] <= 0) hi = mid, at = t;
        else lo = mid;
      }
      sample(at);
      g = {true, n * dt + hi, g.l_min, g.peak_force, at.x, at.y, at.vx, at.vy};
      return g;
    }
    loaded = loaded || reference_grf(p, next)[1] > 0;
    s = next;
    sample(s);
  }
  return g;
}

/// The cell `p` started at its first fixed point (found by the atlas search), so that the
/// run is periodic within a few strides.
ModelParams at_fixed_point(ModelParams p) {
  const FixedPointResult fps = find_fixed_points(p, RunOptions{}, FixedPointOptions{});
  REQUIRE(fps.found >= 1);
  p.apex_height = fps.points[0].apex_height;
  p.energy = energy_from_speed(p, fps.points[0].apex_speed);
  return p;
}

/// A damped (c = 5 N s/m) and torqued (tau = 5 N m) Seyfarth cell at gamma_td = 22 deg, started at
/// its first fixed point: a general right-hand side gait, periodic after 2 strides.
ModelParams damped_torqued_gait() {
  ModelParams p;
  p.gamma_td = 22 * kDeg;
  p.c = 5.0;
  p.tau = 5.0;
  return at_fixed_point(p);
}

/// Every gait field against the reference stride from the reported apex (a periodic run's
/// last stride starts at an apex within periodic_tol of it).
void check_against_reference(const ModelParams& p, const RunResult& r) {
  REQUIRE(r.reason == Reason::periodic);
  const ReferenceGait g = reference_stance(p, r.apex_height, r.apex_speed);
  REQUIRE(g.lifted_off);
  const double y_td = p.l0 * std::cos(p.gamma_td);
  const double t_fall = std::sqrt(2 * (r.apex_height - y_td) / p.g), t_rise = g.vy_lo / p.g;
  const double stride_time = g.stance_time + t_fall + t_rise;
  const double length = r.apex_speed * t_fall + g.x_lo + p.l0 * std::sin(p.gamma_td) + g.vx_lo * t_rise;
  CHECK(std::abs(r.stance_time - g.stance_time) < 1e-8);
  CHECK(std::abs(r.flight_time - (t_fall + t_rise)) < 1e-8);
  CHECK(std::abs(r.duty_factor - g.stance_time / stride_time) < 1e-8);
  CHECK(std::abs(r.stride_length - length) < 1e-7);
  CHECK(std::abs(r.average_speed - length / stride_time) < 1e-7);
  // Step-end sampling: |l''| dt^2 / 8 < 1e-7 m at dt = 1e-4 s; the force to 1e-6 relative.
  CHECK(std::abs(r.max_leg_compression - (p.l0 - g.l_min)) < 1e-7);
  CHECK(std::abs(r.peak_grf - g.peak_force / (p.m * p.g)) < 1e-6 * r.peak_grf);
  CHECK(std::abs(r.liftoff_angle - std::atan2(g.x_lo, g.y_lo) / kDeg) < 1e-6);
}

}  // namespace

TEST_CASE("gait: vertical hopping has the closed-form stance, flight, compression and peak force", "[gait]") {
  // gamma_td = 0 with a forward speed of about 1e-7 m/s (the least the energy resolves): the
  // hop is vertical to first order; the tiny forward speed grows from stride to stride, so the
  // apexes match within 1e-6 (not 1e-9) at stride 2.
  ModelParams p;
  p.gamma_td = 0.0;
  p.apex_height = 1.2;
  p.energy = energy_from_speed(p, 1e-7);
  RunOptions o;
  o.classify.periodic_tol = 1e-6;
  const RunResult r = simulate(p, o);
  REQUIRE(r.reason == Reason::periodic);
  REQUIRE(r.period == 1);
  // Touchdown at y = l0 with v0 = sqrt(2 g (y0 - l0)); the lowest point from energy:
  // m g y0 = m g (l0 - d) + k d^2 / 2, so d = (m g + sqrt((m g)^2 + 2 k m g (y0 - l0))) / k.
  const double w = p.m * p.g, v0 = std::sqrt(2 * p.g * (p.apex_height - p.l0));
  const double d = (w + std::sqrt(w * w + 2 * p.k * w * (p.apex_height - p.l0))) / p.k;
  const test::VerticalHop hop{p.m, p.k, p.g, p.l0, v0};
  const double flight = 2 * v0 / p.g;
  CHECK(std::abs(r.stance_time - hop.stance_time()) < 1e-9);
  CHECK(std::abs(r.flight_time - flight) < 1e-9);
  CHECK(std::abs(r.duty_factor - hop.stance_time() / (hop.stance_time() + flight)) < 1e-9);
  // Step-end sampling of the lowest point: within |y''| dt^2 / 8 = 4e-8 m (y'' = k d / m - g).
  CHECK(std::abs(r.max_leg_compression - d) < 1e-7);
  CHECK(std::abs(r.peak_grf - p.k * d / w) < p.k * 1e-7 / w);
  // The hop goes nowhere.
  CHECK(std::abs(r.stride_length) < 1e-6);
  CHECK(std::abs(r.average_speed) < 1e-5);
  CHECK(std::abs(r.liftoff_angle) < 1e-4);
}

TEST_CASE("gait: a passive running gait against the reference stance and its symmetry", "[gait]") {
  ModelParams p;  // the Seyfarth cell: k 20 kN/m, gamma_td 22 deg, E 1860 J
  p.gamma_td = 22 * kDeg;
  p = at_fixed_point(p);
  const RunResult r = simulate(p, RunOptions{});
  check_against_reference(p, r);
  // A passive period-1 gait is symmetric about mid-stance: it lifts off at the touchdown angle,
  // with the leg at its rest length, and rises as long as it fell.
  CHECK(std::abs(r.liftoff_angle - 22.0) < 1e-6);
  const double t_fall = std::sqrt(2 * (r.apex_height - touchdown_height(p)) / p.g);
  CHECK(std::abs(r.flight_time - 2 * t_fall) < 1e-8);
  CHECK(std::abs(r.stride_length - (2 * p.l0 * std::sin(p.gamma_td) + 2 * r.apex_speed * t_fall)) < 1e-7);
  // Definitions: duty factor and speed from the times and the length.
  CHECK(r.duty_factor == r.stance_time / (r.stance_time + r.flight_time));
  CHECK(r.average_speed == r.stride_length / (r.stance_time + r.flight_time));
  // The passive peak force is the spring's at the largest compression.
  CHECK(r.peak_grf == p.k * r.max_leg_compression / (p.m * p.g));
}

TEST_CASE("gait: a damped and torqued gait: the largest |GRF|, against the reference stance", "[gait]") {
  const ModelParams p = damped_torqued_gait();
  const RunResult r = simulate(p, RunOptions{});
  check_against_reference(p, r);
  // At l_min (ldot = 0) |GRF| = sqrt((k d)^2 + (tau / l)^2) > k d: the peak is above the spring's.
  CHECK(r.peak_grf > p.k * r.max_leg_compression / (p.m * p.g));
  // The trace's stance samples of the last stride (the same states, its own |GRF| and leg length).
  const Trace trace = trace_run(p, RunOptions{}, TraceOptions{});
  REQUIRE(identical(trace.result, r));
  const double t_last = trace.apexes.at(trace.apexes.size() - 2).t;
  double peak = 0, l_min = p.l0;
  for (const TraceSample& s : trace.samples)
    if (s.phase == 1 && s.t > t_last) peak = std::max(peak, std::hypot(s.grf_x, s.grf_y)), l_min = std::min(l_min, s.leg_length);
  CHECK(std::abs(r.peak_grf - peak / (p.m * p.g)) < 1e-12 * r.peak_grf);
  CHECK(std::abs(r.max_leg_compression - (p.l0 - l_min)) < 1e-12);
}

TEST_CASE("gait: the stride from the trace's apex positions and times", "[gait]") {
  ModelParams p;
  p.gamma_td = 22 * kDeg;
  TraceOptions opt;
  opt.samples = false;
  const Trace trace = trace_run(p, RunOptions{}, opt);
  const RunResult& r = trace.result;
  REQUIRE(r.outcome == Outcome::periodic);
  CHECK(identical(r, simulate(p, RunOptions{})));
  REQUIRE(trace.apexes.size() >= 2);
  const ApexRecord &a = trace.apexes[trace.apexes.size() - 2], &b = trace.apexes.back();
  CHECK(std::abs(r.stride_length - (b.x - a.x)) < 1e-9 * b.x);
  CHECK(std::abs(r.stance_time + r.flight_time - (b.t - a.t)) < 1e-9 * b.t);
}

TEST_CASE("gait: only periodic runs have gait quantities", "[gait]") {
  namespace cases = test::cases;
  const RunOptions o;
  for (const ModelParams& p : {cases::steep_leg(), cases::soft_vertical_leg(), cases::energy_below_start(),
                               cases::torque_drift(), cases::band_edge()}) {
    const RunResult r = simulate(p, o);
    INFO("reason " << name_of(r.reason));
    const bool periodic = r.outcome == Outcome::periodic;
    for (const double v : {r.peak_grf, r.stance_time, r.flight_time, r.duty_factor, r.stride_length,
                           r.max_leg_compression, r.liftoff_angle, r.average_speed})
      CHECK(std::isnan(v) != periodic);
  }
  CHECK(simulate(cases::band_edge(), o).reason == Reason::converging);  // periodic too
}

TEST_CASE("gait: both engines give the same gait bits on damped and torqued gaits", "[gait][batch]") {
  // Cells around a damped, torqued fixed point: periodic general lanes, so the batch's |GRF|
  // tracking (the general right-hand side only) meets the scalar engine's.
  const ModelParams base = damped_torqued_gait();
  std::vector<ModelParams> cells;
  for (int i = 0; i < 3 * kLanes; ++i) {
    ModelParams p = base;
    p.c = base.c * (1.0 + 0.01 * (i % 5));
    p.apex_height = base.apex_height + 1e-3 * (i % 7);
    if (i % 4 == 3) p.c = p.tau = 0.0;  // passive lanes in the same batch
    cells.push_back(p);
  }
  std::vector<RunResult> batch(cells.size());
  run_batch(RunOptions{}, cells.size(), [&](std::size_t i) { return cells[i]; }, batch.data());
  std::size_t periodic_general = 0;
  for (std::size_t i = 0; i < cells.size(); ++i) {
    INFO("cell " << i);
    const RunResult scalar = simulate(cells[i], RunOptions{});
    CHECK(identical(batch[i], scalar));
    periodic_general += scalar.outcome == Outcome::periodic && cells[i].c > 0;
  }
  CHECK(periodic_general > 0);
}

namespace {

/// The gait the atlas stores for every fixed point of `cell` (FixedPoint::gait) against the
/// reference stride from that fixed point, and against the basin run started there where it is
/// periodic (at once, even at an unstable fixed point: its last stride then starts within
/// periodic_tol of the fixed point).
void check_atlas_gait(const ModelParams& cell) {
  const FixedPointResult fps = find_fixed_points(cell, RunOptions{}, FixedPointOptions{});
  REQUIRE(!fps.points.empty());
  int periodic_runs = 0;
  for (const FixedPoint& fp : fps.points) {
    INFO("fixed point at y = " << fp.apex_height << " m");
    RunResult r = fp.gait;
    r.reason = Reason::periodic;
    r.apex_height = fp.apex_height;
    r.apex_speed = fp.apex_speed;
    check_against_reference(cell, r);
    ModelParams start = cell;
    start.apex_height = fp.apex_height;
    start.energy = energy_from_speed(start, fp.apex_speed);
    const RunResult run = simulate(start, RunOptions{});
    if (run.reason != Reason::periodic) continue;
    ++periodic_runs;
    CHECK(std::abs(run.peak_grf - r.peak_grf) < 1e-7);
    CHECK(std::abs(run.stance_time - r.stance_time) < 1e-9);
    CHECK(std::abs(run.flight_time - r.flight_time) < 1e-7);
    CHECK(std::abs(run.duty_factor - r.duty_factor) < 1e-7);
    CHECK(std::abs(run.stride_length - r.stride_length) < 1e-7);
    CHECK(std::abs(run.max_leg_compression - r.max_leg_compression) < 1e-7);
    CHECK(std::abs(run.liftoff_angle - r.liftoff_angle) < 1e-6);
    CHECK(std::abs(run.average_speed - r.average_speed) < 1e-7);
  }
  CHECK(periodic_runs > 0);
  // In the atlas's columns: the gait of each kept fixed point, NaN past the last.
  const std::size_t kept = fps.points.size() + 1;
  const Atlas a = atlas_of(atlas_columns(std::span<const FixedPointResult>(&fps, 1), kept), kept);
  for (std::size_t i = 0; i < kept; ++i) {
    const bool has = i < fps.points.size();
    CHECK(std::isnan(a.peak_grf[i]) != has);
    CHECK(std::isnan(a.average_speed[i]) != has);
    if (has) CHECK(std::memcmp(&a.stance_time[i], &fps.points[i].gait.stance_time, sizeof(double)) == 0);
  }
}

}  // namespace

TEST_CASE("gait: the atlas's gait of each fixed point against the reference stride from it", "[gait][fixedpoints]") {
  ModelParams p;  // the Seyfarth cell (k 20 kN/m, gamma_td 22 deg, E 1860 J)
  p.gamma_td = 22 * kDeg;
  SECTION("1-D map") { check_atlas_gait(p); }
  SECTION("2-D map: damped and torqued") {
    p.c = 5.0;
    p.tau = 5.0;
    check_atlas_gait(p);
  }
}

TEST_CASE("gait: damped, torqued runs moved into the drain's half-width batch in their last stance", "[gait][batch]") {
  // Four copies of a damped, torqued run at its fixed point (periodic after 2 strides, 3,616
  // RK4 steps with its events) behind four soft vertical legs that collapse in their first
  // stance (after 2,984-3,201 steps for k = 100-685 N/m): when the legs are down, the four
  // runs move to the half-width batch in the middle of their last stance. The scan moves that
  // moment through the stance; where it falls after the stance's largest |GRF|, the peak force
  // is right only if the move carried the stance's samples along.
  const ModelParams gait = damped_torqued_gait();
  std::size_t periodic = 0;
  constexpr int kScan = 40;
  for (int scan = 0; scan < kScan; ++scan) {
    ModelParams leg = test::cases::soft_vertical_leg();
    leg.k = 100.0 + 15.0 * scan;
    std::vector<ModelParams> cells(kLanes / 2, leg);
    cells.resize(kLanes, gait);
    std::vector<RunResult> batch(cells.size());
    run_batch(
        RunOptions{}, cells.size(), [&](std::size_t i) { return cells[i]; }, batch.data());
    for (std::size_t i = 0; i < cells.size(); ++i) {
      INFO("scan " << scan << ", cell " << i);
      const RunResult scalar = simulate(cells[i], RunOptions{});
      REQUIRE(identical(batch[i], scalar));
      periodic += i >= cells.size() / 2 && scalar.outcome == Outcome::periodic && std::isfinite(scalar.peak_grf);
    }
  }
  CHECK(periodic == std::size_t(kScan) * kLanes / 2);
}
