// Stability boundaries of a row of the 2-D apex map P(y, vx) (c or tau nonzero): pseudo-
// arclength continuation of the fixed points of F(z, p) = P(z) - z in (z, p), z = (y, vx), with
// the two multipliers (eigenvalues of DP) monitored along every branch (boundaries_row.hpp).
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "slipsweep/engine.hpp"
#include "slipsweep/fixedpoints.hpp"
#include "boundaries_row.hpp"

namespace slipsweep {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
using Vec3 = std::array<double, 3>;
using search::Call;
using search::Evaluation;
using search::Round;
using search::Scheduler;
using search::Task;

/// P of one row in scaled coordinates u = (y / l0, vx / sqrt(g l0), (p - lo) / span).
class RowMap2D {
 public:
  RowMap2D(const Sweep& grid, std::size_t row, double lo, double hi) : sweep_(grid), row_(row), lo_(lo), span_(hi - lo) {
    sweep_.axes.back().values = {grid.axes.back().values.front()};
    o_ = grid.options;
    const ModelParams q = grid.cell_params(row * grid.axes.back().values.size());
    ly_ = q.l0, lv_ = std::sqrt(q.g * q.l0);
  }
  /// The row's cell at the last axis' value p.
  ModelParams params(double p) const {
    sweep_.axes.back().values[0] = p;
    return sweep_.cell_params(row_);
  }
  double p_of(double P) const { return lo_ + P * span_; }
  double P_of(double p) const { return (p - lo_) / span_; }
  double y_of(double Y) const { return Y * ly_; }
  double vx_of(double V) const { return V * lv_; }
  double Y_of(double y) const { return y / ly_; }
  double V_of(double vx) const { return vx / lv_; }
  /// Whether u has a start apex (vx > 0), and the stride from it.
  bool startable(const Vec3& u) const { return vx_of(u[1]) > 0; }
  Evaluation at(const Vec3& u) const {
    const ApexMap m(params(p_of(u[2])), o_);
    return {m.start(y_of(u[0]), vx_of(u[1])), {}};
  }
  /// F(u) = P(z) - z in scaled coordinates from the outcome of the stride from u; false when the
  /// stride is not feasible.
  bool F(const Vec3& u, const StrideOutcome& s, double& f0, double& f1) {
    ++strides, steps += s.steps;
    if (!s.feasible) return false;
    f0 = Y_of(s.next.height) - u[0], f1 = V_of(s.next.speed) - u[1];
    return true;
  }
  /// co_await: F(u) into f0, f1; ok false when u has no start apex or the stride is infeasible.
  Task F(Scheduler& s, Vec3 u, double& f0, double& f1, bool& ok) {
    ok = false;
    if (!startable(u)) co_return;
    const StrideOutcome o = co_await search::OneStride{s, at(u), false};
    ok = F(u, o, f0, f1);
  }
  double y_touchdown(double P) const { return touchdown_height(params(p_of(P))); }
  std::uint64_t strides = 0, steps = 0;

 private:
  mutable Sweep sweep_;
  std::size_t row_;
  RunOptions o_;
  double lo_, span_, ly_ = 1, lv_ = 1;
};

/// A point of a branch: its place, Jacobian [DF | F_p], tangent and multipliers.
struct Node {
  Vec3 u{};
  double J[2][3] = {};  // dF_i / du_j
  Vec3 t{};             // unit tangent, the null vector of J
  std::complex<double> mult[2];  // eigenvalues of DP = DF + I, the larger modulus first
  double radius() const { return std::abs(mult[0]); }
  bool stable() const { return radius() < 1.0; }
  // test functions: det(DP + I) (flip), det(DP - I) (fold), det DP - 1 on a complex pair (NS)
  double flip_test() const { return (J[0][0] + 2) * (J[1][1] + 2) - J[0][1] * J[1][0]; }
  double fold_test() const { return J[0][0] * J[1][1] - J[0][1] * J[1][0]; }
  double ns_test() const { return (J[0][0] + 1) * (J[1][1] + 1) - J[0][1] * J[1][0] - 1.0; }
  bool complex_pair() const { return mult[0].imag() != 0.0; }
  /// The multiplier that crosses at an event of kind k: nearest -1 (flip), +1 (fold), the pair's
  /// upper one (neimark_sacker), else the larger modulus.
  std::complex<double> critical(BoundaryKind k) const {
    const auto nearest = [&](double x) { return std::abs(mult[0] - x) <= std::abs(mult[1] - x) ? mult[0] : mult[1]; };
    if (k == BoundaryKind::flip) return nearest(-1.0);
    if (k == BoundaryKind::fold) return nearest(1.0);
    if (k == BoundaryKind::neimark_sacker) return {mult[0].real(), std::abs(mult[0].imag())};
    return mult[0];
  }
};

class Tracer2D {
 public:
  explicit Tracer2D(RowMap2D& m) : m_(m) {}

  /// Jacobian by central differences (step h, 1e-5 scaled; its six strides as one round),
  /// tangent and multipliers; ok false when a stride is infeasible.
  Task derivatives(Scheduler& s, Node& n, bool& ok) {
    ok = false;
    const double dy = 0.25 * (n.u[0] - m_.Y_of(m_.y_touchdown(n.u[2])));
    Vec3 pts[6];
    double hs[3];
    std::vector<Evaluation> ev;
    for (int j = 0; j < 3; ++j) {
      const double h = j == 0 ? std::min(kH, dy) : kH;
      if (!(h > 0)) co_return;
      hs[j] = h;
      pts[2 * j] = pts[2 * j + 1] = n.u;
      pts[2 * j][j] += h, pts[2 * j + 1][j] -= h;
      if (!m_.startable(pts[2 * j]) || !m_.startable(pts[2 * j + 1])) co_return;
      ev.push_back(m_.at(pts[2 * j])), ev.push_back(m_.at(pts[2 * j + 1]));
    }
    co_await Round{s, ev};
    double f[6][2];
    bool all = true;
    for (int i = 0; i < 6; ++i) all = m_.F(pts[i], ev[i].outcome, f[i][0], f[i][1]) && all;
    if (!all) co_return;
    for (int j = 0; j < 3; ++j)
      n.J[0][j] = (f[2 * j][0] - f[2 * j + 1][0]) / (2 * hs[j]), n.J[1][j] = (f[2 * j][1] - f[2 * j + 1][1]) / (2 * hs[j]);
    // tangent: the cross product of the two rows of J
    Vec3 t{n.J[0][1] * n.J[1][2] - n.J[0][2] * n.J[1][1], n.J[0][2] * n.J[1][0] - n.J[0][0] * n.J[1][2],
           n.J[0][0] * n.J[1][1] - n.J[0][1] * n.J[1][0]};
    const double norm = std::sqrt(t[0] * t[0] + t[1] * t[1] + t[2] * t[2]);
    if (!std::isfinite(norm) || !(norm > 0)) co_return;
    for (double& x : t) x /= norm;
    n.t = t;
    const double a = n.J[0][0] + 1, b = n.J[0][1], c = n.J[1][0], d = n.J[1][1] + 1;
    const double tr = a + d, det = a * d - b * c, disc = 0.25 * tr * tr - det;
    if (disc >= 0) {
      const double sq = std::sqrt(disc), big = 0.5 * tr + (tr >= 0 ? sq : -sq);
      n.mult[0] = {big, 0.0}, n.mult[1] = {big != 0.0 ? det / big : 0.0, 0.0};
    } else {
      n.mult[0] = {0.5 * tr, std::sqrt(-disc)}, n.mult[1] = {0.5 * tr, -std::sqrt(-disc)};
    }
    ok = true;
  }

  /// Newton on (F(u) = 0, w . (u - u0) = 0) from u0 with the chord Jacobian of n; then the
  /// derivatives there, the tangent oriented like `along`.
  Task correct(Scheduler& s, const Node& n, Vec3 u0, Vec3 w, Vec3 along, Node& out, bool& ok) {
    ok = false;
    const double A[3][3] = {{n.J[0][0], n.J[0][1], n.J[0][2]}, {n.J[1][0], n.J[1][1], n.J[1][2]}, {w[0], w[1], w[2]}};
    const double det = A[0][0] * (A[1][1] * A[2][2] - A[1][2] * A[2][1]) -
                       A[0][1] * (A[1][0] * A[2][2] - A[1][2] * A[2][0]) + A[0][2] * (A[1][0] * A[2][1] - A[1][1] * A[2][0]);
    if (!(std::abs(det) > 1e-14)) co_return;
    Vec3 u = u0;
    double last = kNaN;
    for (int it = 0; it < 12; ++it) {
      double f0, f1;
      bool fine;
      { search::Task sub = m_.F(s, u, f0, f1, fine); co_await Call{s, sub}; }
      if (!fine) co_return;
      const double r[3] = {-f0, -f1, -(w[0] * (u[0] - u0[0]) + w[1] * (u[1] - u0[1]) + w[2] * (u[2] - u0[2]))};
      Vec3 du{};
      for (int j = 0; j < 3; ++j) {  // Cramer's rule
        double M[3][3];
        for (int i = 0; i < 3; ++i)
          for (int k = 0; k < 3; ++k) M[i][k] = k == j ? r[i] : A[i][k];
        du[j] = (M[0][0] * (M[1][1] * M[2][2] - M[1][2] * M[2][1]) - M[0][1] * (M[1][0] * M[2][2] - M[1][2] * M[2][0]) +
                 M[0][2] * (M[1][0] * M[2][1] - M[1][1] * M[2][0])) / det;
      }
      for (int j = 0; j < 3; ++j) u[j] += du[j];
      // converged, or stalled at the map's round-off level (below 1e-10)
      const double size = std::max({std::abs(du[0]), std::abs(du[1]), std::abs(du[2])});
      const bool stalled = it >= 3 && size < 1e-10 && !(size < 0.5 * last);
      last = size;
      if (size < 1e-12 || stalled) {
        out.u = u;
        { search::Task sub = derivatives(s, out, fine); co_await Call{s, sub}; }
        if (!fine) co_return;
        if (dot(out.t, along) < 0) for (double& x : out.t) x = -x;
        ok = true;
        co_return;
      }
    }
  }

  /// One pseudo-arclength step of length ds from n along its tangent.
  Task step(Scheduler& s, const Node& n, double ds, Node& out, bool& ok, bool check_turn = true) {
    Vec3 u0;
    for (int j = 0; j < 3; ++j) u0[j] = n.u[j] + ds * n.t[j];
    { search::Task sub = correct(s, n, u0, n.t, n.t, out, ok); co_await Call{s, sub}; }
    ok = ok && (!check_turn || dot(out.t, n.t) > 0.99);  // turns under 8 degrees
  }

  /// The fixed point at P = Pe near the segment n -> x (n inside the range, x beyond Pe).
  Task at_param(Scheduler& s, const Node& n, const Node& x, double Pe, Node& out, bool& ok) {
    const double w = (Pe - n.u[2]) / (x.u[2] - n.u[2]);
    Vec3 u0;
    for (int j = 0; j < 3; ++j) u0[j] = n.u[j] + w * (x.u[j] - n.u[j]);
    u0[2] = Pe;
    { search::Task sub = correct(s, n, u0, {0, 0, 1}, n.t, out, ok); co_await Call{s, sub}; }
  }

  static double dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
  static constexpr double kH = 1e-5;

 private:
  RowMap2D& m_;
};

/// An item along a branch: a node or a located event (stable_above set once the run is known).
struct Item2 {
  bool is_event = false;
  Node node;
  BoundaryKind kind = BoundaryKind::end;
};

/// A piece of a traced branch in the order met: one item, or the events between consecutive
/// nodes a and b = step(a, ds) (located once the branch is traced, all side by side).
struct Piece2 {
  std::vector<Item2> items;
  bool segment = false;
  Node a, b;
  double ds = 0;
};

using TestFn = double (Node::*)() const;

class RowSolver2D {
 public:
  RowSolver2D(RowMap2D& m) : m_(m), t_(m) {}

  /// The test function at arclength sv from a (the node there into `at`).
  Task test_at(Scheduler& s, const Node& a, double sv, TestFn test, double& v, Node& at, bool& ok) {
    ok = false;
    if (sv == 0) {
      v = (a.*test)(), ok = true;
      co_return;
    }
    Node x;
    bool fine;
    { search::Task sub = t_.step(s, a, sv, x, fine, false); co_await Call{s, sub}; }
    if (!fine) co_return;
    v = (x.*test)(), at = x, ok = true;
  }

  /// Locate a zero of test(node) between a and b = step(a, ds): Illinois on the arclength.
  Task locate(Scheduler& s, const Node& a, const Node& b, double ds, TestFn test, Node& at, bool& ok) {
    const auto f = [&](double sv, double& v, bool& fine) { return test_at(s, a, sv, test, v, at, fine); };
    double sv;
    { search::Task sub = illinois(s, f, 0.0, (a.*test)(), ds, (b.*test)(), 1e-12, sv); co_await Call{s, sub}; }
    ok = false;
    double v;
    if (!std::isnan(sv)) { search::Task sub = f(sv, v, ok); co_await Call{s, sub}; }
  }

  /// The events between consecutive nodes a and b (= step(a, ds)), in the order met, into the piece.
  Task events(Scheduler& s, Piece2& piece) {
    const Node &a = piece.a, &b = piece.b;
    const double ds = piece.ds;
    std::vector<Item2> found;
    Node at;
    bool ok;
    const auto add = [&](BoundaryKind k) { found.push_back({true, at, k}); };
    if ((a.flip_test() < 0) != (b.flip_test() < 0)) {
      { search::Task sub = locate(s, a, b, ds, &Node::flip_test, at, ok); co_await Call{s, sub}; }
      if (ok) add(BoundaryKind::flip);
    }
    if ((a.fold_test() < 0) != (b.fold_test() < 0)) {
      { search::Task sub = locate(s, a, b, ds, &Node::fold_test, at, ok); co_await Call{s, sub}; }
      if (ok) add(BoundaryKind::fold);
    }
    if ((a.complex_pair() || b.complex_pair()) && (a.ns_test() < 0) != (b.ns_test() < 0)) {
      { search::Task sub = locate(s, a, b, ds, &Node::ns_test, at, ok); co_await Call{s, sub}; }
      if (ok && at.complex_pair()) add(BoundaryKind::neimark_sacker);
    }
    if (found.empty() && a.stable() != b.stable()) found.push_back({true, b, BoundaryKind::end});
    const auto arc = [&](const Item2& i) { return Tracer2D::dot(i.node.u, a.t); };
    std::sort(found.begin(), found.end(), [&](const Item2& x, const Item2& y) { return arc(x) < arc(y); });
    piece.items = std::move(found);
  }

  /// Locate the events of every segment of the pieces, side by side.
  Task locate_events(Scheduler& s, std::vector<Piece2>& pieces) {
    std::vector<Task> tasks;
    for (Piece2& q : pieces)
      if (q.segment) tasks.push_back(events(s, q));
    co_await search::All{s, tasks};
  }

  /// Trace from n along dir to an end of the range or of the feasible set: the pieces in the
  /// order met, the events between nodes still to locate (locate_events).
  Task trace(Scheduler& s, Node n, double dir, std::vector<Piece2>& pieces) {
    const auto item = [&](const Item2& it) { pieces.push_back({{it}, false, {}, {}, 0}); };
    for (double& x : n.t) x *= dir;
    double ds = 0.005;
    for (int k = 0; k < 3000; ++k) {
      Node x;
      bool ok;
      { search::Task sub = t_.step(s, n, ds, x, ok); co_await Call{s, sub}; }
      if (ok && std::abs(x.radius() - n.radius()) > 0.2 * std::max(1.0, std::min(x.radius(), n.radius())) && ds > 1e-6) {
        ds *= 0.5;
        continue;
      }
      if (!ok) {
        ds *= 0.5;
        if (ds > 1e-9) continue;
        // the branch ends inside the range: at touchdown height (graze), or otherwise
        const bool near_td = m_.y_of(n.u[0]) - m_.y_touchdown(n.u[2]) < 1e-3 * m_.y_of(1.0);
        Item2 e{true, n, near_td ? BoundaryKind::graze : BoundaryKind::end};
        if (near_td) e.node.mult[0] = e.node.mult[1] = {kNaN, 0.0};
        item(e);
        co_return;
      }
      if (x.u[2] > 1 || x.u[2] < 0) {  // the end of the range: the fixed point at it
        Node z;
        const double Pe = x.u[2] > 1 ? 1.0 : 0.0;
        { search::Task sub = t_.at_param(s, n, x, Pe, z, ok); co_await Call{s, sub}; }
        if (ok) {
          pieces.push_back({{}, true, n, z, Tracer2D::dot(Vec3{z.u[0] - n.u[0], z.u[1] - n.u[1], z.u[2] - n.u[2]}, n.t)});
          item({false, z, {}});
        } else {
          z = n, z.u[2] = Pe;
        }
        item({true, z, BoundaryKind::range});
        co_return;
      }
      pieces.push_back({{}, true, n, x, ds});
      item({false, x, {}});
      n = x;
      ds = std::min(ds * 1.5, 0.1);
    }
    item({true, n, BoundaryKind::end});
  }

  Tracer2D& tracer() { return t_; }

 private:
  RowMap2D& m_;
  Tracer2D t_;
};

/// Whether a seed lies on a traced branch (between two of its points, by interpolation).
bool covered(const std::vector<BranchPoint>& b, double p, double y, double vx, double ly, double lv) {
  for (std::size_t i = 0; i + 1 < b.size(); ++i) {
    const BranchPoint &q = b[i], &r = b[i + 1];
    if (p < std::min(q.param, r.param) || p > std::max(q.param, r.param)) continue;
    const double w = r.param == q.param ? 0.5 : (p - q.param) / (r.param - q.param);
    const double yi = q.apex_height + w * (r.apex_height - q.apex_height);
    const double vi = q.apex_speed + w * (r.apex_speed - q.apex_speed);
    if (std::abs(yi - y) <= 1e-6 * ly + 0.25 * std::abs(r.apex_height - q.apex_height) &&
        std::abs(vi - vx) <= 1e-6 * lv + 0.25 * std::abs(r.apex_speed - q.apex_speed))
      return true;
  }
  return false;
}

}  // namespace

RowBoundaries solve_row_2d(const Sweep& grid, std::size_t row, std::span<const FixedPointResult> seeds) {
  RowBoundaries out;
  run_task(grid, [&](Scheduler& s) { return solve_row_2d_task(s, grid, row, seeds, out); });
  return out;
}

Task solve_row_2d_task(Scheduler& s, const Sweep& grid, std::size_t row, std::span<const FixedPointResult> seeds,
                       RowBoundaries& out) {
  const Axis& axis = grid.axes.back();
  const std::size_t n = axis.values.size();
  const auto [lo, hi] = continuation_range(grid);
  out.row_values = row_values(grid, row);
  RowMap2D map(grid, row, lo, hi);
  RowSolver2D solver(map);
  const double ly = map.y_of(1.0), lv = map.vx_of(1.0);
  const auto point = [&](const Node& q) {
    return BranchPoint{map.p_of(q.u[2]), map.y_of(q.u[0]), map.vx_of(q.u[1]), q.mult[0].real(), q.stable(), q.mult[0].imag()};
  };
  std::vector<std::vector<Item2>> branches;
  for (std::size_t j = 0; j < n; ++j)
    for (const FixedPoint& fp : seeds[j].points) {
      const double p = axis.values[j];
      bool seen = false;
      for (const auto& b : out.branches) seen = seen || covered(b, p, fp.apex_height, fp.apex_speed, ly, lv);
      if (seen) continue;
      Node sd;
      sd.u = {map.Y_of(fp.apex_height), map.V_of(fp.apex_speed), map.P_of(p)};
      bool ok;
      { search::Task sub = solver.tracer().derivatives(s, sd, ok); co_await Call{s, sub}; }
      if (!ok) continue;
      // both directions side by side, then the events of all their segments side by side
      std::vector<Piece2> back, fwd;
      { search::Task sub = trace_both_ways(s, solver, sd, back, fwd); co_await Call{s, sub}; }
      std::vector<Item2> items;
      for (const Piece2& q : back) items.insert(items.end(), q.items.begin(), q.items.end());
      std::reverse(items.begin(), items.end());
      items.push_back({false, sd, {}});
      for (const Piece2& q : fwd) items.insert(items.end(), q.items.begin(), q.items.end());
      std::vector<BranchPoint> pts;
      for (const Item2& it : items) {
        if (!it.is_event) pts.push_back(point(it.node));
        else if (it.kind == BoundaryKind::flip || it.kind == BoundaryKind::fold || it.kind == BoundaryKind::neimark_sacker)
          out.bifurcations.push_back({point(it.node).param, it.kind, map.y_of(it.node.u[0]), map.vx_of(it.node.u[1]),
                                      it.node.critical(it.kind).real(), it.node.critical(it.kind).imag(), false});
      }
      out.branches.push_back(pts);
      branches.push_back(std::move(items));
    }
  // The stable runs of every branch, from event to event: their ends are the boundaries.
  for (const std::vector<Item2>& items : branches) {
    std::vector<RunItem> run;
    for (const Item2& it : items) {
      if (!it.is_event) {
        run.push_back({false, it.node.stable(), {}});
        continue;
      }
      const BranchPoint q = point(it.node);
      const bool graze = it.kind == BoundaryKind::graze;
      const std::complex<double> mu = graze ? std::complex<double>(kNaN, kNaN) : it.node.critical(it.kind);
      run.push_back({true, false, {q.param, it.kind, q.apex_height, q.apex_speed, mu.real(), mu.imag(), false}});
    }
    add_stable_runs(run, hi - lo, ly, out);
  }
  finish_row(out, map.strides, map.steps, seeds);
}

}  // namespace slipsweep
