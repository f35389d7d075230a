#pragma once
/// @file stance.hpp
/// Stance dynamics of the SLIP (docs/model.md, "Stance"), templated on the scalar/lane type T
/// (double, or Eigen::Array<double, W, 1>). Positions are relative to the foot.

#include <cmath>
#if defined(__AVX__)
#include <immintrin.h>
#endif
#include <type_traits>

#include "slipsweep/model.hpp"
#include "slipsweep/rk4.hpp"

namespace slipsweep {

/// a b + c with one rounding (std::fma): the one multiply-add of both engines. Written
/// explicitly, not left to the compiler's contraction (-ffp-contract=off), so that the scalar
/// and the lane code round alike.
SLIPSWEEP_INLINE double fused(double a, double b, double c) { return std::fma(a, b, c); }
/// c - a b with one rounding: fused(-a, b, c) (negating a is exact). With c = -0.0 it is
/// -(a b), the same bits as neg(mul(a, b)) for every non-NaN result (round(-x) = -round(x),
/// and x + (-0) = x also for x = +0), in one operation instead of two.
SLIPSWEEP_INLINE double fused_neg(double a, double b, double c) { return std::fma(-a, b, c); }

namespace detail {
/// r = a b + c lane by lane, rounded once: with the target's FMA instructions (what std::fma
/// computes), else std::fma per lane (the loop GCC does not always vectorize, hence the
/// intrinsics).
/// With Negate, r = c - a b (fnmadd), rounded once.
template <int N, bool Negate = false>
SLIPSWEEP_INLINE void fused_lanes(const double* a, bool a_scalar, const double* b, const double* c, bool c_scalar,
                                  double* r) {
#if defined(__AVX512F__)
  if constexpr (N % 8 == 0) {
    const __m512d va = _mm512_set1_pd(*a), vc = _mm512_set1_pd(*c);
    for (int i = 0; i < N; i += 8) {
      const __m512d x = a_scalar ? va : _mm512_loadu_pd(a + i), y = _mm512_loadu_pd(b + i),
                    z = c_scalar ? vc : _mm512_loadu_pd(c + i);
      _mm512_storeu_pd(r + i, Negate ? _mm512_fnmadd_pd(x, y, z) : _mm512_fmadd_pd(x, y, z));
    }
    return;
  }
#endif
#if defined(__FMA__) && defined(__AVX__)
  if constexpr (N % 4 == 0) {
    const __m256d va = _mm256_set1_pd(*a), vc = _mm256_set1_pd(*c);
    for (int i = 0; i < N; i += 4) {
      const __m256d x = a_scalar ? va : _mm256_loadu_pd(a + i), y = _mm256_loadu_pd(b + i),
                    z = c_scalar ? vc : _mm256_loadu_pd(c + i);
      _mm256_storeu_pd(r + i, Negate ? _mm256_fnmadd_pd(x, y, z) : _mm256_fmadd_pd(x, y, z));
    }
    return;
  }
#endif
  for (int i = 0; i < N; ++i) {
    const double x = a[a_scalar ? 0 : i];
    r[i] = std::fma(Negate ? -x : x, b[i], c[c_scalar ? 0 : i]);
  }
}
}  // namespace detail

/// Lane-wise fused multiply-add of fixed-size Eigen arrays; a or c may be one double for
/// every lane.
template <class T>
  requires(!std::is_same_v<T, double>)
SLIPSWEEP_INLINE T fused(const T& a, const T& b, const T& c) {
  T r;
  detail::fused_lanes<T::SizeAtCompileTime>(a.data(), false, b.data(), c.data(), false, r.data());
  return r;
}
template <class T>
  requires(!std::is_same_v<T, double>)
SLIPSWEEP_INLINE T fused(double a, const T& b, const T& c) {
  T r;
  detail::fused_lanes<T::SizeAtCompileTime>(&a, true, b.data(), c.data(), false, r.data());
  return r;
}
template <class T>
  requires(!std::is_same_v<T, double>)
SLIPSWEEP_INLINE T fused(const T& a, const T& b, double c) {
  T r;
  detail::fused_lanes<T::SizeAtCompileTime>(a.data(), false, b.data(), &c, true, r.data());
  return r;
}

/// Lane-wise fused_neg (c - a b, one rounding); c may be one double for every lane.
template <class T>
  requires(!std::is_same_v<T, double>)
SLIPSWEEP_INLINE T fused_neg(const T& a, const T& b, const T& c) {
  T r;
  detail::fused_lanes<T::SizeAtCompileTime, true>(a.data(), false, b.data(), c.data(), false, r.data());
  return r;
}
template <class T>
  requires(!std::is_same_v<T, double>)
SLIPSWEEP_INLINE T fused_neg(const T& a, const T& b, double c) {
  T r;
  detail::fused_lanes<T::SizeAtCompileTime, true>(a.data(), false, b.data(), &c, true, r.data());
  return r;
}

/// a b, a + b and -a, the same IEEE operations as on doubles, on whole registers: Eigen's
/// expression constructors for these were left out of line on 8-lane arrays (callgrind: a
/// call per product, 16% of the batch engine's instructions), and plain loops were left
/// partly scalar by GCC 12.
SLIPSWEEP_INLINE double mul(double a, double b) { return a * b; }
SLIPSWEEP_INLINE double add(double a, double b) { return a + b; }
SLIPSWEEP_INLINE double neg(double a) { return -a; }

namespace detail {
enum class LaneOp { mul, add, neg };
/// r = a op b lane by lane (b unused for neg); a may be one double for every lane.
template <LaneOp Op, int N>
SLIPSWEEP_INLINE void lanes_op(const double* a, bool a_scalar, const double* b, double* r) {
#if defined(__AVX512F__)
  if constexpr (N % 8 == 0) {
    const __m512d va = _mm512_set1_pd(*a), sign = _mm512_set1_pd(-0.0);
    for (int i = 0; i < N; i += 8) {
      const __m512d x = a_scalar ? va : _mm512_loadu_pd(a + i);
      if constexpr (Op == LaneOp::mul) _mm512_storeu_pd(r + i, _mm512_mul_pd(x, _mm512_loadu_pd(b + i)));
      if constexpr (Op == LaneOp::add) _mm512_storeu_pd(r + i, _mm512_add_pd(x, _mm512_loadu_pd(b + i)));
      if constexpr (Op == LaneOp::neg)
        _mm512_storeu_pd(r + i, _mm512_castsi512_pd(_mm512_xor_si512(_mm512_castpd_si512(x), _mm512_castpd_si512(sign))));
    }
    return;
  }
#endif
#if defined(__AVX__)
  if constexpr (N % 4 == 0) {
    const __m256d va = _mm256_set1_pd(*a), sign = _mm256_set1_pd(-0.0);
    for (int i = 0; i < N; i += 4) {
      const __m256d x = a_scalar ? va : _mm256_loadu_pd(a + i);
      if constexpr (Op == LaneOp::mul) _mm256_storeu_pd(r + i, _mm256_mul_pd(x, _mm256_loadu_pd(b + i)));
      if constexpr (Op == LaneOp::add) _mm256_storeu_pd(r + i, _mm256_add_pd(x, _mm256_loadu_pd(b + i)));
      if constexpr (Op == LaneOp::neg) _mm256_storeu_pd(r + i, _mm256_xor_pd(x, sign));
    }
    return;
  }
#endif
  for (int i = 0; i < N; ++i) {
    const double x = a[a_scalar ? 0 : i];
    r[i] = Op == LaneOp::mul ? x * b[i] : Op == LaneOp::add ? x + b[i] : -x;
  }
}
}  // namespace detail

template <class T>
  requires(!std::is_same_v<T, double>)
SLIPSWEEP_INLINE T mul(const T& a, const T& b) {
  T r;
  detail::lanes_op<detail::LaneOp::mul, T::SizeAtCompileTime>(a.data(), false, b.data(), r.data());
  return r;
}
template <class T>
  requires(!std::is_same_v<T, double>)
SLIPSWEEP_INLINE T mul(double a, const T& b) {
  T r;
  detail::lanes_op<detail::LaneOp::mul, T::SizeAtCompileTime>(&a, true, b.data(), r.data());
  return r;
}
template <class T>
  requires(!std::is_same_v<T, double>)
SLIPSWEEP_INLINE T add(const T& a, const T& b) {
  T r;
  detail::lanes_op<detail::LaneOp::add, T::SizeAtCompileTime>(a.data(), false, b.data(), r.data());
  return r;
}
template <class T>
  requires(!std::is_same_v<T, double>)
SLIPSWEEP_INLINE T neg(const T& a) {
  T r;
  detail::lanes_op<detail::LaneOp::neg, T::SizeAtCompileTime>(a.data(), false, a.data(), r.data());
  return r;
}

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
    return {add(a.x, b.x), add(a.y, b.y), add(a.vx, b.vx), add(a.vy, b.vy), add(a.u, b.u)};
  }
  SLIPSWEEP_INLINE friend StanceState operator*(double h, const StanceState& a) {
    return {mul(h, a.x), mul(h, a.y), mul(h, a.vx), mul(h, a.vy), mul(h, a.u)};
  }
  /// One step length per lane.
  SLIPSWEEP_INLINE friend StanceState operator*(const T& h, const StanceState& a)
    requires(!std::is_same_v<T, double>)
  {
    return {mul(h, a.x), mul(h, a.y), mul(h, a.vx), mul(h, a.vy), mul(h, a.u)};
  }
  /// y + h k with one rounding per component (the RK4 stages and combination, rk4.hpp).
  template <class Step>
  SLIPSWEEP_INLINE friend StanceState mul_add(const Step& h, const StanceState& k, const StanceState& y) {
    return {fused(h, k.x, y.x), fused(h, k.y, y.y), fused(h, k.vx, y.vx), fused(h, k.vy, y.vy),
            fused(h, k.u, y.u)};
  }
};

/// x' + y + vx + vy + u: not finite when any component is not (both engines' NaN check).
template <class T>
SLIPSWEEP_INLINE T component_sum(const StanceState<T>& s) {
  return add(add(add(add(s.x, s.y), s.vx), s.vy), s.u);
}

/// The stance state at a position and velocity, with u = 1/sqrt(x'^2 + y^2).
inline StanceState<double> stance_state(double x, double y, double vx, double vy) {
  return {x, y, vx, vy, 1.0 / std::sqrt(x * x + y * y)};
}

/// Leg length sqrt(x'^2 + y^2) [m] of a stance state (from the position, not from u).
inline double leg_length(const StanceState<double>& s) { return std::sqrt(s.x * s.x + s.y * s.y); }

/// Squared leg length x'^2 + y^2 [m^2] from the position, rounded alike in both engines (the
/// gait quantities track its minimum over a stance).
template <class T>
SLIPSWEEP_INLINE T leg_length_sq(const StanceState<T>& s) {
  return fused(s.x, s.x, mul(s.y, s.y));
}

/// The per-run constants of the stance equations, the one list of StanceCoeffs' members:
/// X(member, value from the ModelParams p, doc). The struct, stance_coeffs() and the batch
/// engine's per-lane copies (batch.hpp, batch.cpp) all expand it.
#define SLIPSWEEP_STANCE_COEFFS(X)              \
  X(inv_m, 1.0 / p.m, "1/m [1/kg]")             \
  X(k, p.k, "leg stiffness [N/m]")              \
  X(c, p.c, "leg damper [N s/m]")               \
  X(tau, p.tau, "hip torque [N m]")             \
  X(l0, p.l0, "leg rest length [m]")            \
  X(g, p.g, "gravity [m/s^2]")                  \
  X(k_m, p.k / p.m, "k/m [1/s^2]")              \
  X(c_m, p.c / p.m, "c/m [1/s]")                \
  X(tau_m, p.tau / p.m, "tau/m [m^2/s^2]")     \
  X(minus_c, -p.c, "-c [N s/m]")                \
  X(minus_c_m, -(p.c / p.m), "-c/m [1/s]")      \
  X(minus_g, -p.g, "-g [m/s^2]")

/// Per-run constants of the stance equations (one value per lane for T = lane type).
template <class T>
struct StanceCoeffs {
#define SLIPSWEEP_COEFF_MEMBER(name, value, doc) T name;  ///< doc
  SLIPSWEEP_STANCE_COEFFS(SLIPSWEEP_COEFF_MEMBER)
#undef SLIPSWEEP_COEFF_MEMBER
};

inline StanceCoeffs<double> stance_coeffs(const ModelParams& p) {
  StanceCoeffs<double> c;
#define SLIPSWEEP_COEFF_SET(name, value, doc) c.name = value;
  SLIPSWEEP_STANCE_COEFFS(SLIPSWEEP_COEFF_SET)
#undef SLIPSWEEP_COEFF_SET
  return c;
}

/// The one definition of the passive (conservative) model: no leg damper and no hip torque,
/// c = tau = 0. Takes ModelParams or StanceCoeffs<double>. For it stance_rhs_passive gives the
/// same bits as stance_rhs, the peak force is the spring's, and the apex map is 1-D (P_E).
template <class P>
inline bool is_passive(const P& p) {
  return p.c == 0.0 && p.tau == 0.0;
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
  const T u2 = mul(s.u, s.u);
  const T y_vy = mul(s.y, s.vy);
  const T dot = fused(s.x, s.vx, y_vy);  // x' vx + y vy = l ldot
  const T minus_c_dot = mul(p.minus_c, dot);
  const T spring = mul(p.k, fused(p.l0, s.u, -1.0));    // k (l0/l - 1) [N/m]
  const T axial_per_l = fused(minus_c_dot, u2, spring);  // F/l [N/m]
  const T torque_per_l2 = mul(p.tau, u2);                // tau/l^2 [N/m]
  const T torque_x = mul(torque_per_l2, s.y), minus_torque_y = fused_neg(torque_per_l2, s.x, -0.0);
  return {fused(axial_per_l, s.x, torque_x), fused(axial_per_l, s.y, minus_torque_y)};
}

/// Squared magnitude |GRF|^2 [N^2] of the ground reaction force (the gait quantities track its
/// maximum over a stance of a damped or torqued cell).
template <class T>
SLIPSWEEP_INLINE T ground_reaction_sq(const StanceCoeffs<T>& p, const StanceState<T>& s) {
  const GroundReaction<T> f = ground_reaction(p, s);
  return fused(f.x, f.x, mul(f.y, f.y));
}

/// Vertical ground reaction force [N], the liftoff predicate's quantity.
template <class T>
SLIPSWEEP_INLINE T ground_reaction_y(const StanceCoeffs<T>& p, const StanceState<T>& s) {
  return ground_reaction(p, s).y;
}

/// Time derivative of the stance state (docs/model.md, "Stance"), per unit mass:
///   x'' = fx' + t y,   y'' = f y - t x' - g,   u' = -(x' vx + y vy) u^3,
/// with f = F/(l m) = k/m (l0 u - 1) - c/m (x' vx + y vy) u^2 and t = tau/(l^2 m) = tau/m u^2.
/// Written so that with c = tau = 0 every operation of the damper and torque terms is exact
/// (a product with 0 added to a rounded value), which makes it bit-identical to
/// stance_rhs_passive.
template <class T>
SLIPSWEEP_INLINE StanceState<T> stance_rhs(const StanceCoeffs<T>& p, const StanceState<T>& s) {
  const T u2 = mul(s.u, s.u);
  const T y_vy = mul(s.y, s.vy);
  const T dot = fused(s.x, s.vx, y_vy);  // x' vx + y vy = l ldot
  const T spring = mul(p.k_m, fused(p.l0, s.u, -1.0));  // k/m (l0 u - 1) [1/s^2]
  StanceState<T> r;
  r.u = fused_neg(mul(dot, u2), s.u, -0.0);  // u' = -(dot u^2) u
  const T minus_c_dot = mul(p.minus_c_m, dot);
  const T f = fused(minus_c_dot, u2, spring);        // F/(l m) [1/s^2]
  const T t = mul(p.tau_m, u2);                      // tau/(l^2 m) [1/s^2]
  r.x = s.vx;
  r.y = s.vy;
  r.vx = fused(f, s.x, mul(t, s.y));
  r.vy = fused(f, s.y, fused_neg(t, s.x, p.minus_g));
  return r;
}

/// stance_rhs for c = tau = 0 (fewer operations, the same bits):
///   x'' = f x',  y'' = f y - g,  f = k/m (l0 u - 1),  u' = -(x' vx + y vy) u^3.
template <class T>
SLIPSWEEP_INLINE StanceState<T> stance_rhs_passive(const StanceCoeffs<T>& p, const StanceState<T>& s) {
  const T u2 = mul(s.u, s.u);
  const T y_vy = mul(s.y, s.vy);
  const T dot = fused(s.x, s.vx, y_vy);
  const T f = mul(p.k_m, fused(p.l0, s.u, -1.0));
  return {s.vx, s.vy, mul(f, s.x), fused(f, s.y, p.minus_g), fused_neg(mul(dot, u2), s.u, -0.0)};
}

/// stance_rhs and ground_reaction_y of one state (the batch engine evaluates both at every
/// step end): the same values, bit for bit, as the two separate calls.
template <class T>
struct RhsAndReaction {
  StanceState<T> rhs;
  T ground_reaction_y;  ///< [N]
};

template <bool Passive, class T>
SLIPSWEEP_INLINE RhsAndReaction<T> stance_rhs_and_reaction(const StanceCoeffs<T>& p, const StanceState<T>& s) {
  if constexpr (Passive) {
    // ground_reaction_y with c = tau = 0 (the same bits): k (l0 u - 1) y.
    const T spring = mul(p.k, fused(p.l0, s.u, -1.0));
    return {stance_rhs_passive(p, s), mul(spring, s.y)};
  } else {
    return {stance_rhs(p, s), ground_reaction_y(p, s)};
  }
}

/// Mechanical energy m |v|^2/2 + m g y + k (l - l0)^2/2 [J] (scalar only).
inline double mechanical_energy(const ModelParams& p, const StanceState<double>& s) {
  const double l = leg_length(s);
  return 0.5 * p.m * (s.vx * s.vx + s.vy * s.vy) + p.m * p.g * s.y + 0.5 * p.k * (l - p.l0) * (l - p.l0);
}

}  // namespace slipsweep
