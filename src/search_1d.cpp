// The 1-D fixed-point search of conservative cells (fixedpoints.hpp): P_E sampled over its
// domain and at the domain's ends, every sign change bracketed and refined, the ends of
// feasible windows found by bisection, near-tangencies refined; as a coroutine over strides.
#include <algorithm>
#include <cmath>

#include "fixedpoint_search.hpp"

namespace slipsweep::search {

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
  for (int it = 0; it < kMaxRegulaFalsiIterations && b - a > tol; ++it) {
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
  if (o.feasible && std::abs(o.next.height - root) <= kRootResidualTol * map.params().l0) br.found = true, br.root = root;
}

/// The multiplier P_E'(y*): central differences at h and h/2, Richardson-extrapolated (error
/// O(h^4)); h = 4e-5 of the interval keeps the RK4 noise of the map (~1e-13 relative) below 1e-8
/// in the slope while the h^4 term stays far below it, even 10 mm above the lower end where P_E
/// bends fast (a plain central difference at this h is off by ~1e-6 there). h shrinks tenfold
/// while one of the four strides is infeasible (a point outside the feasible set).
Task slope_1d(Scheduler& s, const ApexMap& map, FixedPoint& fp, std::uint64_t& steps) {
  const double h0 = kSlopeStep * (map.y_upper() - map.y_touchdown()), y = fp.apex_height;
  for (double h = std::min(h0, 0.25 * (y - map.y_touchdown())); h > h0 * kSlopeMinStepFraction; h *= 0.1) {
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

/// One evaluation of g(y) = P_E(y) - y.
struct Sample {
  double y, g;
  bool feasible;
};

/// The end of a feasible window between a feasible height `in` and an infeasible one `out`, by
/// bisection on feasibility to `width`; every height tried is added to `tried`.
Task window_end(Scheduler& s, const ApexMap& map, double in, double out, double width, std::vector<Sample>& tried,
                std::uint64_t& steps) {
  while (std::abs(out - in) > width) {
    const double m = 0.5 * (in + out);
    if (m == in || m == out) break;
    const StrideOutcome o = co_await stride_at(s, map, m);
    steps += o.steps;
    tried.push_back({m, o.next.height - m, o.feasible});
    (o.feasible ? in : out) = m;
  }
}

/// A local minimum of |g| between two samples without a sign change, refined.
struct Dip {
  Sample a, m, b;                  ///< |g(m)| < |g(a)|, |g(b)|, all of one sign
  bool crossed = false;            ///< a height with the other sign was found: at `cross`
  Sample cross{};
  bool undecided = false;          ///< |g| fell below the double-root tolerance without a sign change
};

/// Whether the dip of sign * g through a, m, b can reach zero: |g(m)| is no larger than a few
/// times the local change of g (a parabola through the three samples then may dip below zero).
bool may_cross(const Sample& a, const Sample& m, const Sample& b) {
  return std::abs(m.g) <= kDipReach * std::max(std::abs(a.g - m.g), std::abs(b.g - m.g));
}

/// Golden-section search for the extremum of g in a dip, until a sign change is found, the dip
/// cannot reach zero any more (may_cross), or the bracket is narrower than `width`; then
/// undecided when |g| at the extremum is below `double_tol` (a double root within tolerance).
Task refine_dip(Scheduler& s, const ApexMap& map, Dip& d, double width, double double_tol, std::uint64_t& steps) {
  constexpr double kGolden = 0.3819660112501051;
  Sample a = d.a, m = d.m, b = d.b;
  const double sign = m.g < 0 ? -1.0 : 1.0;
  for (int it = 0; it < kMaxDipIterations && b.y - a.y > width; ++it) {
    if (std::abs(m.g) > double_tol && !may_cross(a, m, b)) co_return;
    const bool right = b.y - m.y > m.y - a.y;  // try inside the larger part
    const double x = right ? m.y + kGolden * (b.y - m.y) : m.y - kGolden * (m.y - a.y);
    const StrideOutcome o = co_await stride_at(s, map, x);
    steps += o.steps;
    if (!o.feasible) co_return;  // the dip holds an infeasible gap: no further claim
    const Sample t{x, o.next.height - x, true};
    if (sign * t.g <= 0.0) {
      d.crossed = true, d.cross = t;
      d.a = a, d.m = m, d.b = b;
      co_return;
    }
    if (sign * t.g < sign * m.g) {
      (right ? a : b) = m;
      m = t;
    } else {
      (right ? b : a) = t;
    }
  }
  d.undecided = std::abs(m.g) <= double_tol;
}

Task search_1d(Scheduler& s, const ApexMap& map, const FixedPointOptions& f, FixedPointResult& res) {
  const double lo = map.y_touchdown(), hi = map.y_upper(), l0 = map.params().l0;
  if (!(hi > lo)) co_return;
  const double end_gap = kEndGap * l0, window_tol = kWindowTol * l0, double_tol = kDoubleRootTol * l0;
  // Round 1: every sample of P_E and the domain's ends.
  std::vector<double> ys = sample_heights(lo, hi, f);
  if (lo + end_gap < hi - end_gap) {
    if (ys.empty() || lo + end_gap < ys.front()) ys.insert(ys.begin(), lo + end_gap);
    if (hi - end_gap > ys.back()) ys.push_back(hi - end_gap);
  }
  std::vector<Evaluation> ev(ys.size());
  for (std::size_t i = 0; i < ys.size(); ++i) ev[i].params = map.start_at_energy(ys[i]);
  co_await Round{s, ev};
  std::vector<Sample> xs(ys.size());
  for (std::size_t i = 0; i < ys.size(); ++i) {
    res.steps += ev[i].outcome.steps;
    xs[i] = {ys[i], ev[i].outcome.next.height - ys[i], ev[i].outcome.feasible};
  }

  // Round 2: the ends of every feasible window between samples, by bisection on feasibility.
  std::vector<std::vector<Sample>> tried(xs.size());
  std::vector<Task> ends;
  for (std::size_t i = 0; i + 1 < xs.size(); ++i)
    if (xs[i].feasible != xs[i + 1].feasible) {
      const double in = xs[i].feasible ? xs[i].y : xs[i + 1].y, out = xs[i].feasible ? xs[i + 1].y : xs[i].y;
      ends.push_back(window_end(s, map, in, out, window_tol, tried[i], res.steps));
    }
  co_await All{s, ends};
  for (const std::vector<Sample>& t : tried) xs.insert(xs.end(), t.begin(), t.end());
  std::sort(xs.begin(), xs.end(), [](const Sample& a, const Sample& b) { return a.y < b.y; });

  // Round 3: dips of |g| that may hide a pair of roots between samples (near a fold).
  std::vector<Dip> dips;
  for (std::size_t i = 1; i + 1 < xs.size(); ++i) {
    const Sample &a = xs[i - 1], &m = xs[i], &b = xs[i + 1];
    if (!(a.feasible && m.feasible && b.feasible) || m.g == 0.0) continue;
    if ((a.g < 0) != (m.g < 0) || (b.g < 0) != (m.g < 0) || a.g == 0.0 || b.g == 0.0) continue;
    if (std::abs(m.g) < std::abs(a.g) && std::abs(m.g) < std::abs(b.g) && may_cross(a, m, b)) dips.push_back({a, m, b});
  }
  std::vector<Task> refine_dips;
  for (Dip& d : dips) refine_dips.push_back(refine_dip(s, map, d, window_tol, double_tol, res.steps));
  co_await All{s, refine_dips};
  for (const Dip& d : dips) {
    res.undecided = res.undecided || d.undecided;
    if (d.crossed) xs.push_back(d.cross);
  }
  std::sort(xs.begin(), xs.end(), [](const Sample& a, const Sample& b) { return a.y < b.y; });

  // Every sign change between consecutive feasible samples, refined side by side; a sample
  // where g is exactly 0 is a root.
  std::vector<Bracket> brackets;
  brackets.reserve(xs.size());
  for (std::size_t i = 0; i < xs.size(); ++i) {
    if (!xs[i].feasible) continue;
    if (xs[i].g == 0.0) brackets.push_back({xs[i].y, 0, xs[i].y, 0, true, xs[i].y});
    else if (i + 1 < xs.size() && xs[i + 1].feasible && xs[i + 1].g != 0.0 && (xs[i].g < 0) != (xs[i + 1].g < 0))
      brackets.push_back({xs[i].y, xs[i].g, xs[i + 1].y, xs[i + 1].g});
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

}  // namespace slipsweep::search

namespace slipsweep {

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

}  // namespace slipsweep
