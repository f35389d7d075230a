#pragma once
/// @file rk4.hpp
/// Classic fixed-step RK4, written once for any state type with `State + State` and
/// `Step * State` (a struct of doubles, or of Eigen arrays holding W lanes; the step is a
/// double, or one step length per lane).

/// Force inlining of the small numerical kernels: GCC otherwise keeps stance_rhs out of
/// line for the lane type, and every RK4 stage then goes through memory.
#define SLIPSWEEP_INLINE [[gnu::always_inline]] inline

namespace slipsweep {

/// y + h k: the default for state types without their own `mul_add` (found by argument-
/// dependent lookup; stance.hpp's StanceState has one that rounds once per component).
template <class Step, class State>
SLIPSWEEP_INLINE State mul_add(const Step& h, const State& k, const State& y) {
  return y + h * k;
}

/// One RK4 step of length h for dy/dt = f(y) (autonomous), given k1 = f(y) (engines that
/// already evaluated f at y reuse it).
template <class State, class Rhs, class Step = double>
SLIPSWEEP_INLINE State rk4_step_from_k1(const Rhs& f, const State& y, const State& k1, const Step& h) {
  const Step half = 0.5 * h;
  const Step sixth = h / 6.0;
  const State k2 = f(mul_add(half, k1, y));  // k2 = f(y_n + h/2 k1)
  const State k3 = f(mul_add(half, k2, y));  // k3 = f(y_n + h/2 k2)
  const State k4 = f(mul_add(h, k3, y));     // k4 = f(y_n + h k3)
  // y_{n+1} = y_n + h/6 (k1 + 2 k2 + 2 k3 + k4); 2 k is exact, so each fused 2 k + s rounds
  // like the sum it replaces.
  const State sum = mul_add(2.0, k3, mul_add(2.0, k2, k1)) + k4;
  return mul_add(sixth, sum, y);
}

/// One RK4 step of length h for dy/dt = f(y) (autonomous).
template <class State, class Rhs, class Step = double>
SLIPSWEEP_INLINE State rk4_step(const Rhs& f, const State& y, const Step& h) {
  return rk4_step_from_k1(f, y, f(y), h);  // k1 = f(y_n)
}

}  // namespace slipsweep
