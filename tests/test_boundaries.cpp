// Stability boundaries (boundaries.hpp) against an independent computation: the apex map of a
// Dormand-Prince 5(4) integrator at tolerance 1e-13 (tests/support/dopri_slip.hpp), with its
// own root finding: the flip as the zero of lambda + 1 by bisection on gamma_td, the fold as the
// zero of the extremum of g by bisection on gamma_td (golden section in y).
#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>
#include <numbers>
#include <string>

#include "slipsweep/boundaries.hpp"
#include "support/dopri_slip.hpp"

using namespace slipsweep;
using slipsweep::test::dopri_residual;
using slipsweep::test::SlipSystem;

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

SlipSystem system_at(double k, double energy, double gamma_deg) { return {80, 1, 9.81, k, gamma_deg * kDeg, energy}; }

/// The reference fixed point near y0: secant on the reference g to 1e-14 m.
double ref_root(const SlipSystem& s, double y0) {
  double a = y0, b = y0 + 1e-6, fa = dopri_residual(s, a), fb = dopri_residual(s, b);
  for (int i = 0; i < 60 && std::abs(b - a) > 1e-14 && fb != fa; ++i) {
    const double c = b - fb * (b - a) / (fb - fa);
    a = b, fa = fb, b = c, fb = dopri_residual(s, b);
  }
  return b;
}

/// P_E'(y) of the reference: central differences at h and h/2 in u = sqrt(y - l0 cos gamma_td)
/// (P_E is smooth in u, its slope in y grows like 1/u near touchdown height), Richardson-
/// extrapolated, times du/dy = 1/(2u).
double ref_lambda(const SlipSystem& s, double y) {
  const double y_td = s.l0 * std::cos(s.gamma_td), u = std::sqrt(y - y_td);
  const auto P = [&](double v) { return dopri_residual(s, y_td + v * v) + y_td + v * v; };
  const auto d = [&](double h) { return (P(u + h) - P(u - h)) / (2 * h); };
  const double h = std::min(2e-4, 0.2 * u);
  return (4 * d(h / 2) - d(h)) / 3 / (2 * u);
}

/// The flip in [lo, hi] deg: bisection on lambda(y*(gamma)) + 1.
double ref_flip(double k, double energy, double lo, double hi, double y_guess) {
  double y = y_guess;
  const auto phi = [&](double gamma) {
    const SlipSystem s = system_at(k, energy, gamma);
    y = ref_root(s, y);
    return ref_lambda(s, y) + 1.0;
  };
  const double f_lo = phi(lo);
  REQUIRE((f_lo < 0) != (phi(hi) < 0));
  while (hi - lo > 1e-10) {
    const double mid = 0.5 * (lo + hi);
    ((phi(mid) < 0) == (f_lo < 0) ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

/// The largest value of sigma g over [a, b] at gamma (golden section to 1e-11 m).
double ref_extremum(const SlipSystem& s, double sigma, double a, double b) {
  constexpr double r = 0.6180339887498949;
  double x1 = b - r * (b - a), x2 = a + r * (b - a);
  double f1 = sigma * dopri_residual(s, x1), f2 = sigma * dopri_residual(s, x2);
  while (b - a > 1e-11) {
    if (f1 > f2) b = x2, x2 = x1, f2 = f1, x1 = b - r * (b - a), f1 = sigma * dopri_residual(s, x1);
    else a = x1, x1 = x2, f1 = f2, x2 = a + r * (b - a), f2 = sigma * dopri_residual(s, x2);
  }
  return std::max(f1, f2);
}

/// The fold between `with` (two fixed points near y_fold) and `without` (none): bisection on
/// the extremum of g over y_fold +- w.
double ref_fold(double k, double energy, double with, double without, double y_fold, double w) {
  const double a = y_fold - w, b = y_fold + w;
  const double sigma = dopri_residual(system_at(k, energy, with), a) < 0 ? 1.0 : -1.0;
  const auto m = [&](double gamma) { return ref_extremum(system_at(k, energy, gamma), sigma, a, b); };
  REQUIRE(m(with) > 0);
  REQUIRE(m(without) < 0);
  while (std::abs(without - with) > 1e-10) {
    const double mid = 0.5 * (with + without);
    (m(mid) > 0 ? with : without) = mid;
  }
  return 0.5 * (with + without);
}

std::string sweep_json(const std::string& k_values, double energy, const std::string& gamma) {
  return R"({"name": "rows", "model": {"m": 80, "l0": 1.0, "g": 9.81, "c": 0, "tau": 0, "energy": )" +
         std::to_string(energy) + R"(, "apex_height": 1.0}, "axes": [{"param": "k", "values": )" + k_values +
         R"(}, {"param": "gamma_td_deg", "linspace": )" + gamma + "}]}";
}

/// Every boundary of every row against the reference; kinds as expected, values within 1e-6 deg.
void check_rows(const BoundaryResult& r, double energy, const std::vector<std::vector<BoundaryKind>>& kinds) {
  REQUIRE(r.rows.size() == kinds.size());
  for (std::size_t i = 0; i < r.rows.size(); ++i) {
    const RowBoundaries& row = r.rows[i];
    const double k = row.row_values.at(0);
    INFO("k = " << k);
    REQUIRE(row.boundaries.size() == kinds[i].size());
    for (std::size_t j = 0; j < kinds[i].size(); ++j) {
      const Boundary& b = row.boundaries[j];
      INFO("boundary " << j << " at " << b.value << " (" << boundary_kind_name(b.kind) << ")");
      REQUIRE(b.kind == kinds[i][j]);
      double ref = 0;
      if (b.kind == BoundaryKind::flip) {
        ref = ref_flip(k, energy, b.value - 0.01, b.value + 0.01, b.apex_height);
        CHECK(b.stable_above);
        CHECK(std::abs(b.multiplier_real + 1.0) < 1e-6);
      } else {
        // the stable side of a fold is the side where the two fixed points exist
        const double side = b.stable_above ? 1.0 : -1.0;
        ref = ref_fold(k, energy, b.value + side * 0.002, b.value - side * 0.002, b.apex_height, 0.02);
        CHECK(std::abs(b.multiplier_real - 1.0) < 1e-5);
      }
      CHECK(std::abs(b.value - ref) < 1e-6);
    }
  }
}

}  // namespace

TEST_CASE("boundaries: three rows at 5 m/s (flip .. fold) against a Dormand-Prince reference", "[boundaries]") {
  const double energy = 1784.8;  // a 1 m apex at 5 m/s
  const Sweep s = parse_sweep(sweep_json("[15000, 20000, 30000]", energy, "[10, 40, 61]"), "rows");
  const BoundaryResult r = find_boundaries(s, BoundaryOptions{1, true});
  using enum BoundaryKind;
  check_rows(r, energy, {{flip, fold}, {flip, fold}, {flip, fold}});
  // Seyfarth et al.'s band at k = 20 kN/m: flip near 21.15 deg, fold near 23.69 deg.
  CHECK(std::abs(r.rows[1].boundaries[0].value - 21.15) < 0.01);
  CHECK(std::abs(r.rows[1].boundaries[1].value - 23.69) < 0.01);
  REQUIRE(r.rows[1].stable.size() == 1);
  CHECK(r.rows[1].stable[0].lo == r.rows[1].boundaries[0].value);
  CHECK(describe_row(r, 1) == "k = 20000: stable for gamma_td_deg in [21.1464, 23.6945] (flip .. fold)");

  // The same bits at 2 threads.
  const BoundaryResult r2 = find_boundaries(s, BoundaryOptions{2, true});
  for (std::size_t i = 0; i < r.rows.size(); ++i) {
    REQUIRE(r2.rows[i].boundaries.size() == r.rows[i].boundaries.size());
    for (std::size_t j = 0; j < r.rows[i].boundaries.size(); ++j)
      CHECK(std::memcmp(&r2.rows[i].boundaries[j].value, &r.rows[i].boundaries[j].value, sizeof(double)) == 0);
  }
}

TEST_CASE("boundaries: 3.5 m/s, k = 21 kN/m, a flip 0.49 mm above touchdown height, against the reference",
          "[boundaries]") {
  const double energy = 1274.8;  // a 1 m apex at 3.5 m/s
  const Sweep s = parse_sweep(sweep_json("[21000]", energy, "[10, 30, 81]"), "rows");
  const BoundaryResult r = find_boundaries(s, BoundaryOptions{1, true});
  using enum BoundaryKind;
  check_rows(r, energy, {{flip, fold}});
  const Boundary& flip_b = r.rows[0].boundaries[0];
  const double above_td = flip_b.apex_height - std::cos(flip_b.value * kDeg);
  CHECK(above_td > 4e-4);
  CHECK(above_td < 6e-4);
}

TEST_CASE("boundaries: 8 m/s, k = 20 kN/m, against the reference", "[boundaries]") {
  const double energy = 3344.8;  // a 1 m apex at 8 m/s
  const Sweep s = parse_sweep(sweep_json("[20000]", energy, "[10, 40, 61]"), "rows");
  const BoundaryResult r = find_boundaries(s, BoundaryOptions{1, true});
  using enum BoundaryKind;
  check_rows(r, energy, {{flip, fold}});
}

TEST_CASE("boundaries: bad sweeps are refused with the reason", "[boundaries]") {
  const Sweep mixed = parse_sweep(
      R"({"name": "d", "model": {"m": 80, "l0": 1, "g": 9.81, "k": 20000, "c": 0, "gamma_td_deg": 22, "energy": 1784.8, "apex_height": 1}, "axes": [{"param": "tau", "values": [0, 5]}]})", "d");
  CHECK_THROWS_WITH(find_boundaries(mixed, BoundaryOptions{1, true}), Catch::Contains("mixes cells with c = tau = 0"));
  const Sweep one = parse_sweep(R"({"name": "o", "model": {"m": 80, "l0": 1, "g": 9.81, "k": 20000, "c": 0, "tau": 0, "energy": 1784.8, "apex_height": 1}, "axes": [{"param": "gamma_td_deg", "values": [22]}]})", "o");
  CHECK_THROWS_WITH(find_boundaries(one, BoundaryOptions{1, true}), Catch::Contains("at least 2"));
  const Sweep flat = parse_sweep(
      R"({"name": "f", "model": {"m": 80, "l0": 1, "g": 9.81, "k": 20000, "c": 0, "tau": 0, "energy": 1784.8, "apex_height": 1}, "axes": [{"param": "gamma_td_deg", "values": [22, 22]}]})",
      "f");
  CHECK_THROWS_WITH(find_boundaries(flat, BoundaryOptions{1, true}), Catch::Contains("spans no range"));
}

TEST_CASE("boundaries: the least k with a stable interval in gamma_td_deg [36, 40], against the reference flip",
          "[boundaries]") {
  // At 5 m/s the band's flip edge moves up with falling k and leaves the range at 40 deg: the
  // existence limit along k is where the reference's flip is at 40 deg.
  const double energy = 1784.8;
  const Sweep s = parse_sweep(sweep_json("[6000, 6300, 6600, 7000]", energy, "[36, 40, 17]"), "rows");
  const BoundaryResult r = find_boundaries(s, BoundaryOptions{2, true});
  REQUIRE(r.existence.size() == 1);
  const ExistenceLimit& e = r.existence[0];
  CHECK(e.stable_above);
  CHECK(e.row_lo == 6300);
  CHECK(e.row_hi == 6600);
  // d(flip)/dk is about -3.8e-3 deg per N/m: 1e-6 relative in k is 2.4e-5 deg.
  const double flip = ref_flip(e.value, energy, 39.8, 40.2, 0.80);
  CHECK(std::abs(flip - 40.0) < 1e-4);
  CHECK(describe_limit(r, e).rfind("k: a stable interval of gamma_td_deg exists above k = 6383.2", 0) == 0);
}
