// Stability boundaries of rows of the 2-D apex map P(y, vx) (damped, torqued cells) against an
// independent computation: the Dormand-Prince reference of the damped, torqued stance
// (tests/support/dopri_slip2d.hpp) with its own root finding.
#include <catch2/catch.hpp>

#include <array>
#include <cmath>
#include <complex>
#include <iomanip>
#include <numbers>
#include <string>

#include "slipsweep/boundaries.hpp"
#include "support/dopri_slip2d.hpp"

using namespace slipsweep;
using slipsweep::test::dopri_stride_2d;
using slipsweep::test::SlipSystem2D;

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

SlipSystem2D system_at(double c, double tau, double gamma_deg) { return {80, 1, 9.81, 20000, c, tau, gamma_deg * kDeg}; }

/// G(vx, gamma) = P(y, vx; gamma) - (y, vx) at fixed y.
std::array<double, 2> residual(double c, double tau, double y, double vx, double gamma_deg) {
  std::array<double, 2> next{};
  REQUIRE(dopri_stride_2d(system_at(c, tau, gamma_deg), y, vx, next));
  return {next[0] - y, next[1] - vx};
}

/// The fixed point's (vx, gamma_td) at the apex height y: Newton on G from (vx, gamma).
void solve_at_height(double c, double tau, double y, double& vx, double& gamma) {
  for (int it = 0; it < 40; ++it) {
    const auto F = residual(c, tau, y, vx, gamma);
    const double hv = 1e-6, hg = 1e-6;
    const auto Fv = residual(c, tau, y, vx + hv, gamma), Fg = residual(c, tau, y, vx, gamma + hg);
    const double a = (Fv[0] - F[0]) / hv, b = (Fg[0] - F[0]) / hg, cc = (Fv[1] - F[1]) / hv, d = (Fg[1] - F[1]) / hg;
    const double det = a * d - b * cc;
    const double dv = -(d * F[0] - b * F[1]) / det, dg = -(-cc * F[0] + a * F[1]) / det;
    vx += dv, gamma += dg;
    if (std::abs(dv) < 1e-13 && std::abs(dg) < 1e-13) return;
  }
}

/// The fold of the branch in gamma_td: the extremum of gamma(y) along it (golden section in y).
double ref_fold(double c, double tau, double y0, double vx0, double gamma0, double w, double& y_fold, double& vx_fold) {
  constexpr double r = 0.6180339887498949;
  const double sign = 1.0;  // a maximum of gamma
  double vx = vx0, gamma = gamma0;
  const auto G = [&](double y) {
    solve_at_height(c, tau, y, vx, gamma);
    return sign * gamma;
  };
  double a = y0 - w, b = y0 + w, x1 = b - r * (b - a), x2 = a + r * (b - a), f1 = G(x1), f2 = G(x2);
  while (b - a > 1e-8) {
    if (f1 > f2) b = x2, x2 = x1, f2 = f1, x1 = b - r * (b - a), f1 = G(x1);
    else a = x1, x1 = x2, f1 = f2, x2 = a + r * (b - a), f2 = G(x2);
  }
  y_fold = 0.5 * (a + b);
  const double g = G(y_fold);
  vx_fold = vx;
  return g;
}

/// The multipliers of the reference at (y, vx): eigenvalues of a central-difference DP.
std::array<std::complex<double>, 2> ref_multipliers(double c, double tau, double gamma, double y, double vx) {
  const double h = 1e-6;
  std::array<double, 2> py{}, my{}, pv{}, mv{};
  const SlipSystem2D s = system_at(c, tau, gamma);
  REQUIRE(dopri_stride_2d(s, y + h, vx, py));
  REQUIRE(dopri_stride_2d(s, y - h, vx, my));
  REQUIRE(dopri_stride_2d(s, y, vx + h, pv));
  REQUIRE(dopri_stride_2d(s, y, vx - h, mv));
  const double a = (py[0] - my[0]) / (2 * h), b = (pv[0] - mv[0]) / (2 * h), cc = (py[1] - my[1]) / (2 * h),
               d = (pv[1] - mv[1]) / (2 * h);
  const std::complex<double> tr = a + d, disc = std::sqrt(std::complex<double>(0.25 * (a + d) * (a + d) - (a * d - b * cc)));
  return {0.5 * tr + disc, 0.5 * tr - disc};
}

/// The fixed point (y, vx) at gamma: Newton on P(z) - z from (y, vx), central-difference Jacobian.
void ref_fixed_point(double c, double tau, double gamma, double& y, double& vx) {
  const SlipSystem2D s = system_at(c, tau, gamma);
  const auto F = [&](double a, double b) {
    std::array<double, 2> n{};
    REQUIRE(dopri_stride_2d(s, a, b, n));
    return std::array<double, 2>{n[0] - a, n[1] - b};
  };
  for (int it = 0; it < 40; ++it) {
    const double h = 1e-7;
    const auto f = F(y, vx), fy = F(y + h, vx), fv = F(y, vx + h);
    const double a = (fy[0] - f[0]) / h, b = (fv[0] - f[0]) / h, cc = (fy[1] - f[1]) / h, d = (fv[1] - f[1]) / h;
    const double det = a * d - b * cc, dy = -(d * f[0] - b * f[1]) / det, dv = -(-cc * f[0] + a * f[1]) / det;
    y += dy, vx += dv;
    if (std::abs(dy) < 1e-14 && std::abs(dv) < 1e-13) return;
  }
}

/// The flip in [lo, hi] deg: bisection on det(DP + I) along the branch through (y, vx).
double ref_flip(double c, double tau, double lo, double hi, double y, double vx) {
  const auto phi = [&](double gamma) {
    ref_fixed_point(c, tau, gamma, y, vx);
    const auto m = ref_multipliers(c, tau, gamma, y, vx);
    return ((m[0] + 1.0) * (m[1] + 1.0)).real();
  };
  const double y0 = y, vx0 = vx, f_lo = phi(lo);
  y = y0, vx = vx0;
  REQUIRE((f_lo < 0) != (phi(hi) < 0));
  while (hi - lo > 1e-10) {
    const double mid = 0.5 * (lo + hi);
    y = y0, vx = vx0;
    ((phi(mid) < 0) == (f_lo < 0) ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

std::string row_json(double c, double tau, const std::string& gamma) {
  return R"({"name": "r", "model": {"m": 80, "l0": 1.0, "g": 9.81, "k": 20000, "c": )" + std::to_string(c) +
         R"(, "tau": )" + std::to_string(tau) + R"(, "energy": 1860, "apex_height": 1.0}, "axes": [{"param": "gamma_td_deg", "linspace": )" +
         gamma + "}]}";
}

}  // namespace

TEST_CASE("boundaries 2-D: the fold of the damped, torqued branch (c = 20, tau = 10) against the reference",
          "[boundaries]") {
  const Sweep s = parse_sweep(row_json(20, 10, "[20, 24, 21]"), "r");
  const BoundaryResult r = find_boundaries(s, BoundaryOptions{1, true});
  REQUIRE(r.rows.size() == 1);
  const RowBoundaries& row = r.rows[0];
  // Every fixed point of this row is unstable (docs/atlas.md): no boundary, no stable interval.
  CHECK(row.boundaries.empty());
  CHECK(row.stable.empty());
  std::size_t stable_points = 0;
  for (const auto& b : row.branches)
    for (const BranchPoint& p : b) stable_points += p.stable;
  CHECK(stable_points == 0);
  // The branch rises from touchdown height at 20.81 deg, turns at a fold of the 2-D map (a
  // multiplier crosses +1) near 23.02 deg and meets a flip (the other one crosses -1) near 22.94.
  const Boundary *fold = nullptr, *flip = nullptr;
  for (const Boundary& b : row.bifurcations) {
    UNSCOPED_INFO(boundary_kind_name(b.kind) << " at " << b.value << ", y = " << b.apex_height << ", vx = " << b.apex_speed
                                    << ", multiplier " << b.multiplier_real << " + " << b.multiplier_imag << "i");
    if (b.kind == BoundaryKind::fold) fold = &b;
    if (b.kind == BoundaryKind::flip) flip = &b;
  }
  REQUIRE(fold != nullptr);
  REQUIRE(flip != nullptr);
  // The flip (a real multiplier crosses -1) on the upper branch, against the reference.
  CHECK(std::abs(flip->multiplier_real + 1.0) < 1e-5);
  const double flip_ref = ref_flip(20, 10, flip->value - 0.005, flip->value + 0.005, flip->apex_height, flip->apex_speed);
  UNSCOPED_INFO(std::setprecision(12) << "flip at " << flip->value << " deg, reference " << flip_ref);
  CHECK(std::abs(flip->value - flip_ref) < 1e-6);
  CHECK(std::abs(fold->multiplier_real - 1.0) < 1e-5);
  CHECK(fold->multiplier_imag == 0.0);
  double y_ref = 0, vx_ref = 0;
  const double gamma_ref = ref_fold(20, 10, fold->apex_height, fold->apex_speed, fold->value, 2e-3, y_ref, vx_ref);
  UNSCOPED_INFO(std::setprecision(12) << "fold at " << fold->value << " deg, reference " << gamma_ref << " deg (y " << fold->apex_height << " vs " << y_ref << ")");
  CHECK(std::abs(fold->value - gamma_ref) < 1e-6);
  CHECK(std::abs(fold->apex_height - y_ref) < 1e-4);  // y is flat to first order at a fold
  const auto mult = ref_multipliers(20, 10, gamma_ref, y_ref, vx_ref);
  const double nearest_one = std::min(std::abs(mult[0] - 1.0), std::abs(mult[1] - 1.0));
  CHECK(nearest_one < 1e-5);
}

TEST_CASE("boundaries 2-D: the same bits at 1 and 2 threads", "[boundaries]") {
  const Sweep s = parse_sweep(
      R"({"name": "r", "model": {"m": 80, "l0": 1.0, "g": 9.81, "k": 20000, "c": 20, "energy": 1860, "apex_height": 1.0},
          "axes": [{"param": "tau", "values": [10, 12]}, {"param": "gamma_td_deg", "linspace": [20, 24, 11]}]})", "r");
  const BoundaryResult a = find_boundaries(s, BoundaryOptions{1, true}), b = find_boundaries(s, BoundaryOptions{2, true});
  REQUIRE(a.rows.size() == 2);
  REQUIRE(!a.rows[0].bifurcations.empty());  // the fold and the flip of tau = 10
  for (std::size_t i = 0; i < 2; ++i) {
    REQUIRE(a.rows[i].bifurcations.size() == b.rows[i].bifurcations.size());
    for (std::size_t j = 0; j < a.rows[i].bifurcations.size(); ++j) {
      CHECK(a.rows[i].bifurcations[j].value == b.rows[i].bifurcations[j].value);
      CHECK(a.rows[i].bifurcations[j].apex_height == b.rows[i].bifurcations[j].apex_height);
    }
    CHECK(a.rows[i].branches.size() == b.rows[i].branches.size());
  }
}
