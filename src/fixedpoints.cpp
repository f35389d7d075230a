// Fixed points of the apex return map (fixedpoints.hpp): 1-D bracketing for conservative
// cells, 2-D Newton for the others, both as coroutines over batched strides.
#include "slipsweep/fixedpoints.hpp"
#include "slipsweep/atlas.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <coroutine>
#include <deque>
#include <exception>
#include <limits>
#include <list>
#include <string>
#include <utility>

#include "slipsweep/batch.hpp"

namespace slipsweep {

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string num(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.9g", v);
  return b;
}
}  // namespace

void validate(const FixedPointOptions& f) {
  auto bad = [](const std::string& name, double v, const char* rule) {
    throw InputError(name + " = " + num(v) + ": " + rule);
  };
  if (f.samples < 2) bad("samples", f.samples, "must be >= 2");
  if (f.samples > 1000000) bad("samples", f.samples, "must be <= 1000000");
  if (f.lower_samples > 1000000) bad("lower_samples", f.lower_samples, "must be <= 1000000");
  if (!(f.lower_fraction > 0 && f.lower_fraction < 1)) bad("lower_fraction", f.lower_fraction, "must be in (0, 1)");
  if (!(f.end_fraction > 0 && f.end_fraction < 0.5)) bad("end_fraction", f.end_fraction, "must be in (0, 0.5)");
  if (f.max_fixed_points < 1 || f.max_fixed_points > kMaxFixedPointsLimit)
    bad("max_fixed_points", f.max_fixed_points, "must be in 1..16");
  if (!(f.root_tol > 0 && f.root_tol < 1e-3)) bad("root_tol", f.root_tol, "must be in (0, 1e-3)");
  if (f.newton_seeds > 16) bad("newton_seeds", f.newton_seeds, "must be in 0..16");
  if (f.newton_iterations < 1 || f.newton_iterations > 1000)
    bad("newton_iterations", f.newton_iterations, "must be in 1..1000");
}

// ---- one stride -----------------------------------------------------------------------------

ApexMap::ApexMap(const ModelParams& p, const RunOptions& o) : p_(p), o_(o) {
  y_td_ = touchdown_height(p);
  y_hi_ = std::min(p.energy / (p.m * p.g), o.classify.max_apex_height * p.l0);
}

ModelParams ApexMap::start(double y, double vx) const {
  ModelParams q = p_;
  q.apex_height = y;
  q.energy = p_.m * (p_.g * y + 0.5 * vx * vx);
  return q;
}

ModelParams ApexMap::start_at_energy(double y) const {
  ModelParams q = p_;
  q.apex_height = y;
  return q;
}

bool ApexMap::stride_at_energy(double y, Apex& next, std::uint64_t& steps) const {
  const StrideOutcome out = slipsweep::stride(start_at_energy(y), o_);
  steps += out.steps;
  next = out.next;
  return out.feasible;
}

// ---- the search as coroutines over rounds of strides ------------------------------------------
//
// The search of a cell is written as sequential code that asks for strides with co_await: one
// stride, a round of independent strides, or a set of child searches (one per bracket or Newton
// seed) that run side by side. A Scheduler per thread collects the strides every suspended search
// asks for and hands them to an engine through the StrideQueue interface: the batch engine's lanes
// (strides of many cells at once) or the scalar engine (one at a time). A stride's outcome is the
// same bits on either engine and a search sees only its own outcomes, so a cell's result does not
// depend on the engine, on the other cells in flight or on the order strides complete in.

namespace {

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
  Promise* parent = nullptr;       ///< the search waiting for this one (nullptr: a cell's search)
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

  bool next(std::size_t& id, ModelParams& params) override {
    for (;;) {
      run_ready();
      if (!requests_.empty()) break;
      if (!start_cell()) return false;  // no stride asked for and no cell left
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

  const RunOptions& options_;
  const FixedPointOptions& fp_options_;
  FixedPointQueue& cells_;
  std::deque<Pending> requests_;  // asked for, not handed to the engine yet
  std::vector<Pending> flight_;   // in the engine, by id
  std::vector<std::size_t> free_; // unused ids of flight_
  std::deque<Handle> ready_;      // searches to resume
  std::vector<Promise*> ended_;   // cell searches that reached their end
  std::list<Cell> running_;       // cells whose search is in flight
};

void Promise::Final::await_suspend(Handle h) noexcept {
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

OneStride stride_at(Scheduler& s, const ApexMap& map, double y) { return {s, {map.start_at_energy(y), {}}, false}; }

Task search_cell(Scheduler& s, const ApexMap& map, const FixedPointOptions& f, FixedPointResult& res);

void Scheduler::run_ready() {
  while (!ready_.empty()) {
    const Handle h = ready_.front();
    ready_.pop_front();
    h.resume();
    for (Promise* p : ended_) {
      const auto it = std::find_if(running_.begin(), running_.end(),
                                   [&](const Cell& c) { return &c.task.handle().promise() == p; });
      const std::exception_ptr error = p->error;
      const std::size_t id = it->id;
      const FixedPointResult result = std::move(it->result);
      running_.erase(it);
      if (error) {
        ended_.clear();
        std::rethrow_exception(error);
      }
      cells_.done(id, result);
    }
    ended_.clear();
  }
}

bool Scheduler::start_cell() {
  std::size_t id;
  ModelParams p;
  if (!cells_.next(id, p)) return false;
  running_.push_back(Cell{id, ApexMap(p, options_), {}, Task(Handle{})});
  Cell& c = running_.back();  // a list node: the search refers to its map and result
  c.task = search_cell(*this, c.map, fp_options_, c.result);
  ready(c.task.handle());
  return true;
}

// ---- 1-D: conservative cells ------------------------------------------------------------------

void finish_point(FixedPoint& fp) {
  double r = 0;
  for (const auto& m : fp.multiplier)
    if (!std::isnan(m.real())) r = std::max(r, std::abs(m));
  fp.spectral_radius = std::isnan(fp.multiplier[0].real()) ? kNaN : r;
  fp.stable = fp.spectral_radius < 1.0;
}

/// A sign change of g(y) = P_E(y) - y between two feasible samples, and the root found in it.
struct Bracket {
  double a, ga, b, gb;
  bool found = false;
  double root = 0;
};

/// Refine the root of g in [a, b] (g(a) g(b) < 0) to a bracket no wider than tol: regula falsi
/// with the Illinois modification, and a bisection whenever a step fails to halve the bracket.
/// Not found when g is not feasible inside the bracket or does not go to zero (a jump).
Task refine_root(Scheduler& s, const ApexMap& map, Bracket& br, double tol, std::uint64_t& steps) {
  double a = br.a, ga = br.ga, b = br.b, gb = br.gb;
  int side = 0;  // which end was kept last (-1 a, +1 b): Illinois halves its value on repeats
  double width = b - a;
  for (int it = 0; it < 200 && b - a > tol; ++it) {
    double m = (a * gb - b * ga) / (gb - ga);
    if (!(m > a && m < b) || (b - a) > 0.5 * width) m = 0.5 * (a + b);  // safeguard: bisect
    width = b - a;
    const StrideOutcome o = co_await stride_at(s, map, m);
    steps += o.steps;
    if (!o.feasible) co_return;
    const double gm = o.next.height - m;
    if (gm == 0.0) {
      br.found = true, br.root = m;
      co_return;
    }
    if ((gm < 0) == (ga < 0)) {
      a = m, ga = gm;
      if (side == -1) gb *= 0.5;
      side = -1;
    } else {
      b = m, gb = gm;
      if (side == +1) ga *= 0.5;
      side = +1;
    }
  }
  const double root = 0.5 * (a + b);
  const StrideOutcome o = co_await stride_at(s, map, root);
  steps += o.steps;
  // A jump of P_E (a change of the stance's event) brackets a sign change that is no root.
  if (o.feasible && std::abs(o.next.height - root) <= 1e-6 * map.params().l0) br.found = true, br.root = root;
}

/// The multiplier P_E'(y*): central differences at h and h/2, Richardson-extrapolated (error
/// O(h^4)); h = 4e-5 of the interval keeps the RK4 noise of the map (~1e-13 relative) below 1e-8
/// in the slope while the h^4 term stays far below it, even 10 mm above the lower end where P_E
/// bends fast (a plain central difference at this h is off by ~1e-6 there). h shrinks tenfold
/// while one of the four strides is infeasible (a point outside the feasible set).
Task slope_1d(Scheduler& s, const ApexMap& map, FixedPoint& fp, std::uint64_t& steps) {
  const double h0 = 4e-5 * (map.y_upper() - map.y_touchdown()), y = fp.apex_height;
  for (double h = h0; h > h0 * 1e-3; h *= 0.1) {
    std::vector<Evaluation> ev(4);
    const double at[4] = {y + h, y - h, y + 0.5 * h, y - 0.5 * h};
    for (int i = 0; i < 4; ++i) ev[i].params = map.start_at_energy(at[i]);
    co_await Round{s, ev};
    bool ok = true;
    for (const Evaluation& e : ev) steps += e.outcome.steps, ok = ok && e.outcome.feasible;
    if (!ok) continue;
    const double d1 = (ev[0].outcome.next.height - ev[1].outcome.next.height) / (2.0 * h);
    const double d2 = (ev[2].outcome.next.height - ev[3].outcome.next.height) / h;
    fp.multiplier[0] = {(4.0 * d2 - d1) / 3.0, 0.0};
    co_return;
  }
}

Task search_1d(Scheduler& s, const ApexMap& map, const FixedPointOptions& f, FixedPointResult& res) {
  const double lo = map.y_touchdown(), hi = map.y_upper();
  if (!(hi > lo)) co_return;
  // Round 1: every sample of P_E.
  const std::vector<double> ys = sample_heights(lo, hi, f);
  std::vector<Evaluation> ev(ys.size());
  for (std::size_t i = 0; i < ys.size(); ++i) ev[i].params = map.start_at_energy(ys[i]);
  co_await Round{s, ev};
  std::vector<double> gs(ys.size());
  for (std::size_t i = 0; i < ys.size(); ++i) {
    res.steps += ev[i].outcome.steps;
    gs[i] = ev[i].outcome.next.height - ys[i];
  }
  const auto ok = [&](std::size_t i) { return ev[i].outcome.feasible; };

  // Every sign change between consecutive feasible samples, refined side by side; a sample
  // where g is exactly 0 is a root.
  std::vector<Bracket> brackets;
  brackets.reserve(ys.size());
  for (std::size_t i = 0; i < ys.size(); ++i) {
    if (!ok(i)) continue;
    if (gs[i] == 0.0) brackets.push_back({ys[i], 0, ys[i], 0, true, ys[i]});
    else if (i + 1 < ys.size() && ok(i + 1) && gs[i + 1] != 0.0 && (gs[i] < 0) != (gs[i + 1] < 0))
      brackets.push_back({ys[i], gs[i], ys[i + 1], gs[i + 1]});
  }
  std::vector<Task> refine;
  for (Bracket& br : brackets)
    if (!br.found) refine.push_back(refine_root(s, map, br, f.root_tol, res.steps));
  co_await All{s, refine};

  for (const Bracket& br : brackets)
    if (br.found) ++res.found;
  for (const Bracket& br : brackets) {
    if (!br.found) continue;
    if (res.points.size() == f.max_fixed_points) break;
    FixedPoint fp;
    fp.apex_height = br.root;
    fp.apex_speed = std::sqrt(2.0 * (map.params().energy / map.params().m - map.params().g * br.root));
    fp.multiplier[0] = fp.multiplier[1] = {kNaN, 0.0};
    res.points.push_back(fp);
  }
  std::vector<Task> slopes;
  for (FixedPoint& fp : res.points) slopes.push_back(slope_1d(s, map, fp, res.steps));
  co_await All{s, slopes};
  for (FixedPoint& fp : res.points) finish_point(fp);
}

// ---- 2-D: the others ---------------------------------------------------------------------------

using Vec2 = std::array<double, 2>;
using Mat2 = std::array<std::array<double, 2>, 2>;

/// The 2-D map in scaled variables s = (y/l0, vx/sqrt(g l0)).
struct Map2D {
  const ApexMap& map;
  double ly, lv;  // scales: l0 [m], sqrt(g l0) [m/s]
  /// co_await: one stride from the scaled apex z (infeasible without a stride when vx <= 0).
  OneStride operator()(Scheduler& s, const Vec2& z) const {
    const double vx = z[1] * lv;
    return {s, {map.start(z[0] * ly, vx), {}}, !(vx > 0.0)};
  }
  Vec2 scaled(const Apex& a) const { return {a.height / ly, a.speed / lv}; }
};

/// The strides of a Jacobian of P at z by differences with step h (one round): central
/// (z + h e_c, z - h e_c for c = 0, 1), or forward (z + h e_c) from a known P(z).
std::vector<Evaluation> jacobian_strides(const Map2D& P, const Vec2& z, double h, bool central) {
  std::vector<Evaluation> ev;
  for (int c = 0; c < 2; ++c)
    for (int sign : {+1, -1}) {
      if (sign < 0 && !central) continue;
      Vec2 w = z;
      w[c] += sign * h;
      ev.push_back({P.map.start(w[0] * P.ly, w[1] * P.lv), {}});
    }
  return ev;
}

/// The Jacobian from those strides (pz = P(z) for the forward one); false when one is infeasible.
bool jacobian_from(const Map2D& P, const std::vector<Evaluation>& ev, const Vec2& pz, double h, bool central, Mat2& J,
                   std::uint64_t& steps) {
  bool ok = true;
  for (const Evaluation& e : ev) steps += e.outcome.steps, ok = ok && e.outcome.feasible;
  if (!ok) return false;
  for (int c = 0; c < 2; ++c) {
    const Vec2 pu = P.scaled(ev[central ? 2 * c : c].outcome.next);
    if (central) {
      const Vec2 pd = P.scaled(ev[2 * c + 1].outcome.next);
      for (int r = 0; r < 2; ++r) J[r][c] = (pu[r] - pd[r]) / (2 * h);
    } else {
      for (int r = 0; r < 2; ++r) J[r][c] = (pu[r] - pz[r]) / h;
    }
  }
  return true;
}

/// Where a Newton search from one seed ended.
struct NewtonEnd {
  bool found = false;
  Vec2 root{};
};

/// Newton on F(z) = P(z) - z from `z`, with step halving while P is infeasible or |F| grows.
Task newton(Scheduler& s, const Map2D& P, Vec2 z, double tol, std::uint32_t iterations, NewtonEnd& end,
            std::uint64_t& steps) {
  StrideOutcome o = co_await P(s, z);
  steps += o.steps;
  if (!o.feasible) co_return;
  Vec2 pz = P.scaled(o.next);
  Vec2 F{pz[0] - z[0], pz[1] - z[1]};
  for (std::uint32_t it = 0; it < iterations; ++it) {
    Mat2 J{};
    std::vector<Evaluation> jev = jacobian_strides(P, z, 1e-7, false);
    co_await Round{s, jev};
    if (!jacobian_from(P, jev, pz, 1e-7, false, J, steps)) co_return;
    const double a = J[0][0] - 1, b = J[0][1], c = J[1][0], d = J[1][1] - 1;  // DF = DP - I
    const double det = a * d - b * c;
    if (!(std::abs(det) > 1e-14)) co_return;
    const Vec2 step{-(d * F[0] - b * F[1]) / det, -(-c * F[0] + a * F[1]) / det};
    const double norm_f = std::hypot(F[0], F[1]);
    double t = 1.0;
    bool moved = false;
    for (int k = 0; k < 12; ++k, t *= 0.5) {
      const Vec2 trial{z[0] + t * step[0], z[1] + t * step[1]};
      o = co_await P(s, trial);
      steps += o.steps;
      if (!o.feasible) continue;
      const Vec2 pt = P.scaled(o.next);
      const Vec2 Ft{pt[0] - trial[0], pt[1] - trial[1]};
      if (std::hypot(Ft[0], Ft[1]) < norm_f || t * std::hypot(step[0], step[1]) <= tol) {
        z = trial, pz = pt, F = Ft;
        moved = true;
        break;
      }
    }
    if (!moved) co_return;
    if (t * std::hypot(step[0], step[1]) <= tol) {
      end = {true, z};
      co_return;
    }
  }
}

/// The multipliers at a 2-D fixed point: eigenvalues of a central-difference Jacobian in the
/// scaled variables (the multipliers do not depend on scaling); the step shrinks when a fixed
/// point lies so close to the feasible set's edge (e.g. a touchdown just above l0 cos gamma_td)
/// that a difference stride is infeasible.
Task multipliers_2d(Scheduler& s, const Map2D& P, Vec2 z, FixedPoint& fp, std::uint64_t& steps) {
  Mat2 J{};
  bool have_j = false;
  for (double h = 1e-5; h > 1e-8 && !have_j; h *= 0.1) {
    std::vector<Evaluation> ev = jacobian_strides(P, z, h, true);
    co_await Round{s, ev};
    have_j = jacobian_from(P, ev, z, h, true, J, steps);
  }
  if (have_j) {
    const double tr = J[0][0] + J[1][1], det = J[0][0] * J[1][1] - J[0][1] * J[1][0];
    const double disc = 0.25 * tr * tr - det;
    if (disc >= 0) {
      const double sq = std::sqrt(disc);
      // the root of larger modulus without cancellation, the other from the determinant
      const double big = 0.5 * tr + (tr >= 0 ? sq : -sq);
      const double small = big != 0.0 ? det / big : 0.0;
      fp.multiplier[0] = {big, 0.0};
      fp.multiplier[1] = {small, 0.0};
    } else {
      const double im = std::sqrt(-disc);
      fp.multiplier[0] = {0.5 * tr, im};
      fp.multiplier[1] = {0.5 * tr, -im};
    }
  }
  finish_point(fp);
}

Task search_2d(Scheduler& s, const ApexMap& map, const FixedPointOptions& f, FixedPointResult& res) {
  res.two_dimensional = true;
  const ModelParams& p = map.params();
  const Map2D P{map, p.l0, std::sqrt(p.g * p.l0)};
  const double tol = f.root_tol / p.l0;

  // Seeds: the start apex and the first apexes of the run from it, then the grid.
  std::vector<Vec2> seeds;
  const double v0 = start_speed(p);
  if (std::isfinite(v0) && v0 > 0) {
    Vec2 z{p.apex_height / P.ly, v0 / P.lv};
    seeds.push_back(z);
    for (int i = 0; i < 6; ++i) {
      const StrideOutcome o = co_await P(s, z);
      res.steps += o.steps;
      if (!o.feasible) break;
      z = P.scaled(o.next);
      seeds.push_back(z);
    }
  }
  const double lo = map.y_touchdown(), hi = map.y_upper();
  const double vref = std::isfinite(v0) && v0 > 0 ? v0 : std::sqrt(p.g * p.l0);
  const std::uint32_t n = f.newton_seeds;
  for (std::uint32_t i = 0; i < n && hi > lo; ++i)
    for (std::uint32_t j = 0; j < n; ++j) {
      const double u = (double(i) + 0.5) / double(n);  // squared: denser near the lower end
      const double y = lo + (hi - lo) * u * u;
      const double vx = vref * (n == 1 ? 1.0 : 0.5 + double(j) / double(n - 1));
      seeds.push_back({y / P.ly, vx / P.lv});
    }

  // Newton from every seed side by side; roots deduplicated in seed order.
  std::vector<NewtonEnd> ends(seeds.size());
  std::vector<Task> searches;
  for (std::size_t i = 0; i < seeds.size(); ++i)
    searches.push_back(newton(s, P, seeds[i], tol, f.newton_iterations, ends[i], res.steps));
  co_await All{s, searches};
  std::vector<Vec2> roots;
  for (const NewtonEnd& e : ends) {
    if (!e.found) continue;
    const Vec2& r = e.root;
    const bool seen = std::any_of(roots.begin(), roots.end(), [&](const Vec2& q) {
      return std::abs(q[0] - r[0]) < 1e-7 && std::abs(q[1] - r[1]) < 1e-7;
    });
    if (!seen) roots.push_back(r);
  }
  std::sort(roots.begin(), roots.end(), [](const Vec2& a, const Vec2& b) { return a[0] < b[0]; });
  res.found = static_cast<std::uint32_t>(roots.size());
  for (std::size_t i = 0; i < roots.size() && res.points.size() < f.max_fixed_points; ++i) {
    FixedPoint fp;
    fp.apex_height = roots[i][0] * P.ly;
    fp.apex_speed = roots[i][1] * P.lv;
    fp.multiplier[0] = fp.multiplier[1] = {kNaN, 0.0};
    res.points.push_back(fp);
  }
  std::vector<Task> mults;
  for (std::size_t i = 0; i < res.points.size(); ++i) mults.push_back(multipliers_2d(s, P, roots[i], res.points[i], res.steps));
  co_await All{s, mults};
}

Task search_cell(Scheduler& s, const ApexMap& map, const FixedPointOptions& f, FixedPointResult& res) {
  return map.conservative() ? search_1d(s, map, f, res) : search_2d(s, map, f, res);
}

/// One cell, for find_fixed_points.
class OneCell final : public FixedPointQueue {
 public:
  explicit OneCell(const ModelParams& p) : p_(p) {}
  bool next(std::size_t& id, ModelParams& params) override {
    if (taken_) return false;
    taken_ = true;
    id = 0, params = p_;
    return true;
  }
  void done(std::size_t, const FixedPointResult& r) override { result = r; }
  FixedPointResult result;

 private:
  ModelParams p_;
  bool taken_ = false;
};

}  // namespace

std::vector<double> sample_heights(double lo, double hi, const FixedPointOptions& f) {
  std::vector<double> u;
  u.reserve(f.samples + f.lower_samples + 2);
  for (std::uint32_t i = 1; i < f.samples; ++i) u.push_back(double(i) / double(f.samples));
  for (std::uint32_t j = 1; j <= f.lower_samples; ++j)
    u.push_back(f.lower_fraction * double(j) / double(f.lower_samples + 1));
  u.push_back(f.end_fraction);
  u.push_back(1.0 - f.end_fraction);
  std::sort(u.begin(), u.end());
  std::vector<double> y;
  y.reserve(u.size());
  for (double v : u) {
    const double h = lo + (hi - lo) * v;
    if (h > lo && h < hi && (y.empty() || h > y.back())) y.push_back(h);
  }
  return y;
}

void find_fixed_points(const RunOptions& o, const FixedPointOptions& f, FixedPointQueue& cells, bool batched) {
  Scheduler scheduler(o, f, cells);
  if (batched) run_strides_batch(o, scheduler);
  else run_strides_scalar(o, scheduler);
}

FixedPointResult find_fixed_points(const ModelParams& p, const RunOptions& o, const FixedPointOptions& f) {
  OneCell cell(p);
  find_fixed_points(o, f, cell, false);
  return cell.result;
}

}  // namespace slipsweep

// ---- the atlas ------------------------------------------------------------------------------

namespace slipsweep {

Atlas::Atlas(std::size_t n, std::size_t k)
    : cells(n), kept(k), count(n, 0), map_dimension(n, 0), steps(n, 0), height(n * k, kNaN), speed(n * k, kNaN),
      radius(n * k, kNaN), stable(n * k, 255), mult_re(n * k * 2, kNaN), mult_im(n * k * 2, kNaN) {}

void Atlas::set(std::size_t cell, const FixedPointResult& r) {
  count[cell] = static_cast<std::uint8_t>(std::min<std::uint32_t>(r.found, 254));
  map_dimension[cell] = r.two_dimensional ? 2 : 1;
  steps[cell] = r.steps;
  for (std::size_t i = 0; i < r.points.size() && i < kept; ++i) {
    const FixedPoint& p = r.points[i];
    const std::size_t at = cell * kept + i;
    height[at] = p.apex_height;
    speed[at] = p.apex_speed;
    radius[at] = p.spectral_radius;
    stable[at] = std::isnan(p.spectral_radius) ? 255 : (p.stable ? 1 : 0);
    for (std::size_t m = 0; m < 2; ++m) {
      mult_re[2 * at + m] = p.multiplier[m].real();
      mult_im[2 * at + m] = std::isnan(p.multiplier[m].real()) ? kNaN : p.multiplier[m].imag();
    }
  }
}

AtlasSummary summarize(const Atlas& a) {
  AtlasSummary s;
  s.cells = a.cells;
  for (std::size_t c = 0; c < a.cells; ++c) {
    s.rk4_steps += a.steps[c];
    (a.map_dimension[c] == 2 ? s.map_2d : s.map_1d)++;
    bool any_stable = false;
    for (std::size_t i = 0; i < a.kept; ++i) any_stable = any_stable || a.stable[c * a.kept + i] == 1;
    if (any_stable) ++s.stable;
    else if (a.count[c] > 0) ++s.only_unstable;
    else ++s.none;
  }
  return s;
}

Sweep atlas_sweep(const Sweep& sweep, bool& dropped) {
  Sweep s = sweep;
  dropped = false;
  for (std::size_t i = 0; i < s.axes.size(); ++i)
    if (s.axes[i].param == Param::apex_height) {
      s.base.apex_height = s.axes[i].values.front() * s.axes[i].to_si;
      s.axes.erase(s.axes.begin() + static_cast<std::ptrdiff_t>(i));
      dropped = true;
      break;
    }
  return s;
}

}  // namespace slipsweep
