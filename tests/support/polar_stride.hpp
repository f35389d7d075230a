#pragma once
// An independent stride of the SLIP model for the fixed-point tests: the stance integrated in
// polar coordinates (leg length r, leg angle theta) by RK4 at dt = 1e-5 s (10x smaller than the
// default), with its own event location (bisection to 1e-15 s on the vertical force).

#include <cmath>

#include "slipsweep/model.hpp"

namespace slipsweep::test {

/// Polar stance state: leg length r, angle theta from vertical (foot ahead: x' = -r sin theta).
struct Polar {
  double r, th, rd, thd;
  friend Polar operator+(const Polar& a, const Polar& b) { return {a.r + b.r, a.th + b.th, a.rd + b.rd, a.thd + b.thd}; }
  friend Polar operator*(double h, const Polar& a) { return {h * a.r, h * a.th, h * a.rd, h * a.thd}; }
};

/// Radial: r'' = r th'^2 + F/m - g cos th, F = k (l0 - r) - c r';
/// angular: r th'' = -2 r' th' + g sin th - tau/(m r) (the torque pushes the body forward).
inline Polar polar_rhs(const ModelParams& p, const Polar& s) {
  const double F = p.k * (p.l0 - s.r) - p.c * s.rd;
  return {s.rd, s.thd, s.r * s.thd * s.thd + F / p.m - p.g * std::cos(s.th),
          (-2.0 * s.rd * s.thd + p.g * std::sin(s.th) - p.tau / (p.m * s.r)) / s.r};
}

/// Vertical ground reaction F cos th + (tau/r) sin th [N].
inline double polar_grf_y(const ModelParams& p, const Polar& s) {
  const double F = p.k * (p.l0 - s.r) - p.c * s.rd;
  return F * std::cos(s.th) + p.tau / s.r * std::sin(s.th);
}

inline Polar rk4(const ModelParams& p, const Polar& s, double h) {
  const Polar k1 = polar_rhs(p, s);
  const Polar k2 = polar_rhs(p, s + (0.5 * h) * k1);
  const Polar k3 = polar_rhs(p, s + (0.5 * h) * k2);
  const Polar k4 = polar_rhs(p, s + h * k3);
  return s + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
}

/// One stride from the apex (y, vx): the next apex, or false (no liftoff / invalid apex).
inline bool reference_stride(const ModelParams& p, double y, double vx, double& y_next, double& vx_next) {
  constexpr double dt = 1e-5;
  const double th0 = p.gamma_td, y_td = p.l0 * std::cos(th0);
  if (y <= y_td || vx <= 0) return false;
  const double vy = -std::sqrt(2.0 * p.g * (y - y_td));
  // velocity in the polar basis: e_r = (-sin, cos), e_th = (-cos, -sin)
  Polar s{p.l0, th0, -vx * std::sin(th0) + vy * std::cos(th0), (-vx * std::cos(th0) - vy * std::sin(th0)) / p.l0};
  bool loaded = polar_grf_y(p, s) > 0;
  for (int n = 0; n < 2000000; ++n) {
    const Polar next = rk4(p, s, dt);
    if (next.r * std::cos(next.th) <= 0) return false;
    const double f = polar_grf_y(p, next);
    if (loaded && f <= 0) {
      // bisection of the sub-step where the vertical force crosses zero
      double lo = 0, hi = dt;
      Polar at = next;
      while (hi - lo > 1e-15) {
        const double mid = 0.5 * (lo + hi);
        const Polar t = rk4(p, s, mid);
        if (polar_grf_y(p, t) <= 0) hi = mid, at = t;
        else lo = mid;
      }
      const double yl = at.r * std::cos(at.th);
      const double vxl = -at.rd * std::sin(at.th) - at.r * at.thd * std::cos(at.th);
      const double vyl = at.rd * std::cos(at.th) - at.r * at.thd * std::sin(at.th);
      y_next = yl + vyl * vyl / (2.0 * p.g);
      vx_next = vxl;
      return y_next > y_td && vx_next > 0;
    }
    loaded = loaded || f > 0;
    s = next;
  }
  return false;
}

inline double speed_at(const ModelParams& p, double y) { return std::sqrt(2.0 * (p.energy / p.m - p.g * y)); }

/// P_E(y) - y of the reference (NaN when the stride is not feasible).
inline double polar_residual(const ModelParams& p, double y) {
  double yn = 0, vn = 0;
  return reference_stride(p, y, speed_at(p, y), yn, vn) ? yn - y : std::nan("");
}

}  // namespace slipsweep::test
