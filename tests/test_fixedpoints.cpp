// Fixed points of the apex map against an independent implementation: a stance integrator in
// polar coordinates (leg length r, leg angle theta) at a 10x smaller step, with its own event
// location, its own root finders and its own differences.
#include <catch2/catch.hpp>

#include <array>
#include <cmath>
#include <cstring>
#include <numbers>
#include <vector>

#include "slipsweep/batch.hpp"
#include "slipsweep/fixedpoints.hpp"
#include "slipsweep/sweep.hpp"
#include "support/polar_stride.hpp"
#include "support/reference.hpp"

using namespace slipsweep;
using slipsweep::test::reference_stride;
using slipsweep::test::speed_at;

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

/// P_E(y) - y of the reference.
double reference_residual(const ModelParams& p, double y) {
  double yn = 0, vn = 0;
  REQUIRE(reference_stride(p, y, speed_at(p, y), yn, vn));
  return yn - y;
}

/// Reference root of P_E(y) - y in [a, b] by plain bisection to 1e-13 m.
double reference_root(const ModelParams& p, double a, double b) {
  double ga = reference_residual(p, a);
  REQUIRE(ga * reference_residual(p, b) < 0);
  while (b - a > 1e-13) {
    const double m = 0.5 * (a + b), gm = reference_residual(p, m);
    if ((gm < 0) == (ga < 0)) a = m, ga = gm;
    else b = m;
  }
  return 0.5 * (a + b);
}

/// P_E'(y) of the reference: central differences at h and h/2, Richardson-extrapolated (O(h^4)).
double reference_slope(const ModelParams& p, double y) {
  const auto d = [&](double h) {
    return (reference_residual(p, y + h) - reference_residual(p, y - h)) / (2 * h) + 1.0;
  };
  const double h = 2e-4;
  return (4 * d(h / 2) - d(h)) / 3;
}

ModelParams seyfarth_cell() {
  ModelParams p;  // m 80, l0 1, g 9.81, k 20000, gamma_td 22 deg, E 1860 J
  p.gamma_td = 22 * kDeg;
  return p;
}

}  // namespace

TEST_CASE("fixed points: 1-D sampling resolves 1% of the interval and 0.1% from its ends", "[fixedpoints]") {
  const FixedPointOptions f;
  const double lo = 0.9, hi = 2.3, len = hi - lo;
  const std::vector<double> y = sample_heights(lo, hi, f);
  REQUIRE(y.size() > 2);
  CHECK(y.front() - lo <= 1e-3 * len * (1 + 1e-12));
  CHECK(hi - y.back() <= 1e-3 * len * (1 + 1e-12));
  double widest = 0, widest_low = 0;
  for (std::size_t i = 1; i < y.size(); ++i) {
    const double gap = y[i] - y[i - 1];
    CHECK(gap > 0);
    widest = std::max(widest, gap);
    if (y[i] <= lo + 0.05 * len) widest_low = std::max(widest_low, gap);
  }
  CHECK(widest <= 0.01 * len * (1 + 1e-12));
  CHECK(widest_low <= 0.001 * len * (1 + 1e-12));  // 10x denser where stable fixed points lie
}

TEST_CASE("fixed points: Seyfarth cell, 1-D map, against a polar-coordinate stride at dt/10", "[fixedpoints]") {
  const ModelParams p = seyfarth_cell();
  const RunOptions o;
  const FixedPointResult r = find_fixed_points(p, o, FixedPointOptions{});
  CHECK_FALSE(r.two_dimensional);
  REQUIRE(r.found == 2);
  REQUIRE(r.points.size() == 2);
  const FixedPoint& stable = r.points[0];
  const FixedPoint& unstable = r.points[1];
  CHECK(std::abs(stable.apex_height - 0.937) < 1e-3);  // docs/model.md
  CHECK(std::abs(unstable.apex_height - 1.43) < 5e-3);
  CHECK(stable.stable);
  CHECK_FALSE(unstable.stable);
  CHECK(std::isnan(stable.multiplier[1].real()));
  CHECK(stable.multiplier[0].imag() == 0.0);

  const double y1 = reference_root(p, stable.apex_height - 1e-3, stable.apex_height + 1e-3);
  const double y2 = reference_root(p, unstable.apex_height - 1e-2, unstable.apex_height + 1e-2);
  const double l1 = reference_slope(p, y1), l2 = reference_slope(p, y2);
  INFO("reference y* = " << y1 << ", " << y2 << "; multipliers " << l1 << ", " << l2);
  CHECK(std::abs(stable.apex_height - y1) < 1e-8);
  CHECK(std::abs(unstable.apex_height - y2) < 1e-8);
  CHECK(std::abs(stable.multiplier[0].real() - l1) < 1e-5);
  CHECK(std::abs(unstable.multiplier[0].real() - l2) < 1e-5);
  CHECK(std::abs(stable.spectral_radius - std::abs(l1)) < 1e-5);
  CHECK(std::abs(stable.apex_speed - speed_at(p, y1)) < 1e-7);
}

TEST_CASE("fixed points: damped and torqued cell, 2-D map, against the polar stride", "[fixedpoints]") {
  ModelParams p = seyfarth_cell();
  p.c = 5.0;
  p.tau = 5.0;
  const RunOptions o;
  const FixedPointResult r = find_fixed_points(p, o, FixedPointOptions{});
  CHECK(r.two_dimensional);
  REQUIRE(r.found >= 1);
  const FixedPoint& fp = r.points[0];

  // Reference: Newton on P(z) - z with central differences of the polar stride, started 1 cm
  // and 5 cm/s away from the engine's answer.
  using V = std::array<double, 2>;
  const auto P = [&](const V& z) {
    V out{};
    REQUIRE(reference_stride(p, z[0], z[1], out[0], out[1]));
    return out;
  };
  const double h = 1e-5;
  const auto jac = [&](const V& z) {
    std::array<V, 2> J{};
    for (int c = 0; c < 2; ++c) {
      V up = z, dn = z;
      up[c] += h, dn[c] -= h;
      const V pu = P(up), pd = P(dn);
      for (int row = 0; row < 2; ++row) J[row][c] = (pu[row] - pd[row]) / (2 * h);
    }
    return J;
  };
  V z{fp.apex_height + 0.01, fp.apex_speed - 0.05};
  for (int it = 0; it < 30; ++it) {
    const V pz = P(z);
    const auto J = jac(z);
    const double a = J[0][0] - 1, b = J[0][1], c = J[1][0], d = J[1][1] - 1, det = a * d - b * c;
    const double f0 = pz[0] - z[0], f1 = pz[1] - z[1];
    const V dz{-(d * f0 - b * f1) / det, -(-c * f0 + a * f1) / det};
    z = {z[0] + dz[0], z[1] + dz[1]};
    if (std::hypot(dz[0], dz[1]) < 1e-13) break;
  }
  const auto J = jac(z);
  const double tr = J[0][0] + J[1][1], det = J[0][0] * J[1][1] - J[0][1] * J[1][0];
  const double disc = tr * tr / 4 - det;
  INFO("reference z* = (" << z[0] << ", " << z[1] << "), tr " << tr << ", det " << det);
  CHECK(std::abs(fp.apex_height - z[0]) < 1e-8);
  CHECK(std::abs(fp.apex_speed - z[1]) < 1e-8);
  REQUIRE(disc > 0);  // this cell has two real multipliers
  const double big = tr / 2 + std::sqrt(disc), small = tr / 2 - std::sqrt(disc);
  CHECK(std::abs(fp.multiplier[0].real() - big) < 1e-5);
  CHECK(std::abs(fp.multiplier[1].real() - small) < 1e-5);
  CHECK(fp.multiplier[0].imag() == 0.0);
  CHECK(std::abs(fp.spectral_radius - std::max(std::abs(big), std::abs(small))) < 1e-5);
  CHECK(fp.stable == (fp.spectral_radius < 1));
}

TEST_CASE("fixed points: a damped cell whose 1-D height map crosses the diagonal has no 2-D fixed point",
          "[fixedpoints]") {
  ModelParams p = seyfarth_cell();
  p.c = 5.0;  // no torque: every stride dissipates energy, so no periodic orbit exists
  const RunOptions o;
  // The 1-D height map at the fixed energy (the engine's stance via test::apex_map) has a
  // sign change of P_E(y) - y near the passive stable fixed point ...
  const double a = 0.930, b = 0.95;
  const double ga = test::apex_map(p, o.integrator, a) - a, gb = test::apex_map(p, o.integrator, b) - b;
  CHECK(ga * gb < 0);
  // ... but the stride loses energy there (reference stride), so it is no fixed point of the 2-D map.
  double yn = 0, vn = 0;
  REQUIRE(reference_stride(p, 0.94, speed_at(p, 0.94), yn, vn));
  const double e_next = p.m * (p.g * yn + 0.5 * vn * vn);
  CHECK(e_next < p.energy - 1.0);  // > 1 J dissipated per stride
  const FixedPointResult r = find_fixed_points(p, o, FixedPointOptions{});
  CHECK(r.two_dimensional);
  CHECK(r.found == 0);
  CHECK(r.steps > 0);
}

TEST_CASE("fixed points: options are validated with their names", "[fixedpoints]") {
  FixedPointOptions f;
  CHECK_NOTHROW(validate(f));
  f.samples = 1;
  CHECK_THROWS_WITH(validate(f), "samples = 1: must be in 2..1000000");
  f = {};
  f.max_fixed_points = 0;
  CHECK_THROWS_WITH(validate(f), "max_fixed_points = 0: must be in 1..16");
  f = {};
  f.root_tol = 0;
  CHECK_THROWS_WITH(validate(f), "root_tol = 0: must be in (0, 1e-3)");
}

TEST_CASE("fixed points: the fixed_points block of a sweep file", "[fixedpoints]") {
  const std::string head = R"({"model": {"m": 80, "l0": 1, "g": 9.81, "k": 20000, "gamma_td_deg": 22, "energy": 1860, "apex_height": 1}, "axes": [{"param": "c", "values": [0, 5]}])";
  const Sweep plain = parse_sweep(head + "}", "s.json");
  CHECK(plain.fixed_points.samples == FixedPointOptions{}.samples);
  CHECK(plain.normalized_json.find("fixed_points") == std::string::npos);  // basin files unchanged
  const Sweep s = parse_sweep(head + R"(, "fixed_points": {"samples": 200, "root_tol": 1e-10, "max_fixed_points": 2}})",
                              "s.json");
  CHECK(s.fixed_points.samples == 200);
  CHECK(s.fixed_points.root_tol == 1e-10);
  CHECK(s.fixed_points.max_fixed_points == 2);
  CHECK(s.fixed_points.newton_seeds == FixedPointOptions{}.newton_seeds);
  CHECK(s.normalized_json.find("\"newton_seeds\":3") != std::string::npos);  // defaults filled in
  CHECK_THROWS_WITH(parse_sweep(head + R"(, "fixed_points": {"samples": 1.5}})", "s.json"),
                    "s.json: fixed_points.samples: expected an integer, got 1.5");
  CHECK_THROWS_WITH(parse_sweep(head + R"(, "fixed_points": {"max_fixed_points": 17}})", "s.json"),
                    "s.json: fixed_points.max_fixed_points: max_fixed_points = 17: must be in 1..16");
  CHECK_THROWS_WITH(parse_sweep(head + R"(, "fixed_points": {"root_tol": -1}})", "s.json"),
                    "s.json: fixed_points.root_tol: root_tol = -1: must be in (0, 1e-3)");
  CHECK_THROWS_WITH(parse_sweep(head + R"(, "fixed_points": [1]})", "s.json"),
                    Catch::Matchers::StartsWith("s.json: fixed_points: expected an object"));
}

namespace {

/// Cells of every kind for the batched search: 1-D with two fixed points, none, a band-edge
/// cell; 2-D damped and torqued; cells that end at the start or fall at once.
std::vector<ModelParams> mixed_cells() {
  std::vector<ModelParams> cells;
  for (double deg : {14.0, 22.0, 27.0, 31.0}) {
    ModelParams p = seyfarth_cell();
    p.gamma_td = deg * kDeg;
    cells.push_back(p);
  }
  ModelParams damped = seyfarth_cell();
  damped.c = 5.0, damped.tau = 5.0;
  cells.push_back(damped);
  ModelParams dissipating = seyfarth_cell();
  dissipating.c = 5.0;
  cells.push_back(dissipating);
  cells.push_back(test::cases::band_edge());
  cells.push_back(test::cases::torque_drift());
  cells.push_back(test::cases::energy_below_start());
  cells.push_back(test::cases::steep_leg());
  cells.push_back(test::cases::slow_run());
  return cells;
}

/// The cells of a list, repeated `copies` times, and their results by id.
class ListQueue final : public FixedPointQueue {
 public:
  ListQueue(const std::vector<ModelParams>& cells, std::size_t copies) : out(cells.size() * copies), cells_(cells) {}
  bool next(std::size_t& id, ModelParams& params) override {
    if (next_ == out.size()) return false;
    id = next_++;
    params = cells_[id % cells_.size()];
    return true;
  }
  void done(std::size_t id, const FixedPointResult& r) override {
    out[id] = r;
    ++delivered;
  }
  std::vector<FixedPointResult> out;
  std::size_t delivered = 0;

 private:
  const std::vector<ModelParams>& cells_;
  std::size_t next_ = 0;
};

template <class T>
bool same_bits(const T& a, const T& b) {
  return std::memcmp(&a, &b, sizeof(T)) == 0;
}

bool same_result(const FixedPointResult& a, const FixedPointResult& b) {
  if (a.two_dimensional != b.two_dimensional || a.found != b.found || a.steps != b.steps ||
      a.points.size() != b.points.size())
    return false;
  for (std::size_t i = 0; i < a.points.size(); ++i) {
    const FixedPoint &p = a.points[i], &q = b.points[i];
    if (!same_bits(p.apex_height, q.apex_height) || !same_bits(p.apex_speed, q.apex_speed) ||
        !same_bits(p.spectral_radius, q.spectral_radius) || p.stable != q.stable)
      return false;
    for (int m = 0; m < 2; ++m)
      if (!same_bits(p.multiplier[m].real(), q.multiplier[m].real()) ||
          !same_bits(p.multiplier[m].imag(), q.multiplier[m].imag()))
        return false;
  }
  return true;
}

/// Strides whose next request waits for an earlier outcome: chains of apexes (each stride starts
/// at the apex the previous one reached), so lanes idle and must be refilled later.
class ChainQueue final : public StrideQueue {
 public:
  ChainQueue(const std::vector<ModelParams>& starts, int length) : length_(length) {
    for (const ModelParams& p : starts) chains_.push_back({p, 0, false, {}});
    for (std::size_t c = 0; c < chains_.size(); ++c) ready_.push_back(c);
  }
  bool next(std::size_t& id, ModelParams& params) override {
    if (ready_.empty()) return false;
    id = ready_.back();
    ready_.pop_back();
    params = chains_[id].current;
    return true;
  }
  void done(std::size_t id, const StrideOutcome& o) override {
    Chain& c = chains_[id];
    c.outcomes.push_back(o);
    if (!o.feasible || ++c.done == length_) return;
    c.current.energy = c.current.m * (c.current.g * o.next.height + 0.5 * o.next.speed * o.next.speed);
    c.current.apex_height = o.next.height;
    ready_.push_back(id);
  }
  struct Chain {
    ModelParams current;
    int done;
    bool unused;
    std::vector<StrideOutcome> outcomes;
  };
  std::vector<Chain> chains_;

 private:
  int length_;
  std::vector<std::size_t> ready_;
};

}  // namespace

TEST_CASE("batched strides equal scalar strides, also when lanes idle and are refilled", "[fixedpoints][batch]") {
  const RunOptions o;
  const std::vector<ModelParams> starts = mixed_cells();  // fewer chains than lanes at the end
  ChainQueue batched(starts, 5);
  run_strides_batch(o, batched);
  std::size_t feasible = 0, strides = 0;
  for (std::size_t c = 0; c < starts.size(); ++c) {
    ModelParams q = starts[c];
    const auto& outs = batched.chains_[c].outcomes;
    REQUIRE(!outs.empty());
    for (const StrideOutcome& b : outs) {
      const StrideOutcome s = stride(q, o);
      INFO("chain " << c << ", stride " << strides);
      CHECK(b.feasible == s.feasible);
      CHECK(b.steps == s.steps);
      CHECK(same_bits(b.next.height, s.next.height));
      CHECK(same_bits(b.next.speed, s.next.speed));
      ++strides;
      feasible += s.feasible;
      q.energy = q.m * (q.g * s.next.height + 0.5 * s.next.speed * s.next.speed);
      q.apex_height = s.next.height;
    }
  }
  CHECK(feasible > 10);          // most chains run
  CHECK(feasible < strides);     // and some strides fail: both kinds compared
}

TEST_CASE("the batched atlas search gives the scalar search's bits, cell by cell", "[fixedpoints][batch]") {
  const RunOptions o;
  const FixedPointOptions f;
  const std::vector<ModelParams> cells = mixed_cells();
  ListQueue batched(cells, 3), scalar(cells, 1);
  find_fixed_points(o, f, batched, true);
  find_fixed_points(o, f, scalar, false);
  REQUIRE(batched.delivered == cells.size() * 3);
  REQUIRE(scalar.delivered == cells.size());
  std::size_t points = 0, two_d = 0;
  for (std::size_t i = 0; i < batched.out.size(); ++i) {
    INFO("cell " << i % cells.size() << " copy " << i / cells.size());
    const FixedPointResult &bb = batched.out[i], &ss = scalar.out[i % cells.size()];
    INFO("steps " << bb.steps << " vs " << ss.steps << ", found " << bb.found << " vs " << ss.found << ", y "
                  << (bb.points.empty() ? -1.0 : bb.points[0].apex_height) << " vs "
                  << (ss.points.empty() ? -1.0 : ss.points[0].apex_height));
    CHECK(same_result(bb, ss));
    points += batched.out[i].points.size();
    two_d += batched.out[i].two_dimensional;
  }
  CHECK(points >= 3 * 5);  // the cells hold fixed points on both maps
  CHECK(two_d == 3 * 3);
  // The single-cell entry point is the same search.
  for (std::size_t c = 0; c < cells.size(); ++c) CHECK(same_result(find_fixed_points(cells[c], o, f), scalar.out[c]));
}
