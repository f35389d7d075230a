// Stability boundaries along a sweep's last axis (boundaries.hpp): pseudo-arclength
// continuation of the fixed points of P_E in (y, p), events located on the branch.
#include "slipsweep/boundaries.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <limits>
#include <thread>

#include "slipsweep/atlas.hpp"
#include "slipsweep/engine.hpp"
#include "slipsweep/batch.hpp"
#include "slipsweep/fixedpoints.hpp"
#include "boundaries_row.hpp"
namespace slipsweep {

const char* boundary_kind_name(BoundaryKind k) {
  switch (k) {
    case BoundaryKind::flip: return "flip";
    case BoundaryKind::fold: return "fold";
    case BoundaryKind::graze: return "graze";
    case BoundaryKind::neimark_sacker: return "neimark_sacker";
    case BoundaryKind::end: return "end";
    case BoundaryKind::range: return "range";
  }
  return "?";
}

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
using search::Call;
using search::Evaluation;
using search::OneStride;
using search::Round;
using search::Scheduler;
using search::Task;

/// The map P_E of one row as a function of (y, p): p is the last axis' value in its units.
class RowMap {
 public:
  RowMap(const Sweep& grid, std::size_t row) : sweep_(grid), row_(row) {
    sweep_.axes.back().values = {grid.axes.back().values.front()};
    l0_ = grid.cell_params(row * grid.axes.back().values.size()).l0;
  }
  /// The row's cell at the last axis' value p (the row sweep's one value, set per call).
  ModelParams params(double p) const {
    sweep_.axes.back().values[0] = p;
    return sweep_.cell_params(row_);
  }
  /// The stride from apex height y at the row's energy, at p.
  Evaluation at(double y, double p) const {
    ModelParams q = params(p);
    q.apex_height = y;
    return {q, {}};
  }
  OneStride stride(Scheduler& s, double y, double p) const { return {s, at(y, p), false}; }
  /// g(y, p) = P_E(y) - y from the outcome of the stride from y; false when it is not feasible.
  bool g(const StrideOutcome& o, double y, double& out) {
    ++strides, steps += o.steps;
    if (!o.feasible) return false;
    out = o.next.height - y;
    return true;
  }
  bool g(const Evaluation& e, double& out) { return g(e.outcome, e.params.apex_height, out); }
  /// co_await: g(y, p) into out, ok false when the stride is not feasible.
  Task g(Scheduler& s, double y, double p, double& out, bool& ok) {
    const StrideOutcome o = co_await stride(s, y, p);
    ok = g(o, y, out);
  }
  double y_touchdown(double p) const { return touchdown_height(params(p)); }
  double speed(double y, double p) const {
    const ModelParams q = params(p);
    return std::sqrt(2.0 * (q.energy / q.m - q.g * y));
  }
  double l0() const { return l0_; }
  std::uint64_t strides = 0, steps = 0;  ///< strides and RK4 steps spent

 private:
  mutable Sweep sweep_;  // the grid with the last axis reduced to one value
  std::size_t row_;
  double l0_ = 1;
};

/// A point of the branch in scaled coordinates with its tangent and derivatives.
struct Node {
  double y = 0, p = 0;     // [m], axis units
  double gy = 0, gp = 0;   // dg/dy, dg/dp
  double ty = 0, tp = 0;   // unit tangent in scaled coordinates (y / ys, p / span)
  double lambda() const { return gy + 1.0; }
};

/// Continuation of the branches of one row. Each step is a task over the scheduler's strides;
/// the independent strides of a difference quotient are asked for as one round.
class Tracer {
 public:
  Tracer(RowMap& map, double lo, double hi) : m_(map), lo_(lo), hi_(hi), span_(hi - lo) {
    ys_ = 0.1 * map.l0();
    hy_ = 1e-6 * map.l0();
    hp_ = 1e-7 * span_;
  }

  /// Derivatives of g at (y, p) by central differences; ok false when a stride is infeasible.
  Task derivatives(Scheduler& s, Node& n, bool& ok) {
    ok = false;
    const double hy = std::min(hy_, 0.25 * (n.y - m_.y_touchdown(n.p)));
    if (!(hy > 0)) co_return;
    std::vector<Evaluation> ev{m_.at(n.y + hy, n.p), m_.at(n.y - hy, n.p), m_.at(n.y, n.p + hp_),
                               m_.at(n.y, n.p - hp_)};
    co_await Round{s, ev};
    double a, b, c, d;
    const bool fa = m_.g(ev[0], a), fb = m_.g(ev[1], b), fc = m_.g(ev[2], c), fd = m_.g(ev[3], d);
    if (!(fa && fb && fc && fd)) co_return;
    n.gy = (a - b) / (2 * hy);
    n.gp = (c - d) / (2 * hp_);
    // tangent: null vector of (gy ys, gp span) in scaled coordinates
    const double Fy = n.gy * ys_, Fp = n.gp * span_;
    const double norm = std::hypot(Fy, Fp);
    n.ty = -Fp / norm, n.tp = Fy / norm;
    ok = std::isfinite(norm) && norm > 0;
  }

  /// The multiplier P_E'(y) at a fixed point (NaN: none): central differences at h and h/2,
  /// Richardson-extrapolated, in s = sqrt(y - l0 cos gamma_td) (the touchdown speed is linear in
  /// s, so P_E is smooth in s while its slope in y grows like 1/s near touchdown height), then
  /// P_E'(y) = dP/ds / (2 s).
  Task multiplier(Scheduler& s, double y, double p, double& out) {
    out = kNaN;
    const double y_td = m_.y_touchdown(p), s0 = std::sqrt(y - y_td);
    for (double h = std::min(1e-4 * std::sqrt(m_.l0()), 0.25 * s0); h > 1e-9; h *= 0.1) {
      const double at[4] = {s0 + h, s0 - h, s0 + 0.5 * h, s0 - 0.5 * h};
      std::vector<Evaluation> ev;
      for (double x : at) ev.push_back(m_.at(y_td + x * x, p));
      co_await Round{s, ev};
      double v[4];
      bool ok = true;
      for (int i = 0; i < 4; ++i) ok = m_.g(ev[i], v[i]) && ok;
      if (!ok) continue;
      for (int i = 0; i < 4; ++i) v[i] += y_td + at[i] * at[i] - y;  // P_E - y(s0): differences of P_E
      const double d1 = (v[0] - v[1]) / (2 * h), d2 = (v[2] - v[3]) / h;
      out = (4.0 * d2 - d1) / 3.0 / (2.0 * s0);
      co_return;
    }
  }

  /// Newton in y at fixed p from y0 (slope gy0): the fixed point y, ok false when none.
  Task root_at(Scheduler& s, double p, double y0, double gy0, double& y, bool& ok) {
    ok = false;
    y = y0;
    double gy = gy0;
    for (int it = 0; it < 30; ++it) {
      double g;
      bool fine;
      { search::Task sub = m_.g(s, y, p, g, fine); co_await Call{s, sub}; }
      if (!fine) co_return;
      if (!(std::abs(gy) > 1e-12)) co_return;
      const double step = -g / gy;
      y += step;
      if (std::abs(step) < 1e-13 * m_.l0()) {
        ok = true;
        co_return;
      }
      if (it % 4 == 3) {  // refresh the slope now and then
        const double h = std::min(hy_, 0.25 * (y - m_.y_touchdown(p)));
        if (!(h > 0)) co_return;
        std::vector<Evaluation> ev{m_.at(y + h, p), m_.at(y - h, p)};
        co_await Round{s, ev};
        double a, b;
        const bool fa = m_.g(ev[0], a), fb = m_.g(ev[1], b);
        if (!(fa && fb)) co_return;
        gy = (a - b) / (2 * h);
      }
    }
  }

  /// One pseudo-arclength step of length ds from n along dir (+1/-1 times n's tangent).
  Task step(Scheduler& s, const Node& n, double ds, double dir, Node& out, int& iterations, bool& ok) {
    ok = false;
    const double ty = dir * n.ty, tp = dir * n.tp;
    double Y = n.y / ys_ + ds * ty, P = (n.p - lo_) / span_ + ds * tp;
    const double Yp = Y, Pp = P;
    // chord Newton on (F = g / ys, t . (u - u_pred)) with the Jacobian of n
    const double a = n.gy, b = n.gp * span_ / ys_, c = ty, d = tp;
    const double det = a * d - b * c;
    if (!(std::abs(det) > 1e-14)) co_return;
    for (iterations = 1; iterations <= 10; ++iterations) {
      double g;
      bool fine;
      { search::Task sub = m_.g(s, Y * ys_, lo_ + P * span_, g, fine); co_await Call{s, sub}; }
      if (!fine) co_return;
      const double F = g / ys_, T = ty * (Y - Yp) + tp * (P - Pp);
      const double dY = -(d * F - b * T) / det, dP = -(-c * F + a * T) / det;
      Y += dY, P += dP;
      if (std::abs(dY) < 1e-11 && std::abs(dP) < 1e-11) {
        out.y = Y * ys_, out.p = lo_ + P * span_;
        { search::Task sub = derivatives(s, out, fine); co_await Call{s, sub}; }
        if (!fine) co_return;
        if (out.ty * ty + out.tp * tp < 0) out.ty = -out.ty, out.tp = -out.tp;  // keep the direction
        ok = out.ty * ty + out.tp * tp > 0.99;  // reject turns sharper than 8 degrees
        co_return;
      }
    }
  }

  RowMap& m_;
  double lo_, hi_, span_, ys_, hy_, hp_;
};

/// A located change of stability on a branch, or one of its ends.
struct Event {
  BoundaryKind kind = BoundaryKind::end;
  double p = 0, y = 0, multiplier = kNaN;
  bool stable_above = false;
};

/// An item along a branch: a point (its stability from the monitored multiplier) or an event.
struct Item {
  bool is_event = false;
  Node node;
  Event event;
};

/// A piece of a traced branch in the order met: one item, or the events between two consecutive
/// nodes a and b (located once the branch is traced, all side by side).
struct Piece {
  std::vector<Item> items;
  bool segment = false;
  Node a, b;
};

/// The boundaries of one row: the branches through every seed, their events and stable runs.
class RowSolver {
 public:
  RowSolver(RowMap& m, double lo, double hi) : m_(m), t_(m, lo, hi), lo_(lo), hi_(hi), span_(hi - lo) {}

  /// lambda(y*(p), p) + 1 between a and b (y* by Newton from the interpolation), for flip.
  Task flip_test(Scheduler& s, const Node& a, const Node& b, double p, double& v, bool& ok, double& y_last,
                 double& lam_last) {
    ok = false;
    const double w = (p - a.p) / (b.p - a.p);
    double y;
    bool found;
    {
      search::Task sub = t_.root_at(s, p, a.y + w * (b.y - a.y), a.gy + w * (b.gy - a.gy), y, found);
      co_await Call{s, sub};
    }
    if (!found) co_return;
    double lam;
    { search::Task sub = t_.multiplier(s, y, p, lam); co_await Call{s, sub}; }
    if (std::isnan(lam)) co_return;
    v = lam + 1.0, y_last = y, lam_last = lam, ok = true;
  }

  /// Flip between a and b (lambda + 1 changes sign): the zero of lambda(y*(p), p) + 1.
  Task flip(Scheduler& s, const Node& a, const Node& b, Event& e, bool& ok) {
    ok = false;
    double y_last = a.y, lam_last = kNaN;
    const auto phi = [&](double p, double& v, bool& fine) { return flip_test(s, a, b, p, v, fine, y_last, lam_last); };
    double fa, fb;
    bool oka, okb;
    { search::Task sub = phi(a.p, fa, oka); co_await Call{s, sub}; }
    if (!oka) co_return;
    { search::Task sub = phi(b.p, fb, okb); co_await Call{s, sub}; }
    if (!okb || (fa < 0) == (fb < 0)) co_return;
    double p;
    { search::Task sub = illinois(s, phi, a.p, fa, b.p, fb, 1e-10 * span_, p); co_await Call{s, sub}; }
    double v;
    bool fine = false;
    if (!std::isnan(p)) { search::Task sub = phi(p, v, fine); co_await Call{s, sub}; }
    if (!fine) co_return;
    e = {BoundaryKind::flip, p, y_last, lam_last, (b.p > a.p) == (fb > 0)};
    ok = true;
  }

  /// The extremum of sigma g(., p) over [ya, yb] by golden section: its value and place.
  Task extremum(Scheduler& s, double p, double sigma, double ya, double yb, double& value, double& at, bool& ok) {
    ok = false;
    constexpr double r = 0.6180339887498949;
    double x1 = yb - r * (yb - ya), x2 = ya + r * (yb - ya), f1, f2;
    std::vector<Evaluation> ev{m_.at(x1, p), m_.at(x2, p)};
    co_await Round{s, ev};
    const bool ok1 = m_.g(ev[0], f1), ok2 = m_.g(ev[1], f2);
    if (!(ok1 && ok2)) co_return;
    f1 *= sigma, f2 *= sigma;
    bool fine;
    while (yb - ya > 1e-8 * m_.l0()) {  // the extremum's value is off by g_yy (1e-8 l0)^2 at most
      if (f1 > f2) {
        yb = x2, x2 = x1, f2 = f1, x1 = yb - r * (yb - ya);
        { search::Task sub = m_.g(s, x1, p, f1, fine); co_await Call{s, sub}; }
        if (!fine) co_return;
        f1 *= sigma;
      } else {
        ya = x1, x1 = x2, f1 = f2, x2 = ya + r * (yb - ya);
        { search::Task sub = m_.g(s, x2, p, f2, fine); co_await Call{s, sub}; }
        if (!fine) co_return;
        f2 *= sigma;
      }
    }
    value = std::max(f1, f2), at = f1 > f2 ? x1 : x2;
    ok = true;
  }

  /// Fold between a and b (the branch turns in p): the zero of the extremum of g between the
  /// two fixed points that meet there.
  Task fold(Scheduler& s, const Node& a, const Node& b, Event& e, bool& ok) {
    ok = false;
    const bool max_fold = a.tp > 0;  // a comes first on the way: p rises to the fold
    const double p0 = max_fold ? std::max(a.p, b.p) : std::min(a.p, b.p), dir = max_fold ? 1.0 : -1.0;
    const double w = std::abs(a.y - b.y) + 1e-6 * m_.l0();
    const double ya = std::min(a.y, b.y) - w, yb = std::max(a.y, b.y) + w;
    double g_edge;
    bool fine;
    { search::Task sub = m_.g(s, ya, p0, g_edge, fine); co_await Call{s, sub}; }
    if (!fine) co_return;
    const double sigma = g_edge < 0 ? 1.0 : -1.0;  // the sign of g between the two roots
    double at = 0;
    const auto mval = [&](double p, double& v, bool& okv) { return extremum(s, p, sigma, ya, yb, v, at, okv); };
    double f0, f1 = 0, p1 = p0;
    { search::Task sub = mval(p0, f0, fine); co_await Call{s, sub}; }
    if (!fine || !(f0 > 0)) co_return;
    bool bracketed = false;
    for (double d = std::abs(a.p - b.p) + 1e-9 * span_; d < 0.1 * span_; d *= 2) {
      p1 = p0 + dir * d;
      { search::Task sub = mval(p1, f1, fine); co_await Call{s, sub}; }
      if (!fine) co_return;
      if (f1 < 0) {
        bracketed = true;
        break;
      }
    }
    if (!bracketed) co_return;
    double p;
    { search::Task sub = illinois(s, mval, p0, f0, p1, f1, 1e-10 * span_, p); co_await Call{s, sub}; }
    double v;
    fine = false;
    if (!std::isnan(p)) { search::Task sub = mval(p, v, fine); co_await Call{s, sub}; }
    if (!fine) co_return;
    double mu;
    { search::Task sub = t_.multiplier(s, at, p, mu); co_await Call{s, sub}; }
    e = {BoundaryKind::fold, p, at, mu, !max_fold};
    ok = p >= lo_ && p <= hi_ && std::abs(e.multiplier - 1.0) < 1e-3;  // a fold inside the range
  }

  /// Graze after the last node n of a branch traced along dir: the zero of g at touchdown height.
  Task graze(Scheduler& s, const Node& n, double dir, Event& e, bool& ok) {
    ok = false;
    const double gap = 1e-12 * m_.l0();
    const auto G = [&](double p, double& v, bool& okv) { return m_.g(s, m_.y_touchdown(p) + gap, p, v, okv); };
    const double step = n.tp * dir >= 0 ? 1.0 : -1.0;
    double f0, f1 = 0, p1 = n.p;
    bool fine;
    { search::Task sub = G(n.p, f0, fine); co_await Call{s, sub}; }
    if (!fine) co_return;
    bool bracketed = false;
    for (double d = 1e-8 * span_; d < 0.05 * span_; d *= 2) {
      p1 = n.p + step * d;
      if (p1 < lo_ || p1 > hi_) co_return;
      { search::Task sub = G(p1, f1, fine); co_await Call{s, sub}; }
      if (!fine) co_return;
      if ((f1 < 0) != (f0 < 0)) {
        bracketed = true;
        break;
      }
    }
    if (!bracketed) co_return;
    double p;
    { search::Task sub = illinois(s, G, n.p, f0, p1, f1, 1e-10 * span_, p); co_await Call{s, sub}; }
    if (std::isnan(p)) co_return;
    e = {BoundaryKind::graze, p, m_.y_touchdown(p) + gap, kNaN, step < 0};
    ok = true;
  }

  /// Trace from node s along dir (+1: along its tangent, -1: against it) to an end: the pieces
  /// in the order met, the events between nodes still to locate (locate_events).
  Task trace(Scheduler& s, const Node& start, double dir, std::vector<Piece>& pieces) {
    const auto item = [&](const Item& it) { pieces.push_back({{it}, false, {}, {}}); };
    const auto segment = [&](const Node& a, const Node& b) { pieces.push_back({{}, true, a, b}); };
    Node n = start;
    n.ty *= dir, n.tp *= dir;  // every node's tangent points along the way
    double ds = 0.005;
    const double d = 1.0;
    const double ds_max = 0.1;
    for (int k = 0; k < 3000; ++k) {
      Node x;
      int it = 0;
      bool ok;
      { search::Task sub = t_.step(s, n, ds, d, x, it, ok); co_await Call{s, sub}; }
      // The multiplier may change by at most 0.2 (relative beyond |lambda| = 1) per step, so
      // that no pair of crossings of -1 or +1 hides between two points.
      const double dl = std::abs(x.lambda() - n.lambda());
      if (ok && dl > 0.2 * std::max(1.0, std::min(std::abs(x.lambda()), std::abs(n.lambda()))) && ds > 1e-6) {
        ds *= 0.5;
        continue;
      }
      if (!ok) {
        ds *= 0.5;
        if (ds > 1e-9) continue;
        // The branch ends inside the range: at touchdown height (graze), or otherwise.
        Event e{BoundaryKind::end, n.p, n.y, n.lambda(), false};
        Event g;
        bool grazed = false;
        if (n.y - m_.y_touchdown(n.p) < 1e-3 * m_.l0()) {
          search::Task sub = graze(s, n, d, g, grazed);
          co_await Call{s, sub};
        }
        if (grazed) e = g;
        else e.stable_above = n.tp * d < 0;
        item({true, {}, e});
        co_return;
      }
      if (x.p > hi_ || x.p < lo_) {  // the end of the range: the fixed point at it
        const double pe = x.p > hi_ ? hi_ : lo_, w = (pe - n.p) / (x.p - n.p);
        Node z;
        z.p = pe;
        bool found;
        {
          search::Task sub = t_.root_at(s, pe, n.y + w * (x.y - n.y), n.gy + w * (x.gy - n.gy), z.y, found);
          co_await Call{s, sub};
        }
        if (found) { search::Task sub = t_.derivatives(s, z, found); co_await Call{s, sub}; }
        if (found) {
          if (z.ty * n.ty + z.tp * n.tp < 0) z.ty = -z.ty, z.tp = -z.tp;
          segment(n, z);
          item({false, z, {}});
        }
        item({true, {}, {BoundaryKind::range, pe, z.y, z.lambda(), false}});
        co_return;
      }
      segment(n, x);
      item({false, x, {}});
      n = x;
      if (it <= 3) ds = std::min(ds * 1.5, ds_max);
    }
    item({true, {}, {BoundaryKind::end, n.p, n.y, n.lambda(), false}});
  }

  /// The events between two consecutive nodes, into the piece.
  /// A change of stability that neither locates as a flip nor as a fold is an `end` at b.
  Task events(Scheduler& s, Piece& piece) {
    const Node &a = piece.a, &b = piece.b;
    std::vector<Item>& items = piece.items;
    Event e;
    bool ok = false;
    if ((a.lambda() + 1 < 0) != (b.lambda() + 1 < 0)) {
      { search::Task sub = flip(s, a, b, e, ok); co_await Call{s, sub}; }
      if (ok) items.push_back({true, {}, e});
    }
    if ((a.tp < 0) != (b.tp < 0)) {
      { search::Task sub = fold(s, a, b, e, ok); co_await Call{s, sub}; }
      if (ok) items.push_back({true, {}, e});
    }
    const bool sa = std::abs(a.lambda()) < 1.0, sb = std::abs(b.lambda()) < 1.0;
    if (items.empty() && sa != sb) items.push_back({true, {}, {BoundaryKind::end, b.p, b.y, b.lambda(), false}});
  }

  /// Locate the events of every segment of the pieces, side by side.
  Task locate_events(Scheduler& s, std::vector<Piece>& pieces) {
    std::vector<Task> tasks;
    for (Piece& q : pieces)
      if (q.segment) tasks.push_back(events(s, q));
    co_await search::All{s, tasks};
  }

  Tracer& tracer() { return t_; }

 private:
  RowMap& m_;
  Tracer t_;
  double lo_, hi_, span_;
};

bool stable_node(const Node& n) { return std::abs(n.lambda()) < 1.0; }

/// Whether a seed (p, y) lies on a traced branch (between two of its points, by interpolation).
bool covered(const std::vector<BranchPoint>& b, double p, double y, double l0) {
  for (std::size_t i = 0; i + 1 < b.size(); ++i) {
    const BranchPoint &u = b[i], &v = b[i + 1];
    if (p < std::min(u.param, v.param) || p > std::max(u.param, v.param)) continue;
    const double w = v.param == u.param ? 0.5 : (p - u.param) / (v.param - u.param);
    const double yi = u.apex_height + w * (v.apex_height - u.apex_height);
    if (std::abs(yi - y) <= 1e-6 * l0 + 0.25 * std::abs(v.apex_height - u.apex_height)) return true;
  }
  return false;
}

/// The items of the pieces in order.
std::vector<Item> flatten(const std::vector<Piece>& pieces) {
  std::vector<Item> out;
  for (const Piece& q : pieces) out.insert(out.end(), q.items.begin(), q.items.end());
  return out;
}

}  // namespace

RowBoundaries solve_row(const Sweep& grid, std::size_t row, std::span<const FixedPointResult> seeds) {
  RowBoundaries out;
  run_task(grid, [&](Scheduler& s) { return solve_row_task(s, grid, row, seeds, out); });
  return out;
}

Task solve_row_task(Scheduler& s, const Sweep& grid, std::size_t row, std::span<const FixedPointResult> seeds,
                    RowBoundaries& out) {
  const Axis& axis = grid.axes.back();
  const std::size_t n = axis.values.size();
  const auto [lo, hi] = continuation_range(grid);
  out.row_values = row_values(grid, row);
  RowMap map(grid, row);
  RowSolver solver(map, lo, hi);
  std::vector<std::vector<Item>> branches;
  for (std::size_t j = 0; j < n; ++j)
    for (const FixedPoint& fp : seeds[j].points) {
      const double p = axis.values[j];
      bool seen = false;
      for (const auto& b : out.branches) seen = seen || covered(b, p, fp.apex_height, map.l0());
      if (seen) continue;
      Node sd;
      sd.y = fp.apex_height, sd.p = p;
      bool ok;
      { search::Task sub = solver.tracer().derivatives(s, sd, ok); co_await Call{s, sub}; }
      if (!ok) continue;
      // both directions side by side, then the events of all their segments side by side
      std::vector<Piece> back, fwd;
      { search::Task sub = trace_both_ways(s, solver, sd, back, fwd); co_await Call{s, sub}; }
      const std::vector<Item> bk = flatten(back);
      std::vector<Item> items;
      for (std::size_t k = bk.size(); k-- > 0;) {
        Item it = bk[k];
        if (it.is_event && (it.event.kind == BoundaryKind::end || it.event.kind == BoundaryKind::range))
          it.event.stable_above = !it.event.stable_above;
        items.push_back(it);
      }
      items.push_back({false, sd, {}});
      const std::vector<Item> fw = flatten(fwd);
      items.insert(items.end(), fw.begin(), fw.end());
      std::vector<BranchPoint> pts;
      for (const Item& it : items)
        if (!it.is_event) {
          const Node& q = it.node;
          pts.push_back({q.p, q.y, map.speed(q.y, q.p), q.lambda(), stable_node(q)});
        }
      out.branches.push_back(pts);
      branches.push_back(std::move(items));
    }
  // The stable runs of every branch, from event to event: their ends are the boundaries.
  for (const std::vector<Item>& items : branches) {
    std::vector<RunItem> run;
    for (const Item& it : items) {
      if (!it.is_event) {
        run.push_back({false, stable_node(it.node), {}});
        continue;
      }
      const Event& e = it.event;
      run.push_back({true, false, {e.p, e.kind, e.y, map.speed(e.y, e.p), e.multiplier, 0.0, false}});
    }
    add_stable_runs(run, hi - lo, map.l0(), out);
  }
  finish_row(out, map.strides, map.steps, seeds);
}

}  // namespace slipsweep
