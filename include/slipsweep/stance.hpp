#pragma once
/// @file stance.hpp
/// Stance dynamics of the SLIP (MODEL.md, "Stance"), templated on the scalar/lane type T
/// (double, or Eigen::Array<double, W, 1>). Positions are relative to the foot.

#include <cmath>
#include <type_traits>

#include "slipsweep/model.hpp"
#include "slipsweep/rk4.hpp"

namespace slipsweep {

/// Body state in stance, horizontal position measured from the foot.
template <class T>
struct StanceState {
  T x;   ///< x' = x - x_foot [m]
  T y;   ///< height [m]
  T vx;  ///< forward velocity [m/s]
  T vy;  ///< vertical velocity [m/s]

  SLIPSWEEP_INLINE friend StanceState operator+(const StanceState& a, const StanceState& b) {
    return {a.x + b.x, a.y + b.y, a.vx + b.vx, a.vy + b.vy};
  }
  SLIPSWEEP_INLINE friend StanceState operator*(double h, const StanceState& a) {
    return {h * a.x, h * a.y, h * a.vx, h * a.vy};
  }
  /// One step length per lane.
  SLIPSWEEP_INLINE friend StanceState operator*(const T& h, const StanceState& a)
    requires(!std::is_same_v<T, double>)
  {
    return {h * a.x, h * a.y, h * a.vx, h * a.vy};
  }
};

/// Per-run constants of the stance equations (one value per lane for T = lane type).
template <class T>
struct StanceCoeffs {
  T inv_m;  ///< 1/m [1/kg]
  T k;      ///< leg stiffness [N/m]
  T c;      ///< leg damper [N s/m]
  T tau;    ///< hip torque [N m]
  T l0;     ///< leg rest length [m]
  T g;      ///< gravity [m/s^2]
};

inline StanceCoeffs<double> stance_coeffs(const ModelParams& p) {
  return {1.0 / p.m, p.k, p.c, p.tau, p.l0, p.g};
}

/// Axial leg force F = k (l0 - l) - c ldot [N] (positive pushes the body away from the foot)
/// and the pieces the equations of motion reuse.
template <class T>
struct LegForce {
  T inv_l;   ///< 1/l [1/m]
  T inv_l2;  ///< 1/l^2 [1/m^2]
  T F;       ///< axial force [N]
};

template <class T>
SLIPSWEEP_INLINE LegForce<T> leg_force(const StanceCoeffs<T>& p, const StanceState<T>& s) {
  using std::sqrt;
  const T l2 = s.x * s.x + s.y * s.y;           // l^2 = x'^2 + y^2
  const T l = sqrt(l2);
  const T inv_l = 1.0 / l;
  const T ldot = (s.x * s.vx + s.y * s.vy) * inv_l;  // ldot = (x' vx + y vy)/l
  return {inv_l, inv_l * inv_l, p.k * (p.l0 - l) - p.c * ldot};
}

/// Vertical ground reaction force F y/l - tau x'/l^2 [N]. Liftoff is its crossing to <= 0.
template <class T>
SLIPSWEEP_INLINE T ground_reaction_y(const StanceCoeffs<T>& p, const StanceState<T>& s) {
  const LegForce<T> f = leg_force(p, s);
  return f.F * s.y * f.inv_l - p.tau * s.x * f.inv_l2;
}

/// ground_reaction_y * l^2 [N m^2]: the sign of the vertical ground reaction force without
/// its divisions, for the liftoff predicate:
///   F l = k (l0 - l) l - c (x' vx + y vy),   GRF_y l^2 = (F l) y - tau x'.
template <class T>
SLIPSWEEP_INLINE T liftoff_indicator(const StanceCoeffs<T>& p, const StanceState<T>& s) {
  using std::sqrt;
  const T l = sqrt(s.x * s.x + s.y * s.y);
  return (p.k * (p.l0 - l) * l - p.c * (s.x * s.vx + s.y * s.vy)) * s.y - p.tau * s.x;
}

/// Time derivative of the stance state:
///   m x'' = F x'/l + tau y/l^2,   m y'' = F y/l - tau x'/l^2 - m g.
template <class T>
SLIPSWEEP_INLINE StanceState<T> stance_rhs(const StanceCoeffs<T>& p, const StanceState<T>& s) {
  const LegForce<T> f = leg_force(p, s);
  const T ax = p.inv_m * (f.F * s.x * f.inv_l + p.tau * s.y * f.inv_l2);
  const T ay = p.inv_m * (f.F * s.y * f.inv_l - p.tau * s.x * f.inv_l2) - p.g;
  return {s.vx, s.vy, ax, ay};
}

/// stance_rhs and liftoff_indicator of one state, sharing l: the same values, bit for bit,
/// as the two calls (the batch engine evaluates both at every step end).
template <class T>
struct RhsAndIndicator {
  StanceState<T> rhs;
  T indicator;
};

template <class T>
SLIPSWEEP_INLINE RhsAndIndicator<T> stance_rhs_and_indicator(const StanceCoeffs<T>& p, const StanceState<T>& s) {
  using std::sqrt;
  const T l2 = s.x * s.x + s.y * s.y;
  const T l = sqrt(l2);
  const T inv_l = 1.0 / l;
  const T inv_l2 = inv_l * inv_l;
  const T dot = s.x * s.vx + s.y * s.vy;  // x' vx + y vy = l ldot
  const T F = p.k * (p.l0 - l) - p.c * (dot * inv_l);
  const T ax = p.inv_m * (F * s.x * inv_l + p.tau * s.y * inv_l2);
  const T ay = p.inv_m * (F * s.y * inv_l - p.tau * s.x * inv_l2) - p.g;
  return {{s.vx, s.vy, ax, ay}, (p.k * (p.l0 - l) * l - p.c * dot) * s.y - p.tau * s.x};
}

/// Mechanical energy m |v|^2/2 + m g y + k (l - l0)^2/2 [J] (scalar only).
inline double mechanical_energy(const ModelParams& p, const StanceState<double>& s) {
  const double l = std::sqrt(s.x * s.x + s.y * s.y);
  return 0.5 * p.m * (s.vx * s.vx + s.vy * s.vy) + p.m * p.g * s.y + 0.5 * p.k * (l - p.l0) * (l - p.l0);
}

}  // namespace slipsweep
