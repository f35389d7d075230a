#pragma once
// A second, independent integrator of the conservative SLIP stance for reference values of
// stability boundaries: Dormand-Prince 5(4) with adaptive steps (relative and absolute
// tolerance 1e-13), the state in Cartesian coordinates of the foot frame, liftoff located by
// bisection on the length of a single Dormand-Prince step from the last accepted state to
// 1e-15 s (the leg is back at length l0; dp_stance, shared with dopri_slip2d.hpp), flight in
// closed form. Shares no code with the
// engine (fixed-step RK4 in (x', y, vx, vy, u) with its own event bisection).

#include <algorithm>
#include <array>
#include <cmath>

namespace slipsweep::test {

/// The conservative SLIP: m [kg], l0 [m], g [m/s^2], k [N/m], gamma_td [rad], E [J].
struct SlipSystem {
  double m, l0, g, k, gamma_td, energy;
};

using DpState = std::array<double, 4>;  // x, y (foot at the origin), vx, vy

inline DpState dp_rhs(const SlipSystem& s, const DpState& q) {
  const double r = std::hypot(q[0], q[1]);
  const double f = s.k * (s.l0 - r) / (s.m * r);  // spring acceleration per unit of position
  return {q[2], q[3], f * q[0], f * q[1] - s.g};
}

/// One Dormand-Prince step of length h of q' = rhs(q): the 5th-order solution and an error estimate.
template <class Rhs>
inline DpState dp_step_of(Rhs&& rhs, const DpState& y, double h, double& err) {
  static constexpr double a21 = 1.0 / 5, a31 = 3.0 / 40, a32 = 9.0 / 40, a41 = 44.0 / 45, a42 = -56.0 / 15,
                          a43 = 32.0 / 9, a51 = 19372.0 / 6561, a52 = -25360.0 / 2187, a53 = 64448.0 / 6561,
                          a54 = -212.0 / 729, a61 = 9017.0 / 3168, a62 = -355.0 / 33, a63 = 46732.0 / 5247,
                          a64 = 49.0 / 176, a65 = -5103.0 / 18656, b1 = 35.0 / 384, b3 = 500.0 / 1113,
                          b4 = 125.0 / 192, b5 = -2187.0 / 6784, b6 = 11.0 / 84, e1 = 71.0 / 57600,
                          e3 = -71.0 / 16695, e4 = 71.0 / 1920, e5 = -17253.0 / 339200, e6 = 22.0 / 525,
                          e7 = -1.0 / 40;
  const auto comb = [&](std::initializer_list<std::pair<double, const DpState*>> terms) {
    DpState out = y;
    for (const auto& [c, k] : terms)
      for (int i = 0; i < 4; ++i) out[i] += h * c * (*k)[i];
    return out;
  };
  const DpState k1 = rhs(y);
  const DpState k2 = rhs(comb({{a21, &k1}}));
  const DpState k3 = rhs(comb({{a31, &k1}, {a32, &k2}}));
  const DpState k4 = rhs(comb({{a41, &k1}, {a42, &k2}, {a43, &k3}}));
  const DpState k5 = rhs(comb({{a51, &k1}, {a52, &k2}, {a53, &k3}, {a54, &k4}}));
  const DpState k6 = rhs(comb({{a61, &k1}, {a62, &k2}, {a63, &k3}, {a64, &k4}, {a65, &k5}}));
  const DpState y5 = comb({{b1, &k1}, {b3, &k3}, {b4, &k4}, {b5, &k5}, {b6, &k6}});
  const DpState k7 = rhs(y5);
  err = 0;
  for (int i = 0; i < 4; ++i) {
    const double e = h * (e1 * k1[i] + e3 * k3[i] + e4 * k4[i] + e5 * k5[i] + e6 * k6[i] + e7 * k7[i]);
    const double sc = 1e-13 + 1e-13 * std::max(std::abs(y[i]), std::abs(y5[i]));
    err = std::max(err, std::abs(e) / sc);
  }
  return y5;
}

inline DpState dp_step(const SlipSystem& s, const DpState& y, double h, double& err) {
  return dp_step_of([&](const DpState& q) { return dp_rhs(s, q); }, y, h, err);
}

/// The stance from q by adaptive Dormand-Prince steps of q' = rhs(q) to its end: the first
/// accepted step after which ends(state) holds once the stance is armed (`armed` at the start,
/// or arms(state) after an accepted step), the end located by bisection on the length of a
/// single step from the last accepted state to 1e-15 s; the state there in `at`. False when the
/// body touches the ground (y <= 0) or the stance does not end within 1e6 steps. Both reference
/// maps (the conservative P_E here, the damped, torqued P of dopri_slip2d.hpp) use it.
template <class Rhs, class Arms, class Ends>
inline bool dp_stance(Rhs&& rhs, DpState q, bool armed, Arms&& arms, Ends&& ends, DpState& at) {
  double h = 1e-4;
  for (int n = 0; n < 1000000; ++n) {
    double err;
    const DpState next = dp_step_of(rhs, q, h, err);
    if (err > 1.0) {
      h *= std::max(0.2, 0.9 * std::pow(err, -0.2));
      continue;
    }
    if (next[1] <= 0) return false;
    if (armed && ends(next)) {
      double lo = 0, hi = h;
      at = next;
      while (hi - lo > 1e-15) {
        const double mid = 0.5 * (lo + hi);
        double e;
        const DpState t = dp_step_of(rhs, q, mid, e);
        if (ends(t)) hi = mid, at = t;
        else lo = mid;
      }
      return true;
    }
    armed = armed || arms(next);
    q = next;
    h *= std::min(5.0, 0.9 * std::pow(std::max(err, 1e-10), -0.2));
  }
  return false;
}

/// P_E(y) - y: one stride from the apex height y at the system's energy; NaN when the start is
/// not above touchdown height, the body touches the ground or the stance does not end.
/// Liftoff: the leg back at length l0 after it was compressed.
inline double dopri_residual(const SlipSystem& s, double y) {
  const double y_td = s.l0 * std::cos(s.gamma_td);
  const double vx2 = 2.0 * (s.energy / s.m - s.g * y);
  if (!(y > y_td) || !(vx2 > 0)) return std::nan("");
  const DpState q{-s.l0 * std::sin(s.gamma_td), y_td, std::sqrt(vx2), -std::sqrt(2.0 * s.g * (y - y_td))};
  const auto leg = [&](const DpState& z) { return std::hypot(z[0], z[1]) - s.l0; };
  const auto rhs = [&](const DpState& z) { return dp_rhs(s, z); };
  DpState at;
  if (!dp_stance(rhs, q, false, [&](const DpState& z) { return leg(z) < 0; },
                 [&](const DpState& z) { return leg(z) >= 0; }, at))
    return std::nan("");
  const double apex = at[1] + at[3] * at[3] / (2.0 * s.g);
  return at[2] > 0 ? apex - y : std::nan("");
}

}  // namespace slipsweep::test
