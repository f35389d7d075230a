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
#include "fixedpoint_search.hpp"

namespace slipsweep {

void validate(const FixedPointOptions& f) {
  for (const OptionInfo<FixedPointOptions>& opt : kFixedPointOptions)
    if (const std::string bad = rule_violation(opt.key, opt.rule, opt.get(f)); !bad.empty())
      throw OptionError(block_name(&f), opt.key, bad);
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

// ---- the scheduler ----------------------------------------------------------------------------

namespace search {

namespace {
Task search_cell(Scheduler& s, const ApexMap& map, const FixedPointOptions& f, FixedPointResult& res);

/// The gait of one stride from each fixed point found (FixedPoint::gait), by the scalar engine
/// (the batch engine's strides are the same bits, so a cell's result does not depend on which).
void add_gait(const ApexMap& map, FixedPointResult& res) {
  for (FixedPoint& fp : res.points) {
    const ModelParams start = res.two_dimensional ? map.start(fp.apex_height, fp.apex_speed)
                                                  : map.start_at_energy(fp.apex_height);
    fp.gait = RunResult{};
    (void)slipsweep::stride(start, map.options(), fp.gait);
  }
}
}  // namespace

void Scheduler::run_ready() {
  while (!ready_.empty()) {
    const Handle h = ready_.front();
    ready_.pop_front();
    h.resume();
    for (Promise* p : ended_) {
      if (p->root) {
        end_root(p);
        continue;
      }
      const auto it = std::find_if(running_.begin(), running_.end(),
                                   [&](const Cell& c) { return &c.task.handle().promise() == p; });
      const std::exception_ptr error = p->error;
      const std::size_t id = it->id;
      const ApexMap map = it->map;
      FixedPointResult result = std::move(it->result);
      running_.erase(it);
      if (error) {
        ended_.clear();
        std::rethrow_exception(error);
      }
      add_gait(map, result);
      cells_.done(id, result);
    }
    ended_.clear();
  }
}

void Scheduler::end_root(Promise* p) {
  const auto it = std::find_if(roots_.begin(), roots_.end(), [&](const Task& t) { return &t.handle().promise() == p; });
  const std::exception_ptr error = p->error;
  roots_.erase(it);
  if (error) {
    ended_.clear();
    std::rethrow_exception(error);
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
    std::vector<Evaluation> jev = jacobian_strides(P, z, kNewtonJacobianStep, false);
    co_await Round{s, jev};
    if (!jacobian_from(P, jev, pz, kNewtonJacobianStep, false, J, steps)) co_return;
    const double a = J[0][0] - 1, b = J[0][1], c = J[1][0], d = J[1][1] - 1;  // DF = DP - I
    const double det = a * d - b * c;
    if (!(std::abs(det) > kSingularDet)) co_return;
    const Vec2 step{-(d * F[0] - b * F[1]) / det, -(-c * F[0] + a * F[1]) / det};
    const double norm_f = std::hypot(F[0], F[1]);
    double t = 1.0;
    bool moved = false;
    for (int k = 0; k < kNewtonHalvings; ++k, t *= 0.5) {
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
  for (double h = kMultiplierStep; h > kMultiplierMinStep && !have_j; h *= 0.1) {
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
    for (int i = 0; i < kRunSeeds; ++i) {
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
      return std::abs(q[0] - r[0]) < kSameRoot && std::abs(q[1] - r[1]) < kSameRoot;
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


namespace {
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

}  // namespace search

using search::OneCell;
using search::Scheduler;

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
