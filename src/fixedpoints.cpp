// Fixed points of the apex return map (fixedpoints.hpp): 1-D bracketing for conservative
// cells, 2-D Newton for the others, both on ApexMap::stride.
#include "slipsweep/fixedpoints.hpp"
#include "slipsweep/atlas.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string>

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
  y_td_ = p.l0 * std::cos(p.gamma_td);
  max_apex_ = o.classify.max_apex_height * p.l0;
  y_hi_ = std::min(p.energy / (p.m * p.g), max_apex_);
}

bool ApexMap::stride_from(const ModelParams& q, Apex& next, std::uint64_t& steps) const {
  RunTracker run;  // its start checks and touchdown state; the classification is not used
  if (!run.start(q, o_)) return false;
  StanceState<double> end{};
  const StanceEndKind kind = integrate_stance(run.coeffs(), run.touchdown(), run.loaded_at_touchdown(), o_.integrator,
                                              run.timeout_steps(), steps, end,
                                              [](double, const StanceState<double>&) {});
  if (kind != StanceEndKind::liftoff) return false;
  next = apex_after_liftoff(end, q.g);
  // The next apex must be a valid start (the fall and unbounded checks of the classifier).
  return std::isfinite(next.height) && std::isfinite(next.speed) && next.height > y_td_ && next.speed > 0.0 &&
         next.height <= max_apex_;
}

bool ApexMap::stride(double y, double vx, Apex& next, std::uint64_t& steps) const {
  if (!(vx > 0.0)) return false;
  ModelParams q = p_;
  q.apex_height = y;
  q.energy = p_.m * (p_.g * y + 0.5 * vx * vx);
  return stride_from(q, next, steps);
}

bool ApexMap::stride_at_energy(double y, Apex& next, std::uint64_t& steps) const {
  ModelParams q = p_;
  q.apex_height = y;
  return stride_from(q, next, steps);
}

// ---- 1-D: conservative cells ------------------------------------------------------------------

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

namespace {

/// g(y) = P_E(y) - y, with feasibility.
struct Residual1D {
  const ApexMap& map;
  std::uint64_t& steps;
  bool operator()(double y, double& g) const {
    Apex next{};
    if (!map.stride_at_energy(y, next, steps)) return false;
    g = next.height - y;
    return true;
  }
};

/// Refine a root of g in [a, b] (g(a) g(b) < 0) to a bracket no wider than tol: regula falsi
/// with the Illinois modification, and a bisection whenever a step fails to halve the bracket.
/// Returns false when g is not feasible inside the bracket or does not go to zero (a jump).
bool refine_root(const Residual1D& g, double a, double ga, double b, double gb, double tol, double& root) {
  int side = 0;  // which end was kept last (-1 a, +1 b): Illinois halves its value on repeats
  double width = b - a;
  for (int it = 0; it < 200 && b - a > tol; ++it) {
    double m = (a * gb - b * ga) / (gb - ga);
    if (!(m > a && m < b) || (b - a) > 0.5 * width) m = 0.5 * (a + b);  // safeguard: bisect
    width = b - a;
    double gm = 0;
    if (!g(m, gm)) return false;
    if (gm == 0.0) {
      root = m;
      return true;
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
  root = 0.5 * (a + b);
  double gr = 0;
  if (!g(root, gr)) return false;
  // A jump of P_E (a change of the stance's event) brackets a sign change that is no root.
  return std::abs(gr) <= 1e-6 * g.map.params().l0;
}

void finish_point(FixedPoint& fp) {
  double r = 0;
  for (const auto& m : fp.multiplier)
    if (!std::isnan(m.real())) r = std::max(r, std::abs(m));
  fp.spectral_radius = std::isnan(fp.multiplier[0].real()) ? kNaN : r;
  fp.stable = fp.spectral_radius < 1.0;
}

FixedPointResult find_1d(const ApexMap& map, const FixedPointOptions& f) {
  FixedPointResult res;
  const double lo = map.y_touchdown(), hi = map.y_upper();
  if (!(hi > lo)) return res;
  const Residual1D g{map, res.steps};
  const std::vector<double> ys = sample_heights(lo, hi, f);
  std::vector<double> gs(ys.size());
  std::vector<char> ok(ys.size());
  for (std::size_t i = 0; i < ys.size(); ++i) ok[i] = g(ys[i], gs[i]);

  std::vector<double> roots;
  for (std::size_t i = 0; i < ys.size(); ++i) {
    if (!ok[i]) continue;
    if (gs[i] == 0.0) {
      roots.push_back(ys[i]);
      continue;
    }
    if (i + 1 < ys.size() && ok[i + 1] && gs[i + 1] != 0.0 && (gs[i] < 0) != (gs[i + 1] < 0)) {
      double r = 0;
      if (refine_root(g, ys[i], gs[i], ys[i + 1], gs[i + 1], f.root_tol, r)) roots.push_back(r);
    }
  }
  res.found = static_cast<std::uint32_t>(roots.size());
  // Multiplier: central differences at h and h/2, Richardson-extrapolated (error O(h^4));
  // h = 4e-5 of the interval keeps the RK4 noise of the map (~1e-13 relative) below 1e-8 in the
  // slope while the h^4 term stays far below it, even 10 mm above the lower end where P_E bends
  // fast (a plain central difference at this h is off by ~1e-6 there). h shrinks if a point
  // falls outside the feasible set.
  const double h0 = 4e-5 * (hi - lo);
  for (std::size_t i = 0; i < roots.size() && res.points.size() < f.max_fixed_points; ++i) {
    FixedPoint fp;
    fp.apex_height = roots[i];
    fp.apex_speed = std::sqrt(2.0 * (map.params().energy / map.params().m - map.params().g * roots[i]));
    fp.multiplier[0] = fp.multiplier[1] = {kNaN, 0.0};
    const auto diff = [&](double h, double& d) {
      Apex up{}, down{};
      if (!map.stride_at_energy(roots[i] + h, up, res.steps) || !map.stride_at_energy(roots[i] - h, down, res.steps))
        return false;
      d = (up.height - down.height) / (2.0 * h);
      return true;
    };
    for (double h = h0; h > h0 * 1e-3; h *= 0.1) {
      double d1 = 0, d2 = 0;
      if (diff(h, d1) && diff(0.5 * h, d2)) {
        fp.multiplier[0] = {(4.0 * d2 - d1) / 3.0, 0.0};
        break;
      }
    }
    finish_point(fp);
    res.points.push_back(fp);
  }
  return res;
}

// ---- 2-D: the others ---------------------------------------------------------------------------

/// The 2-D map in scaled variables s = (y/l0, vx/sqrt(g l0)).
struct Map2D {
  const ApexMap& map;
  std::uint64_t& steps;
  double ly, lv;  // scales: l0 [m], sqrt(g l0) [m/s]
  bool operator()(const std::array<double, 2>& s, std::array<double, 2>& out) const {
    Apex next{};
    if (!map.stride(s[0] * ly, s[1] * lv, next, steps)) return false;
    out = {next.height / ly, next.speed / lv};
    return true;
  }
};

using Vec2 = std::array<double, 2>;
using Mat2 = std::array<std::array<double, 2>, 2>;

/// Jacobian of P at s by differences with step h: central, or forward from P(s) = ps.
bool jacobian(const Map2D& P, const Vec2& s, const Vec2& ps, double h, bool central, Mat2& J) {
  for (int c = 0; c < 2; ++c) {
    Vec2 up = s, pu{}, pd{};
    up[c] += h;
    if (!P(up, pu)) return false;
    if (central) {
      Vec2 dn = s;
      dn[c] -= h;
      if (!P(dn, pd)) return false;
      for (int r = 0; r < 2; ++r) J[r][c] = (pu[r] - pd[r]) / (2 * h);
    } else {
      for (int r = 0; r < 2; ++r) J[r][c] = (pu[r] - ps[r]) / h;
    }
  }
  return true;
}

/// Newton on F(s) = P(s) - s from `s`, with step halving while P is infeasible or |F| grows.
bool newton(const Map2D& P, Vec2 s, double tol, std::uint32_t iterations, Vec2& root) {
  Vec2 ps{};
  if (!P(s, ps)) return false;
  Vec2 F{ps[0] - s[0], ps[1] - s[1]};
  for (std::uint32_t it = 0; it < iterations; ++it) {
    Mat2 J{};
    if (!jacobian(P, s, ps, 1e-7, false, J)) return false;
    const double a = J[0][0] - 1, b = J[0][1], c = J[1][0], d = J[1][1] - 1;  // DF = DP - I
    const double det = a * d - b * c;
    if (!(std::abs(det) > 1e-14)) return false;
    const Vec2 step{-(d * F[0] - b * F[1]) / det, -(-c * F[0] + a * F[1]) / det};
    const double norm_f = std::hypot(F[0], F[1]);
    double t = 1.0;
    bool moved = false;
    for (int k = 0; k < 12; ++k, t *= 0.5) {
      const Vec2 trial{s[0] + t * step[0], s[1] + t * step[1]};
      Vec2 pt{};
      if (!P(trial, pt)) continue;
      const Vec2 Ft{pt[0] - trial[0], pt[1] - trial[1]};
      if (std::hypot(Ft[0], Ft[1]) < norm_f || t * std::hypot(step[0], step[1]) <= tol) {
        s = trial, ps = pt, F = Ft;
        moved = true;
        break;
      }
    }
    if (!moved) return false;
    if (t * std::hypot(step[0], step[1]) <= tol) {
      root = s;
      return true;
    }
  }
  return false;
}

FixedPointResult find_2d(const ApexMap& map, const FixedPointOptions& f) {
  FixedPointResult res;
  res.two_dimensional = true;
  const ModelParams& p = map.params();
  const Map2D P{map, res.steps, p.l0, std::sqrt(p.g * p.l0)};
  const double tol = f.root_tol / p.l0;

  // Seeds: the start apex and the first apexes of the run from it, then the grid.
  std::vector<Vec2> seeds;
  const double v0 = start_speed(p);
  if (std::isfinite(v0) && v0 > 0) {
    Vec2 s{p.apex_height / P.ly, v0 / P.lv};
    seeds.push_back(s);
    for (int i = 0; i < 6; ++i) {
      Vec2 next{};
      if (!P(s, next)) break;
      seeds.push_back(next);
      s = next;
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

  std::vector<Vec2> roots;
  for (const Vec2& seed : seeds) {
    Vec2 r{};
    if (!newton(P, seed, tol, f.newton_iterations, r)) continue;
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
    Mat2 J{};
    // Central differences in the scaled variables (the multipliers do not depend on scaling);
    // the step shrinks when a fixed point lies so close to the feasible set's edge (e.g. a
    // touchdown just above l0 cos gamma_td) that a difference stride is infeasible.
    bool have_j = false;
    for (double h = 1e-5; h > 1e-8 && !have_j; h *= 0.1) have_j = jacobian(P, roots[i], roots[i], h, true, J);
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
    res.points.push_back(fp);
  }
  return res;
}

}  // namespace

FixedPointResult find_fixed_points(const ModelParams& p, const RunOptions& o, const FixedPointOptions& f) {
  const ApexMap map(p, o);
  return map.conservative() ? find_1d(map, f) : find_2d(map, f);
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
