#pragma once
// The fixed-point search as C++20 coroutines over rounds of strides (internal to the library):
// the Scheduler that feeds the strides of every search in flight on one thread to an engine,
// and the awaitables a search uses. fixedpoints.cpp has the scheduler and the 2-D search,
// search_1d.cpp the 1-D search.
//
// The search of a cell is written as sequential code that asks for strides with co_await: one
// stride, a round of independent strides, or a set of child searches (one per bracket or Newton
// seed) that run side by side. A Scheduler per thread collects the strides every suspended search
// asks for and hands them to an engine through the StrideQueue interface: the batch engine's lanes
// (strides of many cells at once) or the scalar engine (one at a time). A stride's outcome is the
// same bits on either engine and a search sees only its own outcomes, so a cell's result does not
// depend on the engine, on the other cells in flight or on the order strides complete in.

#include <coroutine>
#include <deque>
#include <exception>
#include <functional>
#include <limits>
#include <list>
#include <utility>
#include <vector>

#include "slipsweep/batch.hpp"
#include "slipsweep/fixedpoints.hpp"

namespace slipsweep::search {

inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// ---- fixed numerical constants of the search ------------------------------------------------
// Not options: each is set by the arithmetic of doubles and of the RK4 map (whose outcomes are
// reproducible to ~1e-13 relative, the noise of fixed-step integration with bisected events),
// not by the problem, and changing one would change every atlas file. Lengths are in units of
// l0 and speeds of sqrt(g l0) unless said otherwise.

// 1-D search (search_1d.cpp).
/// The domain's ends are evaluated this close inside them (x l0): a few thousand ulp of l0,
/// as close to the touchdown height as a stride can start and still differ from it.
inline constexpr double kEndGap = 1e-12;
/// Feasible-window ends found to this by bisection (x l0): about 30 halvings of a sample
/// spacing, far below any window the sampling can find, far above the ulp of l0.
inline constexpr double kWindowTol = 1e-9;
/// |P_E(y) - y| below this at a dip without a sign change is a double root within tolerance
/// (x l0): ten times the map's RK4 noise at unit scale, so noise alone cannot hide a pair.
inline constexpr double kDoubleRootTol = 1e-12;
/// Cap on the safeguarded regula falsi: the safeguard bisects whenever a step fails to halve
/// the bracket, so the bracket halves at least every second iteration, and ~57 halvings take
/// the widest bracket (the search interval, at most max_apex_height = 10 l0) to the spacing of
/// doubles near l0: a refinement ends within ~115 iterations; 200 only stops a bracket stuck
/// at that spacing (a root_tol below it).
inline constexpr int kMaxRegulaFalsiIterations = 200;
/// A refined root is kept when |P_E(y) - y| <= this (x l0) there: a real root's residual is
/// about |P_E' - 1| root_tol (~1e-11 l0 at the default), while a jump of P_E (a change of the
/// stance's event sequence) bracketed as a sign change keeps a residual of the jump's size.
inline constexpr double kRootResidualTol = 1e-6;
/// The multiplier's difference step as a fraction of the search interval (slope_1d says why
/// 4e-5), and how far it may shrink (six tenfold steps) when a difference stride is infeasible.
inline constexpr double kSlopeStep = 4e-5;
inline constexpr double kSlopeMinStepFraction = 1e-6;
/// Cap on the golden-section refinement of a dip: 0.618^80 ~ 2e-17 of a sample spacing, below
/// kWindowTol for any interval, so the width test ends it first.
inline constexpr int kMaxDipIterations = 80;
/// A dip through a, m, b may reach zero when |g(m)| <= this many times the local change of g:
/// a parabola through the three samples can dip by about that much below m between them.
inline constexpr double kDipReach = 4.0;

// 2-D search (fixedpoints.cpp), in the scaled variables (y/l0, vx/sqrt(g l0)).
/// Forward-difference step of Newton's Jacobian: near sqrt(1e-13), the optimum for a map with
/// ~1e-13 noise (truncation h P'' against noise / h); the Jacobian only steers Newton, the
/// root's accuracy is set by F = P(z) - z and root_tol.
inline constexpr double kNewtonJacobianStep = 1e-7;
/// |det(DP - I)| at or below this: the Newton step is singular (a multiplier within ~1e-14 of
/// 1, a fold) and the seed is given up; about 50 ulp of 1.
inline constexpr double kSingularDet = 1e-14;
/// Step halvings of the damped Newton step before the seed is given up: down to 2^-11 ~ 5e-4
/// of the full step.
inline constexpr int kNewtonHalvings = 12;
/// Apexes of the run from the start apex used as seeds after the start itself: a run that
/// settles on a stable fixed point brings the seeds near it within a few strides; one stride
/// per seed keeps this cheap next to the Newton searches.
inline constexpr int kRunSeeds = 6;
/// Two Newton roots closer than this (both components) are one fixed point: far above the
/// roots' accuracy (root_tol / l0, 1e-11 by default), far below the distance of distinct
/// fixed points of the map.
inline constexpr double kSameRoot = 1e-7;
/// The multipliers' central-difference steps: from this, tenfold smaller while a difference
/// stride is infeasible, down to kMultiplierMinStep: at 1e-5 the truncation (h^2 times the
/// third derivative) and the noise (1e-13 / h) are near their balance (1e-13)^(1/3) ~ 5e-5.
inline constexpr double kMultiplierStep = 1e-5;
inline constexpr double kMultiplierMinStep = 1e-8;

class Scheduler;
struct Promise;
using Handle = std::coroutine_handle<Promise>;

/// A search coroutine; it starts suspended and is resumed by the Scheduler only.
class [[nodiscard]] Task {
 public:
  using promise_type = Promise;
  explicit Task(Handle h) : h_(h) {}
  Task(Task&& o) noexcept : h_(std::exchange(o.h_, {})) {}
  Task& operator=(Task&& o) noexcept {
    if (this != &o) {
      if (h_) h_.destroy();
      h_ = std::exchange(o.h_, {});
    }
    return *this;
  }
  ~Task() {
    if (h_) h_.destroy();
  }
  Handle handle() const { return h_; }

 private:
  Handle h_;
};

struct Promise {
  Scheduler* scheduler = nullptr;  ///< set before the first resume
  Promise* parent = nullptr;       ///< the search waiting for this one (nullptr: a cell's search or a root)
  bool root = false;               ///< a root task (Scheduler::spawn), not a cell's search
  std::size_t waiting = 0;         ///< strides or child searches still outstanding
  std::exception_ptr error;

  Task get_return_object() { return Task(Handle::from_promise(*this)); }
  std::suspend_always initial_suspend() noexcept { return {}; }
  struct Final {
    bool await_ready() noexcept { return false; }
    void await_suspend(Handle h) noexcept;
    void await_resume() noexcept {}
  };
  Final final_suspend() noexcept { return {}; }
  void return_void() {}
  void unhandled_exception() { error = std::current_exception(); }
};

/// One stride asked for by a search: the start apex (in the cell's parameters) and its outcome.
struct Evaluation {
  ModelParams params;
  StrideOutcome outcome;
};

/// The strides of every search in flight on one thread, served to an engine (StrideQueue),
/// and the cells: taken from a FixedPointQueue when the lanes need work, returned to it when
/// their search ends.
class Scheduler final : public StrideQueue {
 public:
  Scheduler(const RunOptions& o, const FixedPointOptions& f, FixedPointQueue& cells)
      : options_(o), fp_options_(f), cells_(cells) {}

  void request(Evaluation* e, Promise* p) { requests_.push_back({e, p}); }
  void ready(Handle h) {
    h.promise().scheduler = this;
    ready_.push_back(h);
  }
  void cell_search_ended(Promise* p) { ended_.push_back(p); }

  /// Root tasks besides the cells (e.g. the rows of `boundaries`, which search their cells as
  /// child searches and then follow their branches): `more(s)` is called when no stride is asked
  /// for and no cell is left, and either spawns a root task (true) or has none left (false). A
  /// root task reports its own result; it is destroyed when it ends, its error rethrown.
  void set_roots(std::function<bool(Scheduler&)> more) { more_ = std::move(more); }
  void spawn(Task t) {
    roots_.push_back(std::move(t));
    roots_.back().handle().promise().root = true;
    ready(roots_.back().handle());
  }

  bool next(std::size_t& id, ModelParams& params) override {
    for (;;) {
      run_ready();
      if (!requests_.empty()) break;
      if (!start_cell() && !(more_ && more_(*this))) return false;  // no stride asked for, no cell or root left
    }
    const Pending r = requests_.front();
    requests_.pop_front();
    if (free_.empty()) {
      free_.push_back(flight_.size());
      flight_.emplace_back();
    }
    id = free_.back();
    free_.pop_back();
    flight_[id] = r;
    params = r.eval->params;
    return true;
  }

  void done(std::size_t id, const StrideOutcome& outcome) override {
    const Pending r = flight_[id];
    free_.push_back(id);
    r.eval->outcome = outcome;
    if (--r.promise->waiting == 0) ready(Handle::from_promise(*r.promise));
  }

 private:
  struct Pending {
    Evaluation* eval = nullptr;
    Promise* promise = nullptr;
  };
  struct Cell {
    std::size_t id;
    ApexMap map;
    FixedPointResult result;
    Task task;
  };

  bool start_cell();
  void run_ready();
  void end_root(Promise* p);

  const RunOptions& options_;
  const FixedPointOptions& fp_options_;
  FixedPointQueue& cells_;
  std::deque<Pending> requests_;  // asked for, not handed to the engine yet
  std::vector<Pending> flight_;   // in the engine, by id
  std::vector<std::size_t> free_; // unused ids of flight_
  std::deque<Handle> ready_;      // searches to resume
  std::vector<Promise*> ended_;   // cell searches that reached their end
  std::list<Cell> running_;       // cells whose search is in flight
  std::function<bool(Scheduler&)> more_;  // the source of root tasks (none: cells only)
  std::list<Task> roots_;         // root tasks in flight
};

inline void Promise::Final::await_suspend(Handle h) noexcept {
  Promise& p = h.promise();
  if (p.parent == nullptr) p.scheduler->cell_search_ended(&p);
  else if (--p.parent->waiting == 0) p.scheduler->ready(Handle::from_promise(*p.parent));
}

/// co_await: one stride from `params` (skipped, infeasible, when `skip`).
struct OneStride {
  Scheduler& s;
  Evaluation eval;
  bool skip = false;
  bool await_ready() const noexcept { return skip; }
  void await_suspend(Handle h) {
    h.promise().waiting = 1;
    s.request(&eval, &h.promise());
  }
  StrideOutcome await_resume() const noexcept { return skip ? StrideOutcome{} : eval.outcome; }
};

/// co_await: a round of independent strides; their outcomes land in the evaluations.
struct Round {
  Scheduler& s;
  std::vector<Evaluation>& evals;
  bool await_ready() const noexcept { return evals.empty(); }
  void await_suspend(Handle h) {
    h.promise().waiting = evals.size();
    for (Evaluation& e : evals) s.request(&e, &h.promise());
  }
  void await_resume() const noexcept {}
};

/// co_await: one child task (a coroutine called as a function); rethrows its error. The task is
/// a named local of the caller (`Task sub = f(...); co_await Call{s, sub};`), not a temporary of
/// the co_await expression.
struct Call {
  Scheduler& s;
  Task& task;
  bool await_ready() const noexcept { return false; }
  void await_suspend(Handle h) {
    h.promise().waiting = 1;
    task.handle().promise().parent = &h.promise();
    s.ready(task.handle());
  }
  void await_resume() const {
    if (task.handle().promise().error) std::rethrow_exception(task.handle().promise().error);
  }
};

/// co_await: child searches, run side by side; resumes once all ended (rethrowing the first error).
struct All {
  Scheduler& s;
  std::vector<Task>& tasks;
  bool await_ready() const noexcept { return tasks.empty(); }
  void await_suspend(Handle h) {
    h.promise().waiting = tasks.size();
    for (Task& t : tasks) {
      t.handle().promise().parent = &h.promise();
      s.ready(t.handle());
    }
  }
  void await_resume() const {
    for (const Task& t : tasks)
      if (t.handle().promise().error) std::rethrow_exception(t.handle().promise().error);
  }
};


inline OneStride stride_at(Scheduler& s, const ApexMap& map, double y) { return {s, {map.start_at_energy(y), {}}, false}; }

/// Spectral radius and stability from the multipliers.
void finish_point(FixedPoint& fp);

/// The searches of one cell: 1-D (search_1d.cpp) and 2-D.
Task search_1d(Scheduler& s, const ApexMap& map, const FixedPointOptions& f, FixedPointResult& res);
Task search_2d(Scheduler& s, const ApexMap& map, const FixedPointOptions& f, FixedPointResult& res);

}  // namespace slipsweep::search
