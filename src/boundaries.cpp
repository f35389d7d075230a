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

void add_stable_runs(const std::vector<RunItem>& items, double span, double l0, RowBoundaries& out) {
  const RunItem* before = nullptr;  // the last event met
  const RunItem* start = nullptr;   // the event before the run
  bool in_run = false;
  for (const RunItem& it : items) {
    if (it.is_event) {
      if (in_run && start) {
        const Boundary &a = start->event, &b = it.event;
        const bool a_low = a.value <= b.value;
        const Boundary &lo = a_low ? a : b, &hi = a_low ? b : a;
        out.stable.push_back({lo.value, hi.value, lo.kind, hi.kind});
        for (const Boundary* e : {&lo, &hi}) {
          if (e->kind == BoundaryKind::range) continue;
          Boundary bd = *e;
          bd.stable_above = e == &lo;
          const bool dup = std::any_of(out.boundaries.begin(), out.boundaries.end(), [&](const Boundary& q) {
            return q.kind == bd.kind && std::abs(q.value - bd.value) < 1e-7 * span &&
                   std::abs(q.apex_height - bd.apex_height) < 1e-6 * l0;
          });
          if (!dup) out.boundaries.push_back(bd);
        }
      }
      in_run = false, before = &it;
      continue;
    }
    if (it.stable && !in_run) in_run = true, start = before;
    else if (!it.stable && in_run) in_run = false;  // lost without a located event
  }
}

void finish_row(RowBoundaries& out) {
  const auto by_value = [](const Boundary& a, const Boundary& b) { return a.value < b.value; };
  std::sort(out.boundaries.begin(), out.boundaries.end(), by_value);
  std::sort(out.bifurcations.begin(), out.bifurcations.end(), by_value);
  std::sort(out.stable.begin(), out.stable.end(), [](const StableInterval& a, const StableInterval& b) { return a.lo < b.lo; });
  std::vector<StableInterval> merged;
  for (const StableInterval& iv : out.stable) {
    if (!merged.empty() && iv.lo <= merged.back().hi) {
      if (iv.hi > merged.back().hi) merged.back().hi = iv.hi, merged.back().hi_kind = iv.hi_kind;
    } else {
      merged.push_back(iv);
    }
  }
  out.stable = merged;
}

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// The map P_E of one row as a function of (y, p): p is the last axis' value in its units.
class RowMap {
 public:
  RowMap(const Sweep& grid, std::size_t row) : sweep_(grid), row_(row) {
    sweep_.axes.back().values = {grid.axes.back().values.front()};
    o_ = grid.options;
    l0_ = grid.cell_params(row * grid.axes.back().values.size()).l0;
  }
  /// The row's cell at the last axis' value p (the row sweep's one value, set per call).
  ModelParams params(double p) const {
    sweep_.axes.back().values[0] = p;
    return sweep_.cell_params(row_);
  }
  /// g(y, p) = P_E(y) - y; false when the stride is not feasible.
  bool g(double y, double p, double& out) {
    const ApexMap m(params(p), o_);
    Apex next;
    ++strides;
    if (!m.stride_at_energy(y, next, steps)) return false;
    out = next.height - y;
    return true;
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
  RunOptions o_;
  double l0_ = 1;
};

/// A point of the branch in scaled coordinates with its tangent and derivatives.
struct Node {
  double y = 0, p = 0;     // [m], axis units
  double gy = 0, gp = 0;   // dg/dy, dg/dp
  double ty = 0, tp = 0;   // unit tangent in scaled coordinates (y / ys, p / span)
  double lambda() const { return gy + 1.0; }
};

/// Continuation of the branches of one row.
class Tracer {
 public:
  Tracer(RowMap& map, double lo, double hi) : m_(map), lo_(lo), hi_(hi), span_(hi - lo) {
    ys_ = 0.1 * map.l0();
    hy_ = 1e-6 * map.l0();
    hp_ = 1e-7 * span_;
  }

  /// Derivatives of g at (y, p) by central differences; false when a stride is infeasible.
  bool derivatives(Node& n) {
    const double hy = std::min(hy_, 0.25 * (n.y - m_.y_touchdown(n.p)));
    double a, b, c, d;
    if (!(hy > 0) || !m_.g(n.y + hy, n.p, a) || !m_.g(n.y - hy, n.p, b)) return false;
    if (!m_.g(n.y, n.p + hp_, c) || !m_.g(n.y, n.p - hp_, d)) return false;
    n.gy = (a - b) / (2 * hy);
    n.gp = (c - d) / (2 * hp_);
    // tangent: null vector of (gy ys, gp span) in scaled coordinates
    const double Fy = n.gy * ys_, Fp = n.gp * span_;
    const double norm = std::hypot(Fy, Fp);
    n.ty = -Fp / norm, n.tp = Fy / norm;
    return std::isfinite(norm) && norm > 0;
  }

  /// The multiplier P_E'(y) at a fixed point: central differences at h and h/2, Richardson-
  /// extrapolated, in s = sqrt(y - l0 cos gamma_td) (the touchdown speed is linear in s, so
  /// P_E is smooth in s while its slope in y grows like 1/s near touchdown height), then
  /// P_E'(y) = dP/ds / (2 s).
  double multiplier(double y, double p) {
    const double y_td = m_.y_touchdown(p), s0 = std::sqrt(y - y_td);
    const auto at = [&](double s, double& v) { return m_.g(y_td + s * s, p, v) && (v += y_td + s * s - y, true); };
    for (double h = std::min(1e-4 * std::sqrt(m_.l0()), 0.25 * s0); h > 1e-9; h *= 0.1) {
      double a, b, c, d;
      if (at(s0 + h, a) && at(s0 - h, b) && at(s0 + 0.5 * h, c) && at(s0 - 0.5 * h, d)) {
        // a..d are P_E - y(s0): differences of P_E
        const double d1 = (a - b) / (2 * h), d2 = (c - d) / h;
        return (4.0 * d2 - d1) / 3.0 / (2.0 * s0);
      }
    }
    return kNaN;
  }

  /// Newton in y at fixed p from y0 (slope gy0): the fixed point, or false.
  bool root_at(double p, double y0, double gy0, double& y) {
    y = y0;
    double gy = gy0;
    for (int it = 0; it < 30; ++it) {
      double g;
      if (!m_.g(y, p, g)) return false;
      if (!(std::abs(gy) > 1e-12)) return false;
      const double step = -g / gy;
      y += step;
      if (std::abs(step) < 1e-13 * m_.l0()) return true;
      if (it % 4 == 3) {  // refresh the slope now and then
        double a, b;
        const double h = std::min(hy_, 0.25 * (y - m_.y_touchdown(p)));
        if (!(h > 0) || !m_.g(y + h, p, a) || !m_.g(y - h, p, b)) return false;
        gy = (a - b) / (2 * h);
      }
    }
    return false;
  }

  /// One pseudo-arclength step of length ds from n along dir (+1/-1 times n's tangent).
  bool step(const Node& n, double ds, double dir, Node& out, int& iterations) {
    const double ty = dir * n.ty, tp = dir * n.tp;
    double Y = n.y / ys_ + ds * ty, P = (n.p - lo_) / span_ + ds * tp;
    const double Yp = Y, Pp = P;
    // chord Newton on (F = g / ys, t . (u - u_pred)) with the Jacobian of n
    const double a = n.gy, b = n.gp * span_ / ys_, c = ty, d = tp;
    const double det = a * d - b * c;
    if (!(std::abs(det) > 1e-14)) return false;
    for (iterations = 1; iterations <= 10; ++iterations) {
      double g;
      if (!m_.g(Y * ys_, lo_ + P * span_, g)) return false;
      const double F = g / ys_, T = ty * (Y - Yp) + tp * (P - Pp);
      const double dY = -(d * F - b * T) / det, dP = -(-c * F + a * T) / det;
      Y += dY, P += dP;
      if (std::abs(dY) < 1e-11 && std::abs(dP) < 1e-11) {
        out.y = Y * ys_, out.p = lo_ + P * span_;
        if (!derivatives(out)) return false;
        if (out.ty * ty + out.tp * tp < 0) out.ty = -out.ty, out.tp = -out.tp;  // keep the direction
        return out.ty * ty + out.tp * tp > 0.99;  // reject turns sharper than 8 degrees
      }
    }
    return false;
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

/// The boundaries of one row: the branches through every seed, their events and stable runs.
class RowSolver {
 public:
  RowSolver(RowMap& m, double lo, double hi) : m_(m), t_(m, lo, hi), lo_(lo), hi_(hi), span_(hi - lo) {}

  /// Flip between a and b (lambda + 1 changes sign): the zero of lambda(y*(p), p) + 1.
  bool flip(const Node& a, const Node& b, Event& e) {
    double y_last = a.y, lam_last = kNaN;
    const auto phi = [&](double p, double& v) {
      const double w = (p - a.p) / (b.p - a.p);
      double y;
      if (!t_.root_at(p, a.y + w * (b.y - a.y), a.gy + w * (b.gy - a.gy), y)) return false;
      const double lam = t_.multiplier(y, p);
      if (std::isnan(lam)) return false;
      v = lam + 1.0, y_last = y, lam_last = lam;
      return true;
    };
    double fa, fb;
    if (!phi(a.p, fa) || !phi(b.p, fb) || (fa < 0) == (fb < 0)) return false;
    const double p = illinois(phi, a.p, fa, b.p, fb, 1e-10 * span_);
    double v;
    if (std::isnan(p) || !phi(p, v)) return false;
    e = {BoundaryKind::flip, p, y_last, lam_last, (b.p > a.p) == (fb > 0)};
    return true;
  }

  /// The extremum of sigma g(., p) over [ya, yb] by golden section: its value and place.
  bool extremum(double p, double sigma, double ya, double yb, double& value, double& at) {
    constexpr double r = 0.6180339887498949;
    double x1 = yb - r * (yb - ya), x2 = ya + r * (yb - ya), f1, f2;
    if (!m_.g(x1, p, f1) || !m_.g(x2, p, f2)) return false;
    f1 *= sigma, f2 *= sigma;
    while (yb - ya > 1e-8 * m_.l0()) {  // the extremum's value is off by g_yy (1e-8 l0)^2 at most
      if (f1 > f2) {
        yb = x2, x2 = x1, f2 = f1, x1 = yb - r * (yb - ya);
        if (!m_.g(x1, p, f1)) return false;
        f1 *= sigma;
      } else {
        ya = x1, x1 = x2, f1 = f2, x2 = ya + r * (yb - ya);
        if (!m_.g(x2, p, f2)) return false;
        f2 *= sigma;
      }
    }
    value = std::max(f1, f2), at = f1 > f2 ? x1 : x2;
    return true;
  }

  /// Fold between a and b (the branch turns in p): the zero of the extremum of g between the
  /// two fixed points that meet there.
  bool fold(const Node& a, const Node& b, Event& e) {
    const bool max_fold = a.tp > 0;  // a comes first on the way: p rises to the fold
    const double p0 = max_fold ? std::max(a.p, b.p) : std::min(a.p, b.p), dir = max_fold ? 1.0 : -1.0;
    const double w = std::abs(a.y - b.y) + 1e-6 * m_.l0();
    const double ya = std::min(a.y, b.y) - w, yb = std::max(a.y, b.y) + w;
    double g_edge;
    if (!m_.g(ya, p0, g_edge)) return false;
    const double sigma = g_edge < 0 ? 1.0 : -1.0;  // the sign of g between the two roots
    double at = 0;
    const auto mval = [&](double p, double& v) { return extremum(p, sigma, ya, yb, v, at); };
    double f0, f1 = 0, p1 = p0;
    if (!mval(p0, f0) || !(f0 > 0)) return false;
    bool bracketed = false;
    for (double d = std::abs(a.p - b.p) + 1e-9 * span_; d < 0.1 * span_; d *= 2) {
      p1 = p0 + dir * d;
      if (!mval(p1, f1)) return false;
      if (f1 < 0) {
        bracketed = true;
        break;
      }
    }
    if (!bracketed) return false;
    const double p = illinois(mval, p0, f0, p1, f1, 1e-10 * span_);
    double v;
    if (std::isnan(p) || !mval(p, v)) return false;
    e = {BoundaryKind::fold, p, at, t_.multiplier(at, p), !max_fold};
    return p >= lo_ && p <= hi_ && std::abs(e.multiplier - 1.0) < 1e-3;  // a fold inside the range
  }

  /// Graze after the last node n of a branch traced along dir: the zero of g at touchdown height.
  bool graze(const Node& n, double dir, Event& e) {
    const double gap = 1e-12 * m_.l0();
    const auto G = [&](double p, double& v) { return m_.g(m_.y_touchdown(p) + gap, p, v); };
    const double step = n.tp * dir >= 0 ? 1.0 : -1.0;
    double f0, f1 = 0, p1 = n.p;
    if (!G(n.p, f0)) return false;
    bool bracketed = false;
    for (double d = 1e-8 * span_; d < 0.05 * span_; d *= 2) {
      p1 = n.p + step * d;
      if (p1 < lo_ || p1 > hi_) return false;
      if (!G(p1, f1)) return false;
      if ((f1 < 0) != (f0 < 0)) {
        bracketed = true;
        break;
      }
    }
    if (!bracketed) return false;
    const double p = illinois(G, n.p, f0, p1, f1, 1e-10 * span_);
    if (std::isnan(p)) return false;
    e = {BoundaryKind::graze, p, m_.y_touchdown(p) + gap, kNaN, step < 0};
    return true;
  }

  /// Trace from node s along dir (+1: along its tangent, -1: against it) to an end; items in
  /// the order met.
  std::vector<Item> trace(const Node& s, double dir) {
    std::vector<Item> items;
    Node n = s;
    n.ty *= dir, n.tp *= dir;  // every node's tangent points along the way
    double ds = 0.005;
    const double d = 1.0;
    const double ds_max = 0.1;
    for (int k = 0; k < 3000; ++k) {
      Node x;
      int it = 0;
      bool ok = t_.step(n, ds, d, x, it);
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
        if (n.y - m_.y_touchdown(n.p) < 1e-3 * m_.l0() && graze(n, d, g)) e = g;
        else e.stable_above = n.tp * d < 0;
        items.push_back({true, {}, e});
        return items;
      }
      if (x.p > hi_ || x.p < lo_) {  // the end of the range: the fixed point at it
        const double pe = x.p > hi_ ? hi_ : lo_, w = (pe - n.p) / (x.p - n.p);
        Node z;
        z.p = pe;
        if (t_.root_at(pe, n.y + w * (x.y - n.y), n.gy + w * (x.gy - n.gy), z.y) && t_.derivatives(z)) {
          if (z.ty * n.ty + z.tp * n.tp < 0) z.ty = -z.ty, z.tp = -z.tp;
          events(n, z, items);
          items.push_back({false, z, {}});
        }
        items.push_back({true, {}, {BoundaryKind::range, pe, z.y, z.lambda(), false}});
        return items;
      }
      events(n, x, items);
      items.push_back({false, x, {}});
      n = x;
      if (it <= 3) ds = std::min(ds * 1.5, ds_max);
    }
    items.push_back({true, {}, {BoundaryKind::end, n.p, n.y, n.lambda(), false}});
    return items;
  }

  /// The events between two consecutive nodes.
  /// A change of stability that neither locates as a flip nor as a fold is an `end` at b.
  void events(const Node& a, const Node& b, std::vector<Item>& items) {
    Event e;
    const std::size_t before = items.size();
    if ((a.lambda() + 1 < 0) != (b.lambda() + 1 < 0) && flip(a, b, e)) items.push_back({true, {}, e});
    if ((a.tp < 0) != (b.tp < 0) && fold(a, b, e)) items.push_back({true, {}, e});
    const bool sa = std::abs(a.lambda()) < 1.0, sb = std::abs(b.lambda()) < 1.0;
    if (items.size() == before && sa != sb) items.push_back({true, {}, {BoundaryKind::end, b.p, b.y, b.lambda(), false}});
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

}  // namespace

RowBoundaries solve_row(const Sweep& grid, std::size_t row, std::span<const FixedPointResult> seeds) {
  const Axis& axis = grid.axes.back();
  const std::size_t n = axis.values.size();
  const double lo = std::min(axis.values.front(), axis.values.back()), hi = std::max(axis.values.front(), axis.values.back());
  RowBoundaries out;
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
      Node s;
      s.y = fp.apex_height, s.p = p;
      if (!solver.tracer().derivatives(s)) continue;
      std::vector<Item> back = solver.trace(s, -1.0), fwd = solver.trace(s, +1.0);
      std::vector<Item> items;
      for (std::size_t k = back.size(); k-- > 0;) {
        Item it = back[k];
        if (it.is_event && (it.event.kind == BoundaryKind::end || it.event.kind == BoundaryKind::range))
          it.event.stable_above = !it.event.stable_above;
        items.push_back(it);
      }
      items.push_back({false, s, {}});
      items.insert(items.end(), fwd.begin(), fwd.end());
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
  finish_row(out);
  out.strides = map.strides;
  out.steps = map.steps;
  for (const FixedPointResult& s : seeds) out.steps += s.steps;
  return out;
}

}  // namespace slipsweep
