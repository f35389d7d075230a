#include "slipsweep/batch.hpp"

// GCC 12's AVX-512 reductions (Eigen's sum/minCoeff/maxCoeff) warn that _mm512_undefined_pd's
// self-initialised register is uninitialised: a false positive in the compiler's own
// header (GCC bug 105593), seen with GCC 12.
#if defined(__GNUC__) && !defined(__clang__) && __GNUC__ < 13
#pragma GCC diagnostic ignored "-Wuninitialized"
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif

#include <array>
#include <bit>
#include <cmath>
#include <limits>
#include <vector>
#include <algorithm>

#include "slipsweep/engine.hpp"
#include "slipsweep/rk4.hpp"

namespace slipsweep {
namespace {

StanceState<double> lane_state(const StanceState<Lanes>& s, int l) {
  return {s.x[l], s.y[l], s.vx[l], s.vy[l], s.u[l]};
}

void set_lane(StanceState<Lanes>& s, int l, const StanceState<double>& v) {
  s.x[l] = v.x, s.y[l] = v.y, s.vx[l] = v.vx, s.vy[l] = v.vy, s.u[l] = v.u;
}

void set_lane(StanceCoeffs<Lanes>& c, int l, const StanceCoeffs<double>& v) {
#define SLIPSWEEP_COEFF_SET_LANE(name, value, doc) c.name[l] = v.name;
  SLIPSWEEP_STANCE_COEFFS(SLIPSWEEP_COEFF_SET_LANE)
#undef SLIPSWEEP_COEFF_SET_LANE
}

StanceCoeffs<double> lane_coeffs(const StanceCoeffs<Lanes>& c, int l) {
  StanceCoeffs<double> v;
#define SLIPSWEEP_COEFF_LANE(name, value, doc) v.name = c.name[l];
  SLIPSWEEP_STANCE_COEFFS(SLIPSWEEP_COEFF_LANE)
#undef SLIPSWEEP_COEFF_LANE
  return v;
}

/// The stance right-hand side of a batch: stance_rhs, or for c = tau = 0 in every lane the
/// cheaper stance_rhs_passive (the same bits).
template <bool Passive>
struct LaneRhs {
  const StanceCoeffs<Lanes>& c;
  SLIPSWEEP_INLINE StanceState<Lanes> operator()(const StanceState<Lanes>& y) const {
    if constexpr (Passive) return stance_rhs_passive(c, y);
    else return stance_rhs(c, y);
  }
};

/// The state at the end of a step and what the checks need of it, from one evaluation: the
/// next step's k1, the vertical ground reaction and, for the general right-hand side, |GRF|^2
/// (the gait sample of the next step's start). The same bits as stance_rhs,
/// ground_reaction_y and ground_reaction_sq called one by one.
template <bool Passive>
struct StepEnd {
  StanceState<Lanes> rhs;
  Lanes grf_y;
  Lanes grf_sq;  // general right-hand side only
};

template <bool Passive>
SLIPSWEEP_INLINE StepEnd<Passive> step_end(const StanceCoeffs<Lanes>& c, const StanceState<Lanes>& s) {
  if constexpr (Passive) {
    const RhsAndReaction<Lanes> r = stance_rhs_and_reaction<true>(c, s);
    return {r.rhs, r.ground_reaction_y, {}};
  } else {
    const GroundReaction<Lanes> f = ground_reaction(c, s);
    return {stance_rhs(c, s), f.y, fused(f.x, f.x, mul(f.y, f.y))};
  }
}

/// Whether some lane needs attention after a step: an event predicate holds (y <= 0, or
/// GRF_y <= 0 with `loaded` != 0) or z (the component sum plus GRF_y) is not finite. Mask
/// compares and one test per register group, no horizontal reduction.
SLIPSWEEP_INLINE bool any_event(const Lanes& y, const Lanes& grf, const Lanes& loaded, const Lanes& z) {
#if defined(__AVX512F__)
  if constexpr (kLanes % 8 == 0) {
    const __m512d zero = _mm512_setzero_pd();
    __mmask8 acc = 0;
    for (int i = 0; i < kLanes; i += 8) {
      const __m512d vz = _mm512_mul_pd(zero, _mm512_loadu_pd(z.data() + i));  // NaN iff z is not finite
      acc |= _mm512_cmp_pd_mask(_mm512_loadu_pd(y.data() + i), zero, _CMP_LE_OQ) |
             (_mm512_cmp_pd_mask(_mm512_loadu_pd(grf.data() + i), zero, _CMP_LE_OQ) &
              _mm512_cmp_pd_mask(_mm512_loadu_pd(loaded.data() + i), zero, _CMP_NEQ_OQ)) |
             _mm512_cmp_pd_mask(vz, vz, _CMP_UNORD_Q);
    }
    return acc != 0;
  }
#endif
#if defined(__AVX__)
  if constexpr (kLanes % 4 == 0) {
    const __m256d zero = _mm256_setzero_pd();
    __m256d acc = zero;
    for (int i = 0; i < kLanes; i += 4) {
      const __m256d vz = _mm256_mul_pd(zero, _mm256_loadu_pd(z.data() + i));
      const __m256d ev = _mm256_or_pd(
          _mm256_cmp_pd(_mm256_loadu_pd(y.data() + i), zero, _CMP_LE_OQ),
          _mm256_and_pd(_mm256_cmp_pd(_mm256_loadu_pd(grf.data() + i), zero, _CMP_LE_OQ),
                        _mm256_cmp_pd(_mm256_loadu_pd(loaded.data() + i), zero, _CMP_NEQ_OQ)));
      acc = _mm256_or_pd(acc, _mm256_or_pd(ev, _mm256_cmp_pd(vz, vz, _CMP_UNORD_Q)));
    }
    return _mm256_movemask_pd(acc) != 0;
  }
#endif
  bool any = false;
  for (int i = 0; i < kLanes; ++i)
    any |= y[i] <= 0.0 || (loaded[i] != 0.0 && grf[i] <= 0.0) || !std::isfinite(z[i]);
  return any;
}

/// Whether some lane of `v` is not 0.
SLIPSWEEP_INLINE bool any_nonzero(const Lanes& v) {
#if defined(__AVX512F__)
  if constexpr (kLanes % 8 == 0) {
    __mmask8 acc = 0;
    for (int i = 0; i < kLanes; i += 8)
      acc |= _mm512_cmp_pd_mask(_mm512_loadu_pd(v.data() + i), _mm512_setzero_pd(), _CMP_NEQ_UQ);
    return acc != 0;
  }
#endif
#if defined(__AVX__)
  if constexpr (kLanes % 4 == 0) {
    __m256d acc = _mm256_setzero_pd();
    for (int i = 0; i < kLanes; i += 4)
      acc = _mm256_or_pd(acc, _mm256_cmp_pd(_mm256_loadu_pd(v.data() + i), _mm256_setzero_pd(), _CMP_NEQ_UQ));
    return _mm256_movemask_pd(acc) != 0;
  }
#endif
  bool any = false;
  for (int i = 0; i < kLanes; ++i) any |= v[i] != 0.0;
  return any;
}

/// mask != 0 ? a : b, lane by lane, per component.
SLIPSWEEP_INLINE Lanes blend(const Lanes& mask, const Lanes& a, const Lanes& b) {
  Lanes r;
  for (int i = 0; i < kLanes; ++i) r.data()[i] = mask.data()[i] != 0.0 ? a.data()[i] : b.data()[i];
  return r;
}
SLIPSWEEP_INLINE StanceState<Lanes> blend(const Lanes& mask, const StanceState<Lanes>& a, const StanceState<Lanes>& b) {
  return {blend(mask, a.x, b.x), blend(mask, a.y, b.y), blend(mask, a.vx, b.vx), blend(mask, a.vy, b.vy),
          blend(mask, a.u, b.u)};
}

/// The jobs of the lanes: whole runs from a RunQueue. A lane's job is a RunTracker; the
/// engine integrates its stances and asks the jobs what follows each one.
class RunJobs {
 public:
  explicit RunJobs(RunQueue& queue) : queue_(queue) {}
  /// The queue is empty for good once next() says so: idle lanes are not refilled.
  static constexpr bool kRepoll = false;
  /// Start the next job that reaches a stance in `run`; runs that end at their start apex are
  /// finished here. False when there is none.
  bool start(const RunOptions& o, int /*lane*/, RunTracker& run, std::size_t& id) {
    ModelParams params;
    while (queue_.next(id, params)) {
      if (run.start(params, o)) return true;
      queue_.done(id, run.result());
    }
    return false;
  }
  /// A stance of job `id` ended (`end` is the liftoff state for kind liftoff): true when the
  /// run goes on with another stance, false when it finished.
  bool stance_ended(int /*lane*/, std::size_t id, RunTracker& run, StanceEndKind kind,
                    const StanceState<double>& end, const StanceSummary& stance) {
    if (kind == StanceEndKind::liftoff && run.on_liftoff(end, stance)) return true;
    if (kind != StanceEndKind::liftoff) run.on_stance_failure(kind);
    queue_.done(id, run.result());
    return false;
  }

 private:
  RunQueue& queue_;
};

/// The jobs of the lanes: single strides from a StrideQueue (the same start checks and
/// stance as a run's first stride; the next apex is checked by valid_next_apex).
class StrideJobs {
 public:
  StrideJobs(StrideQueue& queue, const RunOptions& o) : queue_(queue), options_(o) {}
  /// A stride queue may be empty only for now (its jobs wait for strides in flight): idle
  /// lanes ask again whenever a lane finished a job.
  static constexpr bool kRepoll = true;
  bool start(const RunOptions& o, int lane, RunTracker& run, std::size_t& id) {
    while (queue_.next(id, params_[lane])) {
      if (run.start(params_[lane], o)) return true;
      queue_.done(id, StrideOutcome{});  // not a valid start: infeasible, no steps
    }
    return false;
  }
  bool stance_ended(int lane, std::size_t id, RunTracker& run, StanceEndKind kind, const StanceState<double>& end,
                    const StanceSummary& /*stance*/) {
    StrideOutcome out;
    out.steps = run.result().steps;
    if (kind == StanceEndKind::liftoff) {
      const ModelParams& p = params_[lane];
      out.next = apex_after_liftoff(end, p.g);
      out.feasible = valid_next_apex(p, options_, out.next);
    }
    queue_.done(id, out);
    return false;
  }

 private:
  StrideQueue& queue_;
  const RunOptions& options_;
  std::array<ModelParams, kLanes> params_{};  // of the stride in each lane
};

/// The lanes of one thread and the jobs that feed them: kLanes jobs advance together, a lane
/// whose job ended takes the next.
///
/// A lane whose step ended in an event bisects it in place: its next steps are trials from the
/// saved step start with its own step length (the midpoint of its bracket), while the other
/// lanes keep stepping with dt; the same midpoints, decisions and event state as the scalar
/// bisect_event. Steps are counted on one clock per batch: a lane's stance began at
/// stance_start_, so its steps (bisection included) are clock_ - stance_start_.
template <class Jobs>
class Batch {
 public:
  Batch(const RunOptions& options, Jobs& jobs) : options_(options), jobs_(jobs) {
    h_ = Lanes::Constant(options.integrator.dt);
    for (int l = 0; l < kLanes; ++l) active_[l] = refill(l);
    after_changes(true);
  }

  void run() {
    // The passive right-hand side while no active lane has a damper or a hip torque.
    while (active_count_ > 0) {
      if (bisecting_ == 0) {
        if (general_count_ == 0) step<true, false>();
        else step<false, false>();
      } else {
        if (general_count_ == 0) step<true, true>();
        else step<false, true>();
      }
    }
  }

 private:
  /// One RK4 step of every lane (idle lanes too: they integrate a resting dummy), then the
  /// events of all lanes. Bisect: some lane is bisecting (h_ holds its trial length).
  template <bool Passive, bool Bisect>
  SLIPSWEEP_INLINE void step() {
    const LaneRhs<Passive> f{coeffs_};
    const StanceState<Lanes> start = state_;
    // The gait samples: the step's start is the touchdown state or an accepted step end (a
    // bisecting lane's start is its saved step start, sampled already: min and max repeat it).
    min_leg_sq_ = min_leg_sq_.min(leg_length_sq(start));
    if constexpr (!Passive) max_grf_sq_ = max_grf_sq_.max(grf_sq_);
    if constexpr (Bisect) state_ = rk4_step_from_k1(f, start, k1_, h_);
    else state_ = rk4_step_from_k1(f, start, k1_, options_.integrator.dt);
    ++clock_;
    // The next step's k1 and the vertical ground reactions of the new state, from one evaluation.
    const StepEnd<Passive> next = step_end<Passive>(coeffs_, state_);
    const Lanes& grf_y = next.grf_y;
    bool attention = unloaded_ > 0 || clock_ >= min_deadline_;
    if constexpr (!Bisect) {
      k1_ = next.rhs;
      if constexpr (!Passive) grf_sq_ = next.grf_sq;
      attention = attention || any_event(state_.y, grf_y, loaded_, add(component_sum(state_), grf_y));
    } else {
      // Bisecting lanes: the decision at the trial (bisect_event's walk, one level per step),
      // then back to the saved start with the next midpoint.
      const double tol = options_.integrator.event_tol;
      const Lanes z = add(component_sum(state_), grf_y);
      Lanes holds, need;  // 1.0 / 0.0 per lane
      for (int i = 0; i < kLanes; ++i) {
        const double bis = bisect_[i];
        const double ev = state_.y[i] <= 0.0 || (loaded_[i] != 0.0 && grf_y[i] <= 0.0) ? 1.0 : 0.0;
        const double nonfinite = 0.0 * z[i] == 0.0 ? 0.0 : 1.0;
        const double hold = bis * ev, miss = bis - hold;
        hi_[i] = hold != 0.0 ? h_[i] : hi_[i];
        lo_[i] = miss != 0.0 ? h_[i] : lo_[i];
        holds[i] = hold;
        const double closed = hi_[i] - lo_[i] > tol ? 0.0 : bis;
        need[i] = closed + (1.0 - bis) * std::max(ev, nonfinite);
      }
      attention = attention || any_nonzero(need);
      event_state_ = blend(holds, state_, event_state_);
      state_ = blend(bisect_, bisect_start_, state_);
      k1_ = blend(bisect_, bisect_k1_, next.rhs);
      if constexpr (!Passive) grf_sq_ = blend(bisect_, grf_sq_, next.grf_sq);
      for (int i = 0; i < kLanes; ++i)
        h_[i] = bisect_[i] != 0.0 ? 0.5 * (lo_[i] + hi_[i]) : options_.integrator.dt;  // EventBracket::mid
    }
    if (attention) attend(start, grf_y);
  }

  /// The lanes that need attention after a step: stance ends, bisections begun or finished,
  /// legs that loaded, timeouts.
  [[gnu::noinline]] void attend(const StanceState<Lanes>& start, const Lanes& grf_y) {
    const double dt = options_.integrator.dt, tol = options_.integrator.event_tol;
    bool changed = false;
    for (int l = 0; l < kLanes; ++l) {
      if (!active_[l]) continue;
      if (bisect_[l] != 0.0) {
        if (!(hi_[l] - lo_[l] > tol)) {
          const StanceState<double> ev_state = lane_state(event_state_, l);
          end_bisection(l);
          end_event(l, EventLocation{ev_state, hi_[l], 0, ev_state.y <= 0.0});
          changed = true;
        }
        continue;
      }
      const bool loaded = loaded_[l] != 0.0;
      if (!std::isfinite(component_sum(lane_state(state_, l)))) {
        end_stance(l, StanceEndKind::nonfinite, {}, {});
        changed = true;
      } else if (event_holds(state_.y[l], grf_y[l], loaded)) {
        // The step is taken again from its start, bisecting [0, dt] (bisect_event).
        const StanceState<double> end = lane_state(state_, l);
        event_clock_[l] = clock_;
        if (EventBracket{0.0, dt}.open(tol)) {
          set_lane(event_state_, l, end);
          set_lane(state_, l, lane_state(start, l));
          lo_[l] = 0.0, hi_[l] = dt, h_[l] = EventBracket{0.0, dt}.mid();
          bisect_[l] = 1.0;
          ++bisecting_;
        } else {
          end_event(l, EventLocation{end, dt, 0, end.y <= 0.0});
        }
        changed = true;
      } else {
        if (grf_y[l] > 0.0) loaded_[l] = 1.0;
        if (clock_ - stance_start_[l] >= timeout_steps_[l]) {
          end_stance(l, StanceEndKind::timeout, {}, {});
          changed = true;
        }
      }
    }
    // Jobs that waited for the ones just finished may have work for the idle lanes now.
    if constexpr (Jobs::kRepoll)
      if (changed && active_count_ < kLanes)
        for (int l = 0; l < kLanes; ++l)
          if (!active_[l]) active_[l] = refill(l);
    after_changes(changed);
  }

  /// The batch-wide bookkeeping after lanes changed: unloaded lanes, the next timeout and, for
  /// lanes with a new state (and maybe coefficients), k1 and the saved starts.
  void after_changes(bool changed) {
    unloaded_ = 0;
    min_deadline_ = std::numeric_limits<std::uint64_t>::max();
    for (int l = 0; l < kLanes; ++l) {
      if (!active_[l] || bisect_[l] != 0.0) continue;
      unloaded_ += loaded_[l] == 0.0;
      if (timeout_steps_[l] <= min_deadline_ - stance_start_[l])
        min_deadline_ = std::min(min_deadline_, stance_start_[l] + timeout_steps_[l]);
    }
    if (!changed) return;
    k1_ = stance_rhs(coeffs_, state_);  // a bisecting lane's state is its saved start
    grf_sq_ = ground_reaction_sq(coeffs_, state_);
    bisect_start_ = state_;
    bisect_k1_ = k1_;
  }

  void end_bisection(int l) {
    bisect_[l] = 0.0;
    h_[l] = options_.integrator.dt;
    --bisecting_;
  }

  /// The event of lane l's stance, located by its bisection (event_clock_: the step that found it).
  void end_event(int l, EventLocation ev) {
    ev.steps = static_cast<std::uint32_t>(clock_ - event_clock_[l]);
    const double dt = options_.integrator.dt;
    StanceSummary stance{(static_cast<double>(event_clock_[l] - stance_start_[l]) - 1.0) * dt, min_leg_sq_[l],
                         max_grf_sq_[l]};
    stance.add(lane_coeffs(coeffs_, l), runs_[l].passive(), stance.time + ev.s, ev.state);
    end_stance(l, ev.ground ? StanceEndKind::ground : StanceEndKind::liftoff, ev.state, stance);
  }

  /// A stance of lane l ended: the next stance of the same job, or the next job.
  void end_stance(int l, StanceEndKind kind, const StanceState<double>& end, const StanceSummary& stance) {
    RunTracker& run = runs_[l];
    run.add_steps(clock_ - stance_start_[l]);
    if (jobs_.stance_ended(l, job_[l], run, kind, end, stance)) {
      begin_stance(l);
      return;
    }
    active_[l] = refill(l);
  }

  void begin_stance(int l) {
    set_lane(state_, l, runs_[l].touchdown());
    loaded_[l] = runs_[l].loaded_at_touchdown() ? 1.0 : 0.0;
    stance_start_[l] = clock_;
    min_leg_sq_[l] = std::numeric_limits<double>::infinity();
    max_grf_sq_[l] = 0.0;
    timeout_steps_[l] = runs_[l].timeout_steps();
  }

  /// Give lane l the next job that reaches a stance. Returns false when there is none.
  bool refill(int l) {
    const bool was_active = active_[l];
    RunTracker& run = runs_[l];
    if (jobs_.start(options_, l, run, job_[l])) {
      set_lane(coeffs_, l, run.coeffs());
      set_general(l, !is_passive(run.coeffs()));
      begin_stance(l);
      if (!was_active) ++active_count_;
      return true;
    }
    if (was_active) --active_count_;
    // An idle lane rests on a unit spring compressed to half its length, whose force
    // balances a unit gravity: its state stays finite and constant (in exact arithmetic)
    // with a ground reaction of +1, so it never raises an event or a timeout.
    ModelParams rest;
    rest.m = 1.0, rest.k = 1.0, rest.c = 0.0, rest.tau = 0.0, rest.l0 = 2.0, rest.g = 1.0;
    set_lane(coeffs_, l, stance_coeffs(rest));
    set_general(l, false);
    set_lane(state_, l, {0.0, 1.0, 0.0, 0.0, 1.0});
    timeout_steps_[l] = std::numeric_limits<std::uint64_t>::max();
    loaded_[l] = 1.0;
    return false;
  }

  void set_general(int l, bool general) {
    general_count_ += int(general) - int(general_[l]);
    general_[l] = general;
  }

  const RunOptions& options_;
  Jobs& jobs_;
  StanceState<Lanes> state_{};
  StanceState<Lanes> k1_{};  // stance_rhs at state_
  StanceCoeffs<Lanes> coeffs_{};
  std::array<RunTracker, kLanes> runs_{};
  std::array<std::size_t, kLanes> job_{};
  std::uint64_t clock_ = 0;                         // steps of this batch
  std::array<std::uint64_t, kLanes> stance_start_{};  // clock_ at the lane's touchdown
  std::array<std::uint64_t, kLanes> timeout_steps_{};  // stance_timeout in steps
  std::uint64_t min_deadline_ = 0;                  // the earliest stance_start_ + timeout_steps_
  Lanes min_leg_sq_ = Lanes::Zero();  // StanceSummary::min_leg_sq of the current stance
  Lanes max_grf_sq_ = Lanes::Zero();  // StanceSummary::max_grf_sq (damped or torqued lanes)
  Lanes grf_sq_ = Lanes::Zero();      // |GRF|^2 at state_ (the general right-hand side)
  Lanes loaded_ = Lanes::Zero();      // 1: the leg has loaded in this stance (GRF_y > 0 seen)
  int unloaded_ = 0;                  // active lanes not loaded yet: they need attention
  // The bisection of the lanes with bisect_ = 1: bracket [lo_, hi_] on the step length, the
  // trial length h_ (dt for the other lanes), the step start and its k1, the event state.
  Lanes bisect_ = Lanes::Zero();
  int bisecting_ = 0;
  Lanes lo_ = Lanes::Zero(), hi_ = Lanes::Zero(), h_ = Lanes::Zero();
  StanceState<Lanes> bisect_start_{}, bisect_k1_{}, event_state_{};
  std::array<std::uint64_t, kLanes> event_clock_{};  // clock_ at the step that found the event
  std::array<bool, kLanes> active_{};
  int active_count_ = 0;
  std::array<bool, kLanes> general_{};  // the lane's job has c != 0 or tau != 0
  int general_count_ = 0;
};

/// Runs 0..count-1 with parameters params(i) into out[i].
class ArrayQueue final : public RunQueue {
 public:
  ArrayQueue(std::size_t count, const std::function<ModelParams(std::size_t)>& params, RunResult* out)
      : count_(count), params_(params), out_(out) {}
  bool next(std::size_t& id, ModelParams& params) override {
    if (next_ == count_) return false;
    id = next_++;
    params = params_(id);
    return true;
  }
  void done(std::size_t id, const RunResult& result) override { out_[id] = result; }

 private:
  std::size_t next_ = 0, count_;
  const std::function<ModelParams(std::size_t)>& params_;
  RunResult* out_;
};

}  // namespace

void run_batch(const RunOptions& options, RunQueue& queue) {
  RunJobs jobs(queue);
  Batch<RunJobs> batch(options, jobs);
  batch.run();
}

void run_strides_batch(const RunOptions& options, StrideQueue& queue) {
  StrideJobs jobs(queue, options);
  Batch<StrideJobs> batch(options, jobs);
  batch.run();
}

void run_strides_scalar(const RunOptions& options, StrideQueue& queue) {
  std::size_t id;
  ModelParams params;
  while (queue.next(id, params)) queue.done(id, stride(params, options));
}

void run_scalar(const RunOptions& options, RunQueue& queue) {
  std::size_t id;
  ModelParams params;
  while (queue.next(id, params)) queue.done(id, simulate(params, options));
}

void run_batch(const RunOptions& options, std::size_t count, const std::function<ModelParams(std::size_t)>& params,
               RunResult* out) {
  ArrayQueue queue(count, params, out);
  run_batch(options, queue);
}

void run_cells_batch(const Sweep& sweep, std::size_t begin, std::size_t end, RunResult* out) {
  run_batch(sweep.options, end - begin, [&](std::size_t i) { return sweep.cell_params(begin + i); }, out);
}

double stance_kernel(const StanceCoeffs<Lanes>& coeffs, StanceState<Lanes> state, double dt, std::uint64_t steps) {
  const LaneRhs<true> f{coeffs};
  for (std::uint64_t n = 0; n < steps; ++n) state = rk4_step(f, state, dt);
  return component_sum(state).sum();
}

}  // namespace slipsweep

namespace slipsweep {
namespace {

constexpr int kSqrtKernelLanes = 64;

/// One block of the square-root kernel: position and velocity of 64 lanes.
struct alignas(64) SqrtBlock {
  double x[kSqrtKernelLanes], y[kSqrtKernelLanes], vx[kSqrtKernelLanes], vy[kSqrtKernelLanes];
};

/// Passive stance acceleration a = k/m (l0/l - 1) (x', y) - (0, g) at the positions
/// (x', y) + h (vx, vy) + q (kx, ky), with 1/l from a square root and a divide.
SLIPSWEEP_INLINE void sqrt_accel(const SqrtBlock& b, double h, const double* kx, const double* ky, double q,
                                 double k_m, double l0, double g, double* __restrict ax, double* __restrict ay) {
  for (int i = 0; i < kSqrtKernelLanes; ++i) {
    const double x = std::fma(q, kx[i], std::fma(h, b.vx[i], b.x[i]));
    const double y = std::fma(q, ky[i], std::fma(h, b.vy[i], b.y[i]));
    const double f = k_m * std::fma(l0, 1.0 / std::sqrt(std::fma(x, x, y * y)), -1.0);
    ax[i] = f * x;
    ay[i] = std::fma(f, y, -g);
  }
}

}  // namespace

double sqrt_stance_kernel(double k_m, double l0, double g, double dt, std::uint64_t steps, int blocks) {
  std::vector<SqrtBlock> b(static_cast<std::size_t>(std::max(1, blocks)));
  for (SqrtBlock& blk : b)
    for (int i = 0; i < kSqrtKernelLanes; ++i) blk.x[i] = -0.3 - 1e-4 * i, blk.y[i] = 0.95, blk.vx[i] = 5, blk.vy[i] = -1;
  const double h2 = 0.5 * dt, h6 = dt / 6.0, q1 = 0.25 * dt * dt, q2 = 0.5 * dt * dt;
  alignas(64) double k1x[kSqrtKernelLanes], k1y[kSqrtKernelLanes], k2x[kSqrtKernelLanes], k2y[kSqrtKernelLanes],
      k3x[kSqrtKernelLanes], k3y[kSqrtKernelLanes], k4x[kSqrtKernelLanes], k4y[kSqrtKernelLanes],
      zero[kSqrtKernelLanes] = {};
  for (std::uint64_t n = 0; n < steps; ++n) {
    for (SqrtBlock& B : b) {
      // Position stages from the velocity stages (x'' = a(x')): x + c h v + q a.
      sqrt_accel(B, 0.0, zero, zero, 0.0, k_m, l0, g, k1x, k1y);
      sqrt_accel(B, h2, k1x, k1y, 0.0, k_m, l0, g, k2x, k2y);
      sqrt_accel(B, h2, k1x, k1y, q1, k_m, l0, g, k3x, k3y);
      sqrt_accel(B, dt, k2x, k2y, q2, k_m, l0, g, k4x, k4y);
      for (int i = 0; i < kSqrtKernelLanes; ++i) {
        const double v1x = B.vx[i], v2x = std::fma(h2, k1x[i], v1x), v3x = std::fma(h2, k2x[i], v1x),
                     v4x = std::fma(dt, k3x[i], v1x);
        const double v1y = B.vy[i], v2y = std::fma(h2, k1y[i], v1y), v3y = std::fma(h2, k2y[i], v1y),
                     v4y = std::fma(dt, k3y[i], v1y);
        B.x[i] = std::fma(h6, std::fma(2.0, v3x, std::fma(2.0, v2x, v1x)) + v4x, B.x[i]);
        B.y[i] = std::fma(h6, std::fma(2.0, v3y, std::fma(2.0, v2y, v1y)) + v4y, B.y[i]);
        B.vx[i] = std::fma(h6, std::fma(2.0, k3x[i], std::fma(2.0, k2x[i], k1x[i])) + k4x[i], v1x);
        B.vy[i] = std::fma(h6, std::fma(2.0, k3y[i], std::fma(2.0, k2y[i], k1y[i])) + k4y[i], v1y);
      }
    }
  }
  double sum = 0;
  for (const SqrtBlock& blk : b)
    for (double y : blk.y) sum += y;
  return sum;
}

}  // namespace slipsweep
