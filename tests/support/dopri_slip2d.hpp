#pragma once
// The reference integrator of dopri_slip.hpp for the damped, torqued stance (docs/model.md,
// "Stance" and "Liftoff"): F = k (l0 - l) - c ldot along the leg, the torque's tangential force
// tau / l, liftoff where the vertical ground reaction force F y/l - tau x'/l^2 falls to zero
// (dp_stance of dopri_slip.hpp: bisection on a single Dormand-Prince step's length to 1e-15 s). One stride of
// the 2-D apex map P(y, vx). Shares no code with the engine.

#include <array>
#include <cmath>

#include "dopri_slip.hpp"

namespace slipsweep::test {

/// m [kg], l0 [m], g [m/s^2], k [N/m], c [N s/m], tau [N m], gamma_td [rad].
struct SlipSystem2D {
  double m, l0, g, k, c, tau, gamma_td;
};

/// The stance forces at q (foot at the origin): the leg's axial force F [N] and the vertical GRF [N].
inline void dp_forces(const SlipSystem2D& s, const DpState& q, double& F, double& grf_y) {
  const double l = std::hypot(q[0], q[1]), ldot = (q[0] * q[2] + q[1] * q[3]) / l;
  F = s.k * (s.l0 - l) - s.c * ldot;
  grf_y = F * q[1] / l - s.tau * q[0] / (l * l);
}

inline DpState dp_rhs_2d(const SlipSystem2D& s, const DpState& q) {
  double F, gy;
  dp_forces(s, q, F, gy);
  const double l = std::hypot(q[0], q[1]), tl2 = s.tau / (l * l);
  return {q[2], q[3], (F * q[0] / l + tl2 * q[1]) / s.m, (F * q[1] / l - tl2 * q[0]) / s.m - s.g};
}

/// One stride of P from the apex (y, vx): the next apex in `next`, false when infeasible.
inline bool dopri_stride_2d(const SlipSystem2D& s, double y, double vx, std::array<double, 2>& next) {
  const double y_td = s.l0 * std::cos(s.gamma_td);
  if (!(y > y_td) || !(vx > 0)) return false;
  const auto rhs = [&](const DpState& q) { return dp_rhs_2d(s, q); };
  const auto grf = [&](const DpState& q) {
    double F, gy;
    dp_forces(s, q, F, gy);
    return gy;
  };
  const DpState q{-s.l0 * std::sin(s.gamma_td), y_td, vx, -std::sqrt(2.0 * s.g * (y - y_td))};
  DpState at;
  if (!dp_stance(rhs, q, grf(q) > 0, [&](const DpState& z) { return grf(z) > 0; },
                 [&](const DpState& z) { return grf(z) <= 0; }, at))
    return false;
  next = {at[1] + at[3] * at[3] / (2.0 * s.g), at[2]};
  return next[1] > 0 && next[0] > y_td;
}

}  // namespace slipsweep::test
