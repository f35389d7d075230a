#include "slipsweep/trace.hpp"

#include "text_format.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

namespace slipsweep {

namespace {

TraceSample flight_sample(double t, double x, double y, double vx, double vy, double l0) {
  return {t, x, y, vx, vy, 0, l0, 0.0, 0.0, std::nan("")};
}

TraceSample stance_sample(const StanceCoeffs<double>& c, double t, double foot, const StanceState<double>& s) {
  const GroundReaction<double> grf = ground_reaction(c, s);
  return {t, foot + s.x, s.y, s.vx, s.vy, 1, leg_length(s), grf.x, grf.y, foot};
}

/// Collects the samples of one trace under the sample cap.
class Recorder {
 public:
  Recorder(const ModelParams& p, const RunOptions& o, const TraceOptions& opt, std::vector<TraceSample>& out)
      : p_(p), o_(o), opt_(opt), out_(out) {}

  /// Ballistic flight from (t0, x0, y0, vx, vy0): samples at t0 + i flight_dt for i >= first
  /// while i flight_dt < duration. Sample times are i * dt (no accumulated sum).
  void flight(double t0, double x0, double y0, double vx, double vy0, double duration, std::uint64_t first) {
    const double dt = opt_.flight_dt;
    reserve(static_cast<std::size_t>(std::min(1e18, std::ceil(duration / dt))) + 1);
    for (std::uint64_t i = first;; ++i) {
      const double s = double(i) * dt;
      if (!(s < duration)) break;
      out_.push_back(flight_sample(t0 + s, x0 + vx * s, y0 + vy0 * s - 0.5 * p_.g * s * s, vx, vy0 - p_.g * s, p_.l0));
    }
  }
  void apex(double t, double x, const Apex& a) {
    if (!std::isfinite(a.height)) return;
    reserve(1);
    out_.push_back(flight_sample(t, x, a.height, a.speed, 0.0, p_.l0));
  }
  void stance(const StanceCoeffs<double>& c, double t, double foot, const StanceState<double>& s) {
    reserve(1);
    out_.push_back(stance_sample(c, t, foot, s));
  }
  std::uint32_t stride = 1;

 private:
  void reserve(std::size_t n) {
    if (n <= opt_.max_samples && out_.size() <= opt_.max_samples - n) return;
    throw InputError("trace: more than " + std::to_string(opt_.max_samples) + " samples by stride " +
                     std::to_string(stride) + " (one per RK4 step of integrator.dt = " + significant(o_.integrator.dt, 6) +
                     " s in stance, one per --flight-dt = " + significant(opt_.flight_dt, 6) +
                     " s in flight); record fewer strides with --strides N or only the apexes with --apexes");
  }
  const ModelParams& p_;
  const RunOptions& o_;
  const TraceOptions& opt_;
  std::vector<TraceSample>& out_;
};

}  // namespace

Trace trace_run(const ModelParams& p, const RunOptions& o, const TraceOptions& opt) {
  if (!(std::isfinite(opt.flight_dt) && opt.flight_dt > 0))
    throw InputError("--flight-dt " + significant(opt.flight_dt, 6) + ": must be a positive number of seconds");
  const double y_td = touchdown_height(p);
  Apex apex{p.apex_height, start_speed(p)};
  if (opt.samples && apex.height > y_td) {
    // The flight from the start apex down to touchdown and back up to the same height.
    const double per_flight = 2.0 * std::sqrt(2.0 * (apex.height - y_td) / p.g) / opt.flight_dt;
    if (per_flight > double(kMaxFlightSamples))
      throw InputError("--flight-dt " + significant(opt.flight_dt, 6) + ": gives about " + significant(std::ceil(per_flight), 6) +
                       " samples per flight (at most " + std::to_string(kMaxFlightSamples) +
                       "); use a larger value (the default is 2e-3 s)");
  }

  Trace trace;
  trace.params = p;
  Recorder rec(p, o, opt, trace.samples);
  const auto energy = [&](const Apex& a) { return p.m * p.g * a.height + 0.5 * p.m * a.speed * a.speed; };
  const auto recording = [&](std::uint32_t stride) { return opt.strides == 0 || stride <= opt.strides; };
  RunTracker run;
  const bool started = run.start(p, o);
  double t = 0.0, x = 0.0;  // time and position of the current apex
  if (std::isfinite(apex.speed)) trace.apexes.push_back({0, t, x, apex.height, apex.speed, energy(apex)});
  if (!started) {
    if (opt.samples && std::isfinite(apex.speed)) rec.apex(0, 0, apex);
  } else {
    const StanceCoeffs<double>& coeffs = run.coeffs();
    for (std::uint32_t stride = 1;; ++stride) {
      const bool record = recording(stride), sample = record && opt.samples;
      rec.stride = stride;
      // Descending flight from the apex to touchdown, in closed form (the first sample is the apex).
      const double t_fall = std::sqrt(2.0 * (apex.height - y_td) / p.g);
      if (sample) rec.flight(t, x, apex.height, apex.speed, 0.0, t_fall, 0);
      const StanceState<double> td = run.touchdown();
      const double t_td = t + t_fall;
      const double foot = x + apex.speed * t_fall - td.x;
      if (sample) rec.stance(coeffs, t_td, foot, td);
      // Stance: every step end and the event state.
      std::uint64_t steps = 0;
      double t_stance = 0.0;
      StanceState<double> end{};
      StanceSummary summary;  // as simulate() takes it: the run's gait quantities
      summary.add(coeffs, run.passive(), 0.0, td);
      const StanceEndKind kind = integrate_stance(coeffs, td, run.loaded_at_touchdown(), o.integrator,
                                                  run.timeout_steps(), steps, end,
                                                  [&](double ts, const StanceState<double>& s) {
                                                    t_stance = ts;
                                                    summary.add(coeffs, run.passive(), ts, s);
                                                    if (sample) rec.stance(coeffs, t_td + ts, foot, s);
                                                  });
      run.add_steps(steps);
      if (kind != StanceEndKind::liftoff) {
        run.on_stance_failure(kind);
        break;
      }
      const bool go_on = run.on_liftoff(end, summary);
      // Ascending flight from liftoff to the apex (the vertex may lie before liftoff).
      const double t_lo = t_td + t_stance;
      const double t_rise = std::max(0.0, end.vy / p.g);
      const double x_lo = foot + end.x;
      if (sample) rec.flight(t_lo, x_lo, end.y, end.vx, end.vy, t_rise, 1);
      apex = apex_after_liftoff(end, p.g);
      t = t_lo + t_rise;
      x = x_lo + end.vx * t_rise;
      if (record) trace.apexes.push_back({stride, t, x, apex.height, apex.speed, energy(apex)});
      // The apex that closes the recording (the next stride's descent would start with it).
      if (sample && (!go_on || !recording(stride + 1))) rec.apex(t, x, apex);
      if (!go_on) break;
    }
  }
  trace.result = run.result();
  trace.strides_recorded = opt.strides == 0 ? trace.result.strides : std::min(opt.strides, trace.result.strides);
  return trace;
}

}  // namespace slipsweep
