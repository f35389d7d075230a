#include "slipsweep/trace.hpp"

#include <cmath>

namespace slipsweep {

bool first_stride(const ModelParams& p, const RunOptions& o, Apex& to, std::uint64_t& steps) {
  RunTracker run;
  if (!run.start(p, o)) return false;
  StanceState<double> lo{};
  const StanceEndKind kind = integrate_stance(run.coeffs(), run.touchdown(), run.loaded_at_touchdown(), o.integrator,
                                              run.timeout_steps(), steps, lo, [](double, const StanceState<double>&) {});
  if (kind != StanceEndKind::liftoff) return false;
  to = apex_after_liftoff(lo, p.g);
  return true;
}

namespace {

TraceSample flight_sample(double t, double x, double y, double vx, double vy, double l0) {
  return {t, x, y, vx, vy, 0, l0, 0.0, 0.0, std::nan("")};
}

TraceSample stance_sample(const ModelParams& p, double t, double foot, const StanceState<double>& s) {
  const StanceCoeffs<double> c = stance_coeffs(p);
  const GroundReaction<double> grf = ground_reaction(c, s);
  return {t, foot + s.x, s.y, s.vx, s.vy, 1, leg_length(s), grf.x, grf.y, foot};
}

}  // namespace

Trace trace_run(const ModelParams& p, const RunOptions& o, double flight_dt, std::uint32_t max_strides) {
  Trace trace{p, {}, {}};
  RunTracker run;
  const bool started = run.start(p, o);
  double t = 0.0, x = 0.0;  // time and position of the current apex
  Apex apex{p.apex_height, start_speed(p)};
  const double y_td = p.l0 * std::cos(p.gamma_td);
  if (!started) {
    if (std::isfinite(apex.speed)) trace.samples.push_back(flight_sample(0, 0, apex.height, apex.speed, 0, p.l0));
    trace.result = run.result();
    return trace;
  }
  for (std::uint32_t stride = 1;; ++stride) {
    // Descending flight from the apex to touchdown, in closed form.
    const double t_fall = std::sqrt(2.0 * (apex.height - y_td) / p.g);
    for (double s = 0.0; s < t_fall; s += flight_dt)
      trace.samples.push_back(flight_sample(t + s, x + apex.speed * s, apex.height - 0.5 * p.g * s * s, apex.speed,
                                            -p.g * s, p.l0));
    const StanceState<double> td = run.touchdown();
    const double t_td = t + t_fall;
    const double foot = x + apex.speed * t_fall - td.x;
    trace.samples.push_back(stance_sample(p, t_td, foot, td));
    // Stance, every step end.
    std::uint64_t steps = 0;
    StanceState<double> end{};
    const StanceEndKind kind =
        integrate_stance(run.coeffs(), td, run.loaded_at_touchdown(), o.integrator, run.timeout_steps(), steps, end,
                         [&](double ts, const StanceState<double>& s) {
                           trace.samples.push_back(stance_sample(p, t_td + ts, foot, s));
                         });
    run.add_steps(steps);
    const double t_lo = trace.samples.back().t;
    if (kind != StanceEndKind::liftoff) {
      run.on_stance_failure(kind);
      break;
    }
    const bool go_on = run.on_liftoff(end) && (max_strides == 0 || stride < max_strides);
    // Ascending flight from liftoff to the apex (the vertex may lie before liftoff).
    const double t_rise = std::max(0.0, end.vy / p.g);
    const double x_lo = foot + end.x;
    for (double s = flight_dt; s < t_rise; s += flight_dt)
      trace.samples.push_back(flight_sample(t_lo + s, x_lo + end.vx * s, end.y + end.vy * s - 0.5 * p.g * s * s,
                                            end.vx, end.vy - p.g * s, p.l0));
    apex = apex_after_liftoff(end, p.g);
    t = t_lo + t_rise;
    x = x_lo + end.vx * t_rise;
    if (!go_on) {
      if (std::isfinite(apex.height)) trace.samples.push_back(flight_sample(t, x, apex.height, apex.speed, 0, p.l0));
      break;
    }
  }
  trace.result = run.result();
  return trace;
}

ReturnMap sample_return_map(const ModelParams& p, const RunOptions& o, std::size_t samples) {
  ReturnMap map;
  map.params = p;
  map.y_touchdown = p.l0 * std::cos(p.gamma_td);
  map.y_max = p.energy / (p.m * p.g);
  for (std::size_t i = 0; i < samples; ++i) {
    ModelParams q = p;
    q.apex_height = map.y_touchdown + (map.y_max - map.y_touchdown) * (double(i) + 0.5) / double(samples);
    Apex to{std::nan(""), std::nan("")};
    std::uint64_t steps = 0;
    if (!first_stride(q, o, to, steps)) to = {std::nan(""), std::nan("")};
    map.apex_height_in.push_back(q.apex_height);
    map.apex_height_out.push_back(to.height);
    map.apex_speed_out.push_back(to.speed);
  }
  return map;
}

}  // namespace slipsweep
