#include "slipsweep/engine.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace slipsweep {

EventLocation locate_event(const StanceCoeffs<double>& p, const StanceState<double>& start,
                           const StanceState<double>& end, bool loaded, double dt, double event_tol) {
  const auto f = [&p](const StanceState<double>& y) { return stance_rhs(p, y); };
  return bisect_event<1>(end, loaded, dt, event_tol, [&](const auto& mid, auto& out) {
    const StanceState<double> trial = rk4_step(f, start, mid[0]);
    out[0] = {trial, ground_reaction_y(p, trial)};
  });
}

bool RunTracker::start(const ModelParams& p, const RunOptions& o) {
  coeffs_ = stance_coeffs(p);
  params_ = p;
  passive_ = is_passive(coeffs_);
  classify_ = o.classify;
  g_ = p.g;
  l0_ = p.l0;
  y_td_ = touchdown_height(p);
  x_td_ = touchdown_offset(p);
  max_apex_ = o.classify.max_apex_height * p.l0;
  speed_scale_ = 1.0 / std::sqrt(p.g * p.l0);
  timeout_steps_ = slipsweep::timeout_steps(o.integrator, half_period(p.m, p.k));
  loaded_td_ = ground_reaction_y(coeffs_, stance_state(x_td_, y_td_, 0.0, 0.0)) > 0.0;
  apex_index_ = 0;
  result_ = RunResult{};

  const double v0 = start_speed(p);
  current_ = {p.apex_height, v0};
  if (std::isnan(v0)) {  // E < m g y0: no start apex exists
    finish(Reason::no_start, 0, {p.apex_height, 0.0});
    result_.apex_speed = std::nan("");
    return false;
  }
  history_[0] = current_;
  // The start apex goes through the fall checks only.
  if (current_.height <= y_td_) {
    finish(Reason::flight_ground, 1, current_);
    return false;
  }
  if (current_.speed <= 0.0) {
    finish(Reason::backward, 1, current_);
    return false;
  }
  return true;
}

StanceState<double> RunTracker::touchdown() const {
  return stance_state(x_td_, y_td_, current_.speed, -std::sqrt(2.0 * g_ * (current_.height - y_td_)));
}

void RunTracker::finish(Reason r, std::uint32_t strides, const Apex& a) {
  result_.outcome = outcome_of(r);
  result_.reason = r;
  result_.strides = strides;
  result_.apex_height = a.height;
  result_.apex_speed = a.speed;
}

bool RunTracker::matches(const Apex& a, const Apex& b, double tol) const {
  return std::abs(a.height - b.height) / l0_ <= tol && std::abs(a.speed - b.speed) * speed_scale_ <= tol;
}

std::uint32_t RunTracker::minimal_period(std::uint32_t n, std::uint32_t p) const {
  for (std::uint32_t d = 1; d < p; ++d) {
    if (p % d != 0) continue;
    bool cycle = true;
    for (std::uint32_t i = 0; i < p && cycle; ++i) cycle = matches(apex(n - i), apex(n - i - d), classify_.cycle_tol);
    if (cycle) return d;
  }
  return p;
}

namespace {
/// One component of the converging test: D0, D1, D2 are its signed lag-p differences in
/// normalized units, newest first. Settled: |D0| <= periodic_tol (offset 0). Contracting:
/// lam = D0/D1 and lam' = D1/D2 with |lam| < 1 and |lam - lam'| <= 0.1 (1 - |lam|), and an
/// extrapolated distance |D0 lam / (1 - lam)| <= converge_tol; `ratio` = lam / (1 - lam), the
/// factor that takes the newest difference to the remaining distance (a geometric series).
bool component_converges(double d0, double d1, double d2, const ClassifyOptions& c, double& ratio) {
  ratio = 0.0;
  if (std::abs(d0) <= c.periodic_tol) return true;
  const double lam = d0 / d1, lam_before = d1 / d2;
  if (!(std::abs(lam) < 1.0) || !(std::abs(lam - lam_before) <= 0.1 * (1.0 - std::abs(lam)))) return false;
  ratio = lam / (1.0 - lam);
  return std::abs(d0 * ratio) <= c.converge_tol;
}
}  // namespace

bool RunTracker::converging(std::uint32_t n, std::uint32_t p, Apex& limit) const {
  const Apex &z0 = apex(n), &z1 = apex(n - p), &z2 = apex(n - 2 * p), &z3 = apex(n - 3 * p);
  const double sy = 1.0 / l0_, sv = speed_scale_;  // to normalized units
  double ry = 0.0, rv = 0.0;
  if (!component_converges((z0.height - z1.height) * sy, (z1.height - z2.height) * sy, (z2.height - z3.height) * sy,
                           classify_, ry) ||
      !component_converges((z0.speed - z1.speed) * sv, (z1.speed - z2.speed) * sv, (z2.speed - z3.speed) * sv,
                           classify_, rv))
    return false;
  // The limit z_n + D0 lam / (1 - lam) per component (z_n for a settled one: ratio 0).
  limit = {z0.height + (z0.height - z1.height) * ry, z0.speed + (z0.speed - z1.speed) * rv};
  return true;
}

bool RunTracker::on_liftoff(const StanceState<double>& lo, const StanceSummary& stance) {
  const Apex from = current_;
  ++apex_index_;
  current_ = apex_after_liftoff(lo, g_);
  if (check_apex(current_)) return true;
  if (result_.outcome == Outcome::periodic) set_gait(result_, params_, from, x_td_, y_td_, stance, lo);
  return false;
}

void set_gait(RunResult& r, const ModelParams& p, const Apex& from, double x_td, double y_td,
              const StanceSummary& stance, const StanceState<double>& lo) {
  // Flight in closed form: apex to touchdown, liftoff to the next apex (its vertex; at the
  // liftoff itself when the vertex lies before it, as in trace).
  const double t_fall = std::sqrt(2.0 * (from.height - y_td) / p.g);
  const double t_rise = std::max(0.0, lo.vy / p.g);
  r.stance_time = stance.time;
  r.flight_time = t_fall + t_rise;
  const double stride_time = r.stance_time + r.flight_time;
  r.duty_factor = r.stance_time / stride_time;
  // Forward distance: the falling flight, the stance (x' relative to the foot), the rising flight.
  r.stride_length = from.speed * t_fall + (lo.x - x_td) + lo.vx * t_rise;
  r.average_speed = r.stride_length / stride_time;
  const double l_min = std::sqrt(stance.min_leg_sq);
  r.max_leg_compression = p.l0 - l_min;
  // The peak force: the spring's k (l0 - l_min) for a passive leg, else the largest |GRF| sampled.
  const double peak = is_passive(p) ? p.k * (p.l0 - l_min) : std::sqrt(stance.max_grf_sq);
  r.peak_grf = peak / (p.m * p.g);
  r.liftoff_angle = std::atan2(lo.x, lo.y) * (180.0 / std::numbers::pi);
}

bool RunTracker::check_apex(const Apex& a) {
  const std::uint32_t n = apex_index_;
  if (!std::isfinite(a.height) || !std::isfinite(a.speed) || a.height > max_apex_) {
    finish(Reason::unbounded, n, a);
    return false;
  }
  if (a.height <= y_td_) {  // the leg cannot reach the ground: falls in the next flight
    finish(Reason::flight_ground, n + 1, a);
    return false;
  }
  if (a.speed <= 0.0) {
    finish(Reason::backward, n, a);
    return false;
  }
  history_[n % kHistory] = a;
  // Period test: the smallest p with apex n ~ n-p ~ n-2p, reported at its minimal period.
  for (std::uint32_t per = 1; per <= classify_.max_period && 2 * per <= n; ++per) {
    if (matches(a, apex(n - per), classify_.periodic_tol) &&
        matches(apex(n - per), apex(n - 2 * per), classify_.periodic_tol)) {
      finish(Reason::periodic, n, a);
      result_.period = static_cast<std::uint8_t>(minimal_period(n, per));
      return false;
    }
  }
  if (n < classify_.max_strides) return true;
  // Budget used: converging when some lag p contracts steadily toward a cycle, else budget.
  for (std::uint32_t per = 1; per <= classify_.max_period && 3 * per <= n; ++per) {
    Apex limit;
    if (converging(n, per, limit)) {
      finish(Reason::converging, n, limit);
      result_.period = static_cast<std::uint8_t>(per);
      return false;
    }
  }
  finish(Reason::budget, n, a);
  return false;
}

void RunTracker::on_stance_failure(StanceEndKind kind) {
  const std::uint32_t n = stride();
  switch (kind) {
    case StanceEndKind::ground: finish(Reason::stance_ground, n, current_); break;
    case StanceEndKind::timeout: finish(Reason::stance_timeout, n, current_); break;
    default: finish(Reason::unbounded, n, current_); break;
  }
}

RunResult simulate(const ModelParams& p, const RunOptions& o) {
  RunTracker run;
  if (!run.start(p, o)) return run.result();
  for (;;) {
    std::uint64_t steps = 0;
    StanceState<double> end{};
    const StanceState<double> td = run.touchdown();
    StanceSummary stance;
    stance.add(run.coeffs(), run.passive(), 0.0, td);
    const StanceEndKind kind = integrate_stance(
        run.coeffs(), td, run.loaded_at_touchdown(), o.integrator, run.timeout_steps(), steps, end,
        [&](double t, const StanceState<double>& s) { stance.add(run.coeffs(), run.passive(), t, s); });
    run.add_steps(steps);
    if (kind != StanceEndKind::liftoff) {
      run.on_stance_failure(kind);
      return run.result();
    }
    if (!run.on_liftoff(end, stance)) return run.result();
  }
}

namespace {
/// One stride; with `gait` its stance is summarized and the gait quantities set.
StrideOutcome one_stride(const ModelParams& p, const RunOptions& o, RunResult* gait) {
  StrideOutcome out;
  RunTracker run;  // its start checks and touchdown state; the classification is not used
  if (!run.start(p, o)) return out;
  StanceState<double> end{};
  const StanceState<double> td = run.touchdown();
  StanceSummary stance;
  if (gait) stance.add(run.coeffs(), run.passive(), 0.0, td);
  const StanceEndKind kind = integrate_stance(run.coeffs(), td, run.loaded_at_touchdown(), o.integrator,
                                              run.timeout_steps(), out.steps, end,
                                              [&](double t, const StanceState<double>& s) {
                                                if (gait) stance.add(run.coeffs(), run.passive(), t, s);
                                              });
  if (kind != StanceEndKind::liftoff) return out;
  out.next = apex_after_liftoff(end, p.g);
  out.feasible = valid_next_apex(p, o, out.next);
  // From the start apex the run itself starts at (RunTracker::start: height, start_speed).
  if (gait && out.feasible)
    set_gait(*gait, p, {p.apex_height, start_speed(p)}, touchdown_offset(p), touchdown_height(p), stance, end);
  return out;
}
}  // namespace

StrideOutcome stride(const ModelParams& p, const RunOptions& o) { return one_stride(p, o, nullptr); }
StrideOutcome stride(const ModelParams& p, const RunOptions& o, RunResult& gait) { return one_stride(p, o, &gait); }

}  // namespace slipsweep
