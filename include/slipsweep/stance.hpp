#pragma once
/// @file stance.hpp
/// Stance dynamics of the SLIP (docs/model.md, "Stance"), templated on the scalar/lane type T
/// (double, or Eigen::Array<double, W, 1>). Positions are relative to the foot.

#include <cmath>
#include <type_traits>

#include "slipsweep/model.hpp"
#include "slipsweep/rk4.hpp"

namespace slipsweep {

/// Body state in stance, horizontal position measured from the foot, augmented with the
/// inverse leg length u = 1/l. Carrying u as a state (u' = -(x' vx + y vy) u^3, exact for
/// u = 1/sqrt(x'^2 + y^2)) makes the stance equations polynomial: no square root and no
/// division per evaluation, which on SIMD lanes is the difference between a divider-bound and
/// a multiplier-bound step. u is set from the position at touchdown; its drift from 1/l is
/// the RK4 truncation error of one stance (measured in tests/test_engine.cpp).
template <class T>
struct StanceState {
  T x;   ///< x' = x - x_foot [m]
  T y;   ///< height [m]
  T vx;  ///< forward velocity [m/s]
  T vy;  ///< vertical velocity [m/s]
  T u;   ///< inverse leg length 1/l [1/m]

  SLIPSWEEP_INLINE friend StanceState operator+(const StanceState& a, const StanceState& b) {
    return {a.x + b.x, a.y + b.y, a.vx + b.vx, a.vy + b.vy, a.u + b.u};
  }
  SLIPSWEEP_INLINE friend StanceState operator*(double h, const StanceState& a) {
    return {h * a.x, h * a.y, h * a.vx, h * a.vy, h * a.u};
  }
  /// One step length per lane.
  SLIPSWEEP_INLINE friend StanceState operator*(const T& h, const StanceState& a)
    requires(!std::is_same_v<T, double>)
  {
    return {h * a.x, h * a.y, h * a.vx, h * a.vy, h * a.u};
  }
};

/// x' + y + vx + vy + u: not finite when any component is not (both engines' NaN check).
template <class T>
SLIPSWEEP_INLINE T component_sum(const StanceState<T>& s) {
  return s.x + s.y + s.vx + s.vy + s.u;
}

/// The stance state at a position and velocity, with u = 1/sqrt(x'^2 + y^2).
inline StanceState<double> stance_state(double x, double y, double vx, double vy) {
  return {x, y, vx, vy, 1.0 / std::sqrt(x * x + y * y)};
}

/// Leg length sqrt(x'^2 + y^2) [m] of a stance state (from the position, not from u).
inline double leg_length(const StanceState<double>& s) { return std::sqrt(s.x * s.x + s.y * s.y); }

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

/// Ground reaction force on the body [N]: the axial leg force F = k (l0 - l) - c ldot along
/// the leg plus the hip torque's tangential force tau/l, written with u = 1/l:
///   F/l = k (l0 u - 1) - c (x' vx + y vy) u^2,   tau/l^2 = tau u^2,
///   GRF_x = (F/l) x' + (tau/l^2) y,   GRF_y = (F/l) y - (tau/l^2) x'.
template <class T>
struct GroundReaction {
  T x;  ///< horizontal component [N]
  T y;  ///< vertical component [N]; liftoff is its crossing to <= 0
};

template <class T>
SLIPSWEEP_INLINE GroundReaction<T> ground_reaction(const StanceCoeffs<T>& p, const StanceState<T>& s) {
  const T u2 = s.u * s.u;
  const T dot = s.x * s.vx + s.y * s.vy;                      // x' vx + y vy = l ldot
  const T axial_per_l = p.k * (p.l0 * s.u - 1.0) - p.c * dot * u2;  // F/l [N/m]
  const T torque_per_l2 = p.tau * u2;                          // tau/l^2 [N/m]
  return {axial_per_l * s.x + torque_per_l2 * s.y, axial_per_l * s.y - torque_per_l2 * s.x};
}

/// Vertical ground reaction force [N], the liftoff predicate's quantity.
template <class T>
SLIPSWEEP_INLINE T ground_reaction_y(const StanceCoeffs<T>& p, const StanceState<T>& s) {
  return ground_reaction(p, s).y;
}

/// stance_rhs and ground_reaction_y of one state (the batch engine evaluates both at every
/// step end): the same values, bit for bit, as the two separate calls.
template <class T>
struct RhsAndReaction {
  StanceState<T> rhs;
  T ground_reaction_y;  ///< [N]
};

/// Time derivative of the stance state and the vertical ground reaction:
///   x'' = GRF_x/m,   y'' = GRF_y/m - g,   u' = -(x' vx + y vy) u^3.
template <class T>
SLIPSWEEP_INLINE RhsAndReaction<T> stance_rhs_and_reaction(const StanceCoeffs<T>& p, const StanceState<T>& s) {
  const GroundReaction<T> grf = ground_reaction(p, s);
  const T dot = s.x * s.vx + s.y * s.vy;  // the compiler shares dot and u^2 with ground_reaction
  return {{s.vx, s.vy, p.inv_m * grf.x, p.inv_m * grf.y - p.g, -(dot * (s.u * s.u)) * s.u}, grf.y};
}

/// Time derivative of the stance state (docs/model.md, "Stance"):
///   m x'' = F x'/l + tau y/l^2,   m y'' = F y/l - tau x'/l^2 - m g,   u' = -l ldot u^3.
template <class T>
SLIPSWEEP_INLINE StanceState<T> stance_rhs(const StanceCoeffs<T>& p, const StanceState<T>& s) {
  return stance_rhs_and_reaction(p, s).rhs;
}

/// Mechanical energy m |v|^2/2 + m g y + k (l - l0)^2/2 [J] (scalar only).
inline double mechanical_energy(const ModelParams& p, const StanceState<double>& s) {
  const double l = leg_length(s);
  return 0.5 * p.m * (s.vx * s.vx + s.vy * s.vy) + p.m * p.g * s.y + 0.5 * p.k * (l - p.l0) * (l - p.l0);
}

}  // namespace slipsweep
