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

template <class L>
StanceState<double> lane_state(const StanceState<L>& s, int l) {
  return {s.x[l], s.y[l], s.vx[l], s.vy[l], s.u[l]};
}

template <class L>
void set_lane(StanceState<L>& s, int l, const StanceState<double>& v) {
  s.x[l] = v.x, s.y[l] = v.y, s.vx[l] = v.vx, s.vy[l] = v.vy, s.u[l] = v.u;
}

template <class L>
void set_lane(StanceCoeffs<L>& c, int l, const StanceCoeffs<double>& v) {
#define SLIPSWEEP_COEFF_SET_LANE(name, value, doc) c.name[l] = v.name;
  SLIPSWEEP_STANCE_COEFFS(SLIPSWEEP_COEFF_SET_LANE)
#undef SLIPSWEEP_COEFF_SET_LANE
}

template <class L>
StanceCoeffs<double> lane_coeffs(const StanceCoeffs<L>& c, int l) {
  StanceCoeffs<double> v;
#define SLIPSWEEP_COEFF_LANE(name, value, doc) v.name = c.name[l];
  SLIPSWEEP_STANCE_COEFFS(SLIPSWEEP_COEFF_LANE)
#undef SLIPSWEEP_COEFF_LANE
  return v;
}

/// The coefficients of an idle lane: m = k = g = 1, l0 = 2, c = tau = 0.
StanceCoeffs<double> idle_coeffs() {
  ModelParams p;
  p.m = 1.0, p.k = 1.0, p.c = 0.0, p.tau = 0.0, p.l0 = 2.0, p.g = 1.0;
  return stance_coeffs(p);
}

/// The stance right-hand side of a batch: stance_rhs, or for c = tau = 0 in every lane the
/// cheaper stance_rhs_passive (the same bits).
template <bool Passive, class L = Lanes>
struct LaneRhs {
  const StanceCoeffs<L>& c;
  SLIPSWEEP_INLINE StanceState<L> operator()(const StanceState<L>& y) const {
    if constexpr (Passive) return stance_rhs_passive(c, y);
    else return stance_rhs(c, y);
  }
};

/// locate_event for one lane, with the other lanes used to look ahead: one vector RK4 step
/// evaluates the next kTreeLevels levels of the bisection tree (node n of the heap-ordered
/// tree in lane n), and bisect_event's walk down the tree takes exactly the decisions,
/// midpoints and event state of locate_event, in kTreeLevels times fewer sequential steps.
constexpr int kTreeLevels = std::bit_width(static_cast<unsigned>(kLanes)) - 1;  // 2^levels - 1 nodes <= lanes

template <bool Passive>
EventLocation locate_event_lookahead(const StanceCoeffs<double>& p, const StanceState<double>& start,
                                     const StanceState<double>& end, bool loaded, double dt, double event_tol) {
  const StanceCoeffs<Lanes> c = broadcast(p);
  const StanceState<Lanes> y = broadcast(start);
  const LaneRhs<Passive> f{c};
  return bisect_event<kTreeLevels>(end, loaded, dt, event_tol, [&](const auto& mid, auto& out) {
    Lanes h = Lanes::Constant(mid[0]);  // lanes beyond the tree repeat the root
    for (std::size_t n = 0; n < mid.size(); ++n) h[static_cast<int>(n)] = mid[n];
    const StanceState<Lanes> trial = rk4_step(f, y, h);
    const Lanes grf_y = stance_rhs_and_reaction<Passive>(c, trial).ground_reaction_y;
    for (std::size_t n = 0; n < mid.size(); ++n) {
      const int l = static_cast<int>(n);
      out[n] = {lane_state(trial, l), grf_y[l]};
    }
  });
}

EventLocation locate_event_lookahead(const StanceCoeffs<double>& p, const StanceState<double>& start,
                                     const StanceState<double>& end, bool loaded, double dt, double event_tol) {
  return is_passive(p) ? locate_event_lookahead<true>(p, start, end, loaded, dt, event_tol)
                       : locate_event_lookahead<false>(p, start, end, loaded, dt, event_tol);
}

/// The next step's k1 and the vertical ground reaction at the end of a step, from one
/// evaluation, and for the general right-hand side |GRF|^2 into grf_sq (the gait sample of the
/// next step's start, so that it is not evaluated again there). The same bits as stance_rhs,
/// ground_reaction_y and ground_reaction_sq called one by one.
template <bool Passive, class L>
SLIPSWEEP_INLINE RhsAndReaction<L> step_end(const StanceCoeffs<L>& c, const StanceState<L>& s, L& grf_sq) {
  if constexpr (Passive) {
    return stance_rhs_and_reaction<true>(c, s);
  } else {
    // The right-hand side first, then the ground reaction (fewer spills; callgrind).
    RhsAndReaction<L> r;
    r.rhs = stance_rhs(c, s);
    const GroundReaction<L> f = ground_reaction(c, s);
    grf_sq = fused(f.x, f.x, mul(f.y, f.y));
    r.ground_reaction_y = f.y;
    return r;
  }
}

/// Whether some lane has a <= 0, b <= 0 or c <= 0, or a non-finite z: mask compares and one
/// test per register group, no horizontal reduction.
template <class L>
SLIPSWEEP_INLINE bool any_attention(const L& a, const L& b, const L& c, const L& z) {
  constexpr int kWidth = L::SizeAtCompileTime;
#if defined(__AVX512F__)
  if constexpr (kWidth % 8 == 0) {
    const __m512d zero = _mm512_setzero_pd();
    __mmask8 acc = 0;
    for (int i = 0; i < kWidth; i += 8) {
      const __m512d vz = _mm512_mul_pd(zero, _mm512_loadu_pd(z.data() + i));  // NaN iff z is not finite
      const __m512d m = _mm512_min_pd(_mm512_min_pd(_mm512_loadu_pd(a.data() + i), _mm512_loadu_pd(b.data() + i)),
                                      _mm512_loadu_pd(c.data() + i));
      acc |= _mm512_cmp_pd_mask(m, zero, _CMP_LE_OQ) | _mm512_cmp_pd_mask(vz, vz, _CMP_UNORD_Q);
    }
    return acc != 0;
  }
#endif
#if defined(__AVX__)
  if constexpr (kWidth % 4 == 0) {
    const __m256d zero = _mm256_setzero_pd();
    __m256d acc = zero;
    for (int i = 0; i < kWidth; i += 4) {
      const __m256d vz = _mm256_mul_pd(zero, _mm256_loadu_pd(z.data() + i));
      const __m256d m = _mm256_min_pd(_mm256_min_pd(_mm256_loadu_pd(a.data() + i), _mm256_loadu_pd(b.data() + i)),
                                      _mm256_loadu_pd(c.data() + i));
      acc = _mm256_or_pd(acc, _mm256_or_pd(_mm256_cmp_pd(m, zero, _CMP_LE_OQ), _mm256_cmp_pd(vz, vz, _CMP_UNORD_Q)));
    }
    return _mm256_movemask_pd(acc) != 0;
  }
#endif
  bool any = false;
  for (int i = 0; i < kWidth; ++i) any |= a[i] <= 0.0 || b[i] <= 0.0 || c[i] <= 0.0 || !std::isfinite(z[i]);
  return any;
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

/// The lanes of one thread and the jobs that feed them: W jobs advance together (W = kLanes
/// unless narrowed), a lane whose job ended takes the next.
///
/// The drain: once a queue that is empty for good (Jobs::kRepoll false) leaves at most half
/// of the lanes busy, their runs move, whole and mid-stance, into a batch of half the width
/// (down to one SIMD register), whose steps cost about half: the last runs of a sweep, which
/// every thread waits for, finish sooner. Every lane computes the same operations at any
/// width, so a run's bits do not depend on where or at which width it ran.
template <class Jobs, int W = kLanes>
class Batch {
 public:
  using L = Eigen::Array<double, W, 1>;

  Batch(const RunOptions& options, Jobs& jobs) : options_(options), jobs_(jobs) {
    for (int l = 0; l < W; ++l) active_[l] = refill(l);
    for (int l = 0; l < W; ++l) unloaded_ += active_[l] && !loaded_[l];
    k1_ = stance_rhs(coeffs_, state_);  // f at the current state: k1 of the next step
    grf_sq_ = ground_reaction_sq(coeffs_, state_);
  }

  /// The busy lanes of `wide` (at most W), in order, and idle lanes after them.
  template <int V>
  explicit Batch(Batch<Jobs, V>& wide) : options_(wide.options_), jobs_(wide.jobs_), exhausted_(true) {
    for (int l = 0; l < W; ++l) set_idle(l);
    k1_ = stance_rhs(coeffs_, state_);
    grf_sq_ = ground_reaction_sq(coeffs_, state_);
    int n = 0;
    for (int from = 0; from < V; ++from) {
      if (!wide.active_[from]) continue;
      const int l = n++;
      set_lane(state_, l, lane_state(wide.state_, from));
      set_lane(k1_, l, lane_state(wide.k1_, from));
      set_lane(coeffs_, l, lane_coeffs(wide.coeffs_, from));
      runs_[l] = wide.runs_[from];
      job_[l] = wide.job_[from];
      steps_[l] = wide.steps_[from], stance_steps_[l] = wide.stance_steps_[from];
      timeout_steps_[l] = wide.timeout_steps_[from], min_leg_sq_[l] = wide.min_leg_sq_[from];
      max_grf_sq_[l] = wide.max_grf_sq_[from], grf_sq_[l] = wide.grf_sq_[from];
      loaded_[l] = wide.loaded_[from], unloaded_ += !loaded_[l];
      active_[l] = true, ++active_count_;
      set_general(l, wide.general_[from]);
    }
  }

  void run() {
    // The passive right-hand side while no active lane has a damper or a hip torque.
    while (active_count_ > 0) {
      if constexpr (kNarrower) {
        if (exhausted_ && active_count_ <= W / 2) {
          Batch<Jobs, W / 2>(*this).run();
          return;
        }
      }
      if (general_count_ == 0) step<true>();
      else step<false>();
    }
  }

 private:
  template <class, int>
  friend class Batch;
  /// A half-width batch exists: at least one SIMD register wide, for jobs that never come back.
  static constexpr bool kNarrower = !Jobs::kRepoll && W / 2 >= kSimdWidth && W % 2 == 0;

  /// One RK4 step of every lane (idle lanes too: they integrate a resting dummy), then the
  /// events of all lanes.
  template <bool Passive>
  SLIPSWEEP_INLINE void step() {
    const double dt = options_.integrator.dt;
    const LaneRhs<Passive, L> f{coeffs_};
    // The gait samples: the step's start is the touchdown state or an accepted step end.
    min_leg_sq_ = min_leg_sq_.min(leg_length_sq(state_));
    if constexpr (!Passive) max_grf_sq_ = max_grf_sq_.max(grf_sq_);  // |GRF|^2 at start
    // The step start is kept in start_, the member (a local copy of the state went through
    // memory in 16-byte pieces); the events of a lane bisect from it.
    start_ = state_;
    state_ = rk4_step_from_k1(f, start_, k1_, dt);
    const StanceState<L>& start = start_;
    steps_ += 1.0;
    stance_steps_ += 1.0;
    // The next step's k1, the vertical ground reactions and (general right-hand side) |GRF|^2
    // of the new state, from one evaluation.
    const RhsAndReaction<L> next = step_end<Passive>(coeffs_, state_, grf_sq_);
    k1_ = next.rhs;
    const L& grf_y = next.ground_reaction_y;
    // Event predicates of all lanes at once, by mask compares (no horizontal reduction); the
    // common step needs no lane attention. y, GRF_y and the steps left before the timeout are
    // > 0 in every lane without an event or a timeout; a NaN anywhere (which a minimum may
    // drop) makes the component sum plus GRF_y non-finite (0 * inf is NaN too).
    const L sum = component_sum(state_);
    const bool attention =
        unloaded_ > 0 || any_attention<L>(state_.y, grf_y, timeout_steps_ - stance_steps_, add(sum, grf_y));
    if (!attention) return;  // every lane loaded, no event, finite, no timeout
    bool changed = false;
    for (int l = 0; l < W; ++l) {
      if (!active_[l]) continue;
      const bool loaded = loaded_[l];
      if (!std::isfinite(sum[l])) {
        end_stance(l, StanceEndKind::nonfinite, {}, {});
        changed = true;
      } else if (event_holds(state_.y[l], grf_y[l], loaded)) {
        const EventLocation ev = locate_event_lookahead(lane_coeffs(coeffs_, l), lane_state(start, l),
                                                        lane_state(state_, l), loaded, dt,
                                                        options_.integrator.event_tol);
        steps_[l] += ev.steps;
        StanceSummary stance{(stance_steps_[l] - 1.0) * dt, min_leg_sq_[l], max_grf_sq_[l]};
        stance.add(lane_coeffs(coeffs_, l), runs_[l].passive(), stance.time + ev.s, ev.state);
        end_stance(l, ev.ground ? StanceEndKind::ground : StanceEndKind::liftoff, ev.state, stance);
        changed = true;
      } else {
        if (grf_y[l] > 0.0) loaded_[l] = true;
        if (stance_steps_[l] >= timeout_steps_[l]) {
          end_stance(l, StanceEndKind::timeout, {}, {});
          changed = true;
        }
      }
    }
    // Jobs that waited for the ones just finished may have work for the idle lanes now.
    if constexpr (Jobs::kRepoll)
      if (changed && active_count_ < W)
        for (int l = 0; l < W; ++l)
          if (!active_[l]) active_[l] = refill(l);
    unloaded_ = 0;
    for (int l = 0; l < W; ++l) unloaded_ += active_[l] && !loaded_[l];
    // Lanes that landed again or took a new job have a new state (and maybe coefficients).
    if (changed) {
      k1_ = stance_rhs(coeffs_, state_);
      grf_sq_ = ground_reaction_sq(coeffs_, state_);
    }
  }

  /// A stance of lane l ended: the next stance of the same job, or the next job.
  void end_stance(int l, StanceEndKind kind, const StanceState<double>& end, const StanceSummary& stance) {
    RunTracker& run = runs_[l];
    run.add_steps(static_cast<std::uint64_t>(steps_[l]));
    steps_[l] = 0.0;
    if (jobs_.stance_ended(l, job_[l], run, kind, end, stance)) {
      begin_stance(l);
      return;
    }
    active_[l] = refill(l);
  }

  void begin_stance(int l) {
    set_lane(state_, l, runs_[l].touchdown());
    loaded_[l] = runs_[l].loaded_at_touchdown();
    steps_[l] = 0.0;  // an idle lane's count ran on while it rested
    stance_steps_[l] = 0.0;
    min_leg_sq_[l] = std::numeric_limits<double>::infinity();
    max_grf_sq_[l] = 0.0;
    timeout_steps_[l] = static_cast<double>(runs_[l].timeout_steps());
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
    if constexpr (!Jobs::kRepoll) exhausted_ = true;
    set_idle(l);
    return false;
  }

  /// An idle lane rests on a unit spring compressed to half its length, whose force balances
  /// a unit gravity: its state stays finite and constant (in exact arithmetic) with a ground
  /// reaction of +1, so it never raises an event or a timeout.
  void set_idle(int l) {
    set_lane(coeffs_, l, idle_coeffs());
    set_general(l, false);
    set_lane(state_, l, {0.0, 1.0, 0.0, 0.0, 1.0});
    timeout_steps_[l] = std::numeric_limits<double>::infinity();
    loaded_[l] = true;
  }

  void set_general(int l, bool general) {
    general_count_ += int(general) - int(general_[l]);
    general_[l] = general;
  }

  const RunOptions& options_;
  Jobs& jobs_;
  StanceState<L> state_{};
  StanceState<L> k1_{};     // stance_rhs at state_
  StanceState<L> start_{};  // the state at the start of the current step
  StanceCoeffs<L> coeffs_{};
  std::array<RunTracker, W> runs_{};
  std::array<std::size_t, W> job_{};
  // Per-lane counters and flags as doubles (exact integers), so the common step updates
  // them with vector operations.
  L steps_ = L::Zero();          // RK4 steps of the current stance, bisection included
  L stance_steps_ = L::Zero();   // full steps of the current stance
  L timeout_steps_ = L::Zero();  // stance_timeout in steps
  L min_leg_sq_ = L::Zero();     // StanceSummary::min_leg_sq of the current stance
  L max_grf_sq_ = L::Zero();     // StanceSummary::max_grf_sq (damped or torqued lanes)
  L grf_sq_ = L::Zero();         // |GRF|^2 at state_ (the next step's start sample)
  std::array<bool, W> loaded_{};   // the leg has loaded in this stance (GRF_y > 0 seen)
  int unloaded_ = 0;                     // active lanes not loaded yet: they need attention
  std::array<bool, W> active_{};
  int active_count_ = 0;
  std::array<bool, W> general_{};  // the lane's job has c != 0 or tau != 0
  int general_count_ = 0;
  bool exhausted_ = false;  // the queue is empty for good (Jobs::kRepoll false)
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
