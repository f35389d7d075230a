#pragma once
/// @file engine.hpp
/// The single-run engine: closed-form flight, RK4 stance with event bisection, and the
/// outcome classifier. The batch engine (batch.hpp) reuses every piece here per lane, so the
/// two give the same result for every cell.
///
/// Events in stance (checked at the end of every RK4 step of length dt):
///  - ground contact: y <= 0;
///  - liftoff: ground_reaction_y <= 0 after the leg has loaded, i.e. ground_reaction_y > 0
///    held at touchdown or at an earlier step end (for c = tau = 0 the force is exactly 0
///    at touchdown: that is not a liftoff). ground_reaction_y is computed from the state's
///    inverse leg length u (stance.hpp), in both engines.
/// When either predicate holds at a step end, the step is re-taken from its start with
/// length s, bisecting the bracket [0, dt] on s until it is no wider than event_tol [s];
/// the event state is the one at the bracket's upper end (the predicate holds there).
/// The predicate is the OR of both events, so the earlier event wins; when both hold at the
/// final state, ground contact wins. Each re-taken step counts as one RK4 step.

#include <algorithm>
#include <array>
#include <utility>
#include <cmath>
#include <cstdint>
#include <limits>

#include "slipsweep/model.hpp"
#include "slipsweep/fields.hpp"
#include "slipsweep/rk4.hpp"
#include "slipsweep/stance.hpp"

namespace slipsweep {

/// How a stance ended.
enum class StanceEndKind : std::uint8_t { liftoff, ground, timeout, nonfinite };

/// Result of a located event: the state at the bracket's upper end and the step length.
struct EventLocation {
  StanceState<double> state;
  double s = 0.0;               ///< step length from the step start to the event [s]
  std::uint32_t steps = 0;      ///< RK4 steps taken by the bisection
  bool ground = false;          ///< true: y <= 0 at the event; false: liftoff
};

/// The event predicate (see the file comment) from a state's height y [m] and vertical
/// ground reaction grf_y [N]: the one definition both engines use.
inline bool event_holds(double y, double grf_y, bool loaded) { return y <= 0.0 || (loaded && grf_y <= 0.0); }

/// True when an event predicate holds in `s`.
inline bool event_predicate(const StanceCoeffs<double>& p, const StanceState<double>& s, bool loaded) {
  return s.y <= 0.0 || (loaded && ground_reaction_y(p, s) <= 0.0);  // event_holds, grf_y only when needed
}

/// The bisection bracket [lo, hi] of an event on the step length [s]: the predicate is
/// false at lo (lo = 0 is the accepted step start) and true at hi.
struct EventBracket {
  double lo = 0.0;
  double hi = 0.0;
  /// Whether the bracket is still wider than event_tol [s].
  bool open(double event_tol) const { return hi - lo > event_tol; }
  /// The next trial step length.
  double mid() const { return 0.5 * (lo + hi); }
  /// The bracket after the trial at mid(): [lo, mid] when the predicate holds there, else [mid, hi].
  EventBracket after(bool holds) const { return holds ? EventBracket{lo, mid()} : EventBracket{mid(), hi}; }
};

/// Bisection of an event inside the step [0, dt] whose full step's state `end` satisfies
/// the predicate, evaluating `Levels` levels of the bisection tree per call of
/// `trials(mid, out)`: mid[0 .. 2^Levels - 2] are the midpoints of the heap-ordered subtree
/// under the current bracket (node n has children 2n+1 when the predicate holds, 2n+2 when
/// not), and `trials` fills out[n] with the state at step length mid[n] and its vertical
/// ground reaction. The walk down the tree takes the same midpoints and decisions for any
/// Levels, so the scalar engine (Levels = 1) and the batch look-ahead give the same event.
template <int Levels, class Trials>
EventLocation bisect_event(const StanceState<double>& end, bool loaded, double dt, double event_tol,
                           Trials&& trials) {
  constexpr int nodes = (1 << Levels) - 1;
  EventLocation ev{end, dt, 0, false};
  EventBracket bracket{0.0, dt};
  std::array<double, nodes> mid{};
  std::array<std::pair<StanceState<double>, double>, nodes> out{};
  while (bracket.open(event_tol)) {
    // Midpoints of the subtree under the bracket.
    std::array<EventBracket, nodes> node{};
    node[0] = bracket;
    for (int n = 0; n < nodes; ++n) {
      mid[n] = node[n].mid();
      if (2 * n + 2 < nodes) node[2 * n + 1] = node[n].after(true), node[2 * n + 2] = node[n].after(false);
    }
    trials(mid, out);
    // Walk down: one decision per level while the bracket is open.
    for (int n = 0; n < nodes && bracket.open(event_tol);) {
      ++ev.steps;
      const bool holds = event_holds(out[n].first.y, out[n].second, loaded);
      bracket = bracket.after(holds);
      if (holds) ev.state = out[n].first;
      n = holds ? 2 * n + 1 : 2 * n + 2;
    }
  }
  ev.s = bracket.hi;
  ev.ground = ev.state.y <= 0.0;
  return ev;
}

/// Scalar bisection of an event inside the step [0, dt] that starts at `start`; `end` is
/// the full step's state, where the predicate holds.
EventLocation locate_event(const StanceCoeffs<double>& p, const StanceState<double>& start,
                           const StanceState<double>& end, bool loaded, double dt, double event_tol);

/// An apex: the vertex of a flight parabola.
struct Apex {
  double height = 0.0;  ///< [m]
  double speed = 0.0;   ///< forward speed [m/s]
};

/// Apex of the flight that follows a liftoff state: (y + vy^2/(2 g), vx).
inline Apex apex_after_liftoff(const StanceState<double>& lo, double g) {
  return {lo.y + lo.vy * lo.vy / (2.0 * g), lo.vx};
}

/// What the gait quantities need of one stance, taken over its samples: the touchdown state,
/// every accepted RK4 step end and the event state (both engines sample the same states).
struct StanceSummary {
  double time = 0.0;                                            ///< touchdown to the event [s]
  double min_leg_sq = std::numeric_limits<double>::infinity();  ///< smallest x'^2 + y^2 [m^2]
  double max_grf_sq = 0.0;  ///< largest |GRF|^2 [N^2], tracked for damped or torqued cells only
  /// Take the sample `s` at time t [s] from touchdown; `passive`: c = tau = 0 (the peak force is
  /// then k (l0 - l_min), and |GRF| is not needed).
  void add(const StanceCoeffs<double>& p, bool passive, double t, const StanceState<double>& s) {
    time = t;
    min_leg_sq = std::min(min_leg_sq, leg_length_sq(s));
    if (!passive) max_grf_sq = std::max(max_grf_sq, ground_reaction_sq(p, s));
  }
};

/// The quantities of one stride, apex to apex (docs/model.md, "Gait quantities"), written into
/// the gait fields of `r`: from the apex `from` it starts at, the touchdown offset x_td [m]
/// and height y_td [m], its stance and the liftoff state `lo`.
void set_gait(RunResult& r, const ModelParams& p, const Apex& from, double x_td, double y_td,
              const StanceSummary& stance, const StanceState<double>& lo);

/// The state machine of one run, shared by the scalar and the batch engine: it owns the
/// apex history and the classification; the engines only integrate stances.
class RunTracker {
 public:
  /// Begin a run. Returns false when it ended at the start apex (invalid, or a fall check).
  bool start(const ModelParams& p, const RunOptions& o);
  /// Stance start from the current apex: x' = -l0 sin gamma_td, y = l0 cos gamma_td,
  /// vx = apex speed, vy = -sqrt(2 g (apex height - y)), u = 1/sqrt(x'^2 + y^2).
  StanceState<double> touchdown() const;
  /// Whether the leg is loaded at touchdown (ground_reaction_y > 0 at the touchdown position).
  bool loaded_at_touchdown() const { return loaded_td_; }
  /// Whether the cell is passive (c = tau = 0): the StanceSummary::add argument.
  bool passive() const { return passive_; }
  /// Feed a liftoff state and the summary of its stance; returns false when the run ended at
  /// the apex it gives (a periodic end stores the gait quantities of this stride).
  bool on_liftoff(const StanceState<double>& lo, const StanceSummary& stance);
  /// End the run for a stance that ended otherwise than by liftoff.
  void on_stance_failure(StanceEndKind kind);
  /// Count RK4 steps.
  void add_steps(std::uint64_t n) { result_.steps += n; }

  const RunResult& result() const { return result_; }
  const StanceCoeffs<double>& coeffs() const { return coeffs_; }
  /// Stance steps after which a stance is a timeout.
  std::uint64_t timeout_steps() const { return timeout_steps_; }
  /// Number of the stride in progress (1 = from the start apex).
  std::uint32_t stride() const { return apex_index_ + 1; }

 private:
  /// Apex history ring: apex n at n % kHistory. The converging test reaches back 3 p apexes
  /// for p <= max_period, so the ring holds 3 kMaxPeriodLimit + 1.
  static constexpr std::size_t kHistory = 3 * kMaxPeriodLimit + 1;

  void finish(Reason r, std::uint32_t strides, const Apex& a);
  const Apex& apex(std::uint32_t n) const { return history_[n % kHistory]; }
  /// Whether two apexes agree within `tol` in normalized units (both |dy|/l0 and |dvx|/sqrt(g l0)).
  bool matches(const Apex& a, const Apex& b, double tol) const;
  /// The minimal period of the cycle found at period p at apex n: the smallest divisor d of p
  /// with apex(n - i) ~ apex(n - i - d) within cycle_tol for i = 0 .. p-1; p when there is none.
  std::uint32_t minimal_period(std::uint32_t n, std::uint32_t p) const;
  /// The converging test at the end of the budget (docs/model.md, "Classification"): true and the
  /// extrapolated limit of the cycle in `limit` when the apexes of lag p contract steadily.
  bool converging(std::uint32_t n, std::uint32_t p, Apex& limit) const;
  bool check_apex(const Apex& a);  // fall / unbounded / periodic / converging / budget; false if ended

  StanceCoeffs<double> coeffs_{};
  ModelParams params_{};
  bool passive_ = true;
  ClassifyOptions classify_{};
  double y_td_ = 0, x_td_ = 0, g_ = 0, l0_ = 0;
  double max_apex_ = 0, speed_scale_ = 0;
  std::uint64_t timeout_steps_ = 0;
  bool loaded_td_ = false;
  std::uint32_t apex_index_ = 0;  // index n of the current apex (0 = start)
  std::array<Apex, kHistory> history_{};
  Apex current_{};
  RunResult result_{};
};

/// One stance from `s` with the scalar engine. `observe(t, state)` sees every accepted
/// step end and the event state (t from touchdown [s]).
template <class Observer>
StanceEndKind integrate_stance(const StanceCoeffs<double>& p, StanceState<double> s, bool loaded,
                               const IntegratorOptions& o, std::uint64_t timeout_steps,
                               std::uint64_t& steps, StanceState<double>& end, Observer&& observe) {
  const auto f = [&p](const StanceState<double>& y) { return stance_rhs(p, y); };
  double t = 0.0;
  for (std::uint64_t n = 0; n < timeout_steps; ++n) {
    const StanceState<double> next = rk4_step(f, s, o.dt);
    ++steps;
    if (!std::isfinite(component_sum(next))) {
      end = next;
      return StanceEndKind::nonfinite;
    }
    const double grf = ground_reaction_y(p, next);
    if (event_holds(next.y, grf, loaded)) {
      const EventLocation ev = locate_event(p, s, next, loaded, o.dt, o.event_tol);
      steps += ev.steps;
      end = ev.state;
      observe(t + ev.s, end);
      return ev.ground ? StanceEndKind::ground : StanceEndKind::liftoff;
    }
    s = next;
    t = static_cast<double>(n + 1) * o.dt;
    loaded = loaded || grf > 0.0;
    observe(t, s);
  }
  end = s;
  return StanceEndKind::timeout;
}

/// Run one cell with the scalar engine (the reference).
RunResult simulate(const ModelParams& p, const RunOptions& o);

/// One stride of the apex map (docs/model.md, "The apex return map"): from the start apex of
/// a cell (height p.apex_height [m], speed from p.energy) through one flight and one stance
/// to the next apex.
struct StrideOutcome {
  /// The stance lifted off and the next apex is a valid start: finite, above the touchdown
  /// height l0 cos gamma_td, forward speed > 0, at most max_apex_height l0. False too when
  /// the start apex itself is not a valid start.
  bool feasible = false;
  Apex next{};             ///< the next apex (meaningful when feasible)
  std::uint64_t steps = 0; ///< RK4 steps, event bisection included
};

/// Whether `a`, the apex after a liftoff of the cell `p`, is a valid start (StrideOutcome::feasible).
inline bool valid_next_apex(const ModelParams& p, const RunOptions& o, const Apex& a) {
  return std::isfinite(a.height) && std::isfinite(a.speed) && a.height > touchdown_height(p) && a.speed > 0.0 &&
         a.height <= o.classify.max_apex_height * p.l0;
}

/// One stride with the scalar engine (the reference of the batched strides, batch.hpp).
StrideOutcome stride(const ModelParams& p, const RunOptions& o);
/// The same stride (same bits), and when it is feasible its gait quantities (set_gait, as a
/// periodic run stores for its last stride) in the gait fields of `gait`, which keep their
/// values (NaN for a fresh RunResult) otherwise.
StrideOutcome stride(const ModelParams& p, const RunOptions& o, RunResult& gait);

}  // namespace slipsweep
