#pragma once
// Test systems with known answers, shared by the engine and batch tests.

#include <cmath>
#include <numbers>

#include "slipsweep/engine.hpp"

namespace slipsweep::test {

/// Vertical hopping (gamma_td = 0): stance is the 1-D oscillator m y'' = k (l0 - y) - m g,
/// entered at y = l0 with speed -v0. With u = y - y_eq (y_eq = l0 - m g / k),
/// u = A cos(w t + phi), A = sqrt(u0^2 + (v0/w)^2), u0 = m g / k, sin(phi) = v0/(w A):
/// liftoff at w t + phi = 2 pi - phi, with speed +v0 (energy).
struct VerticalHop {
  double m, k, g, l0, v0;
  double omega() const { return std::sqrt(k / m); }
  double stance_time() const {
    const double u0 = m * g / k, w = omega();
    const double phi = std::atan2(v0 / w, u0);
    return (2.0 * std::numbers::pi - 2.0 * phi) / w;
  }
};

/// Integrate one stance with the scalar engine; returns the kind and fills the event time.
inline StanceEndKind one_stance(const ModelParams& p, const IntegratorOptions& o, const StanceState<double>& td,
                                StanceState<double>& lo, double& t_end, std::uint64_t* steps_out = nullptr) {
  const StanceCoeffs<double> c = stance_coeffs(p);
  std::uint64_t steps = 0;
  t_end = 0.0;
  const bool loaded = ground_reaction_y(c, td) > 0.0;
  const auto kind = integrate_stance(c, td, loaded, o, 1u << 30, steps, lo,
                                     [&](double t, const StanceState<double>&) { t_end = t; });
  if (steps_out) *steps_out = steps;
  return kind;
}

/// Touchdown state for an apex (height, speed) in the stance frame.
inline StanceState<double> touchdown_from_apex(const ModelParams& p, double height, double speed) {
  const double y = touchdown_height(p);
  return stance_state(touchdown_offset(p), y, speed, -std::sqrt(2.0 * p.g * (height - y)));
}

/// Apex map at fixed system energy: the next apex height from an apex at `height` with the
/// forward speed that `p.energy` gives there. NaN when the stride does not lift off.
inline double apex_map(ModelParams p, const IntegratorOptions& o, double height) {
  p.apex_height = height;
  StanceState<double> lo{};
  double t = 0;
  if (one_stance(p, o, touchdown_from_apex(p, height, start_speed(p)), lo, t) != StanceEndKind::liftoff)
    return std::nan("");
  return apex_after_liftoff(lo, p.g).height;
}

/// Runs built to end for one reason each (default RunOptions), shared by the engine tests
/// (which check the reason) and the batch tests (lanes with very different lifetimes).
namespace cases {
constexpr double kDeg = std::numbers::pi / 180.0;
/// no_start: the energy is below m g y0, no start apex exists.
inline ModelParams energy_below_start() {
  ModelParams p;
  p.energy = p.m * p.g * p.apex_height * 0.99;
  return p;
}
/// flight_ground at the start: the start apex is below the touchdown height.
inline ModelParams apex_below_touchdown() {
  ModelParams p;
  p.apex_height = 0.99 * p.l0 * std::cos(p.gamma_td);
  return p;
}
/// backward at the start: all the energy is potential, no forward speed.
inline ModelParams no_forward_speed() {
  ModelParams p;
  p.energy = p.m * p.g * p.apex_height;
  return p;
}
/// flight_ground after a few strides: angle of attack 80 deg, the runner stumbles.
inline ModelParams steep_leg() {
  ModelParams p;
  p.gamma_td = 10 * kDeg;
  return p;
}
/// stance_ground: k l0 << m g, a vertical leg that cannot hold the body.
inline ModelParams soft_vertical_leg() {
  ModelParams p;
  p.gamma_td = 0.0;
  p.k = 50.0;
  p.apex_height = 1.2;
  p.energy = p.m * p.g * p.apex_height + 0.5 * p.m * 0.1 * 0.1;  // 0.1 m/s forward
  return p;
}
/// backward: a slow run (0.5 m/s) into a flat leg bounces back.
inline ModelParams slow_run() {
  ModelParams p;
  p.gamma_td = 20 * kDeg;
  p.apex_height = 1.2;
  p.energy = p.m * p.g * p.apex_height + 0.5 * p.m * 0.5 * 0.5;
  return p;
}
/// stance_timeout: a vertical leg at twice critical damping 2 sqrt(k m) settles.
inline ModelParams overdamped_vertical_leg() {
  ModelParams p;
  p.gamma_td = 0.0;
  p.c = 5000.0;
  p.apex_height = 1.05;
  p.energy = p.m * p.g * p.apex_height + 0.5 * p.m * 1e-12;  // 1e-6 m/s forward
  return p;
}
}  // namespace cases

/// Stance state augmented with the energy the damper dissipated, D = integral c ldot^2 dt:
/// a second implementation of the stance equations (polar forces written out separately).
struct DampedState {
  double x, y, vx, vy, dissipated;
  friend DampedState operator+(const DampedState& a, const DampedState& b) {
    return {a.x + b.x, a.y + b.y, a.vx + b.vx, a.vy + b.vy, a.dissipated + b.dissipated};
  }
  friend DampedState operator*(double h, const DampedState& a) {
    return {h * a.x, h * a.y, h * a.vx, h * a.vy, h * a.dissipated};
  }
};

inline DampedState damped_rhs(const ModelParams& p, const DampedState& s) {
  // Polar form: leg along e_l = (x, y)/l, tangential e_g = (y, -x)/l (increasing gamma = atan2(x, y)).
  const double l = std::hypot(s.x, s.y);
  const double el_x = s.x / l, el_y = s.y / l;
  const double eg_x = s.y / l, eg_y = -s.x / l;
  const double ldot = s.vx * el_x + s.vy * el_y;
  const double f_axial = p.k * (p.l0 - l) - p.c * ldot;
  const double f_tangential = p.tau / l;  // torque tau about the foot on the leg of length l
  const double ax = (f_axial * el_x + f_tangential * eg_x) / p.m;
  const double ay = (f_axial * el_y + f_tangential * eg_y) / p.m - p.g;
  return {s.vx, s.vy, ax, ay, p.c * ldot * ldot};
}

}  // namespace slipsweep::test
