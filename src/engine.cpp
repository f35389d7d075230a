#include "slipsweep/engine.hpp"

#include <cmath>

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

bool RunTracker::matches(const Apex& a, const Apex& b) const {
  return std::abs(a.height - b.height) / l0_ <= classify_.periodic_tol &&
         std::abs(a.speed - b.speed) * speed_scale_ <= classify_.periodic_tol;
}

bool RunTracker::on_liftoff(const StanceState<double>& lo) {
  ++apex_index_;
  current_ = apex_after_liftoff(lo, g_);
  return check_apex(current_);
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
  constexpr std::size_t ring = 2 * kMaxPeriodLimit + 1;
  history_[n % ring] = a;
  for (std::uint32_t per = 1; per <= classify_.max_period && 2 * per <= n; ++per) {
    const Apex& back1 = history_[(n - per) % ring];
    const Apex& back2 = history_[(n - 2 * per) % ring];
    if (matches(a, back1) && matches(back1, back2)) {
      finish(Reason::periodic, n, a);
      result_.period = static_cast<std::uint8_t>(per);
      return false;
    }
  }
  if (n >= classify_.max_strides) {
    finish(Reason::budget, n, a);
    return false;
  }
  return true;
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
    const StanceEndKind kind = integrate_stance(run.coeffs(), run.touchdown(), run.loaded_at_touchdown(),
                                                o.integrator, run.timeout_steps(), steps, end,
                                                [](double, const StanceState<double>&) {});
    run.add_steps(steps);
    if (kind != StanceEndKind::liftoff) {
      run.on_stance_failure(kind);
      return run.result();
    }
    if (!run.on_liftoff(end)) return run.result();
  }
}

}  // namespace slipsweep
