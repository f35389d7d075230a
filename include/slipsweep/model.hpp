#pragma once
/// @file model.hpp
/// The SLIP model's parameters and the run options, as plain data with validation
/// (conventions: ../shared/MODEL.md). No JSON, no HDF5 here.

#include <array>
#include <cstdint>
#include <numbers>
#include <stdexcept>
#include <string>
#include <string_view>

namespace slipsweep {

/// Bad input (a JSON file, a command-line value, a parameter): exit code 2.
struct InputError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// Physical parameters of one run. Defaults are the passive Seyfarth (2002) example.
struct ModelParams {
  double m = 80.0;              ///< body mass [kg], > 0
  double l0 = 1.0;              ///< leg rest length [m], > 0
  double g = 9.81;              ///< gravity [m/s^2], > 0
  double k = 20000.0;           ///< leg stiffness [N/m], > 0
  double c = 0.0;               ///< leg damper [N s/m], >= 0
  double tau = 0.0;             ///< constant hip torque in stance [N m]; > 0 pushes forward
  double gamma_td = 22.0 * std::numbers::pi / 180.0;  ///< touchdown angle from vertical [rad], |.| < pi/2
  double energy = 1860.0;       ///< system energy at the start apex [J]
  double apex_height = 1.0;     ///< height of the start apex [m]
};

/// The parameters by name, as sweeps and files name them.
enum class Param : std::uint8_t { m, l0, g, k, c, tau, gamma_td, energy, apex_height };

/// One row of the parameter table (MODEL.md, "Parameters").
struct ParamInfo {
  Param param;
  std::string_view name;       ///< JSON / HDF5 name
  std::string_view units;      ///< UDUNITS string
  std::string_view long_name;  ///< meaning, for plots
};

inline constexpr std::array<ParamInfo, 9> kParams{{
    {Param::m, "m", "kg", "body mass"},
    {Param::l0, "l0", "m", "leg rest length"},
    {Param::g, "g", "m s-2", "gravitational acceleration"},
    {Param::k, "k", "N m-1", "leg stiffness"},
    {Param::c, "c", "N s m-1", "leg damping coefficient"},
    {Param::tau, "tau", "N m", "hip torque during stance"},
    {Param::gamma_td, "gamma_td", "rad", "touchdown leg angle from vertical"},
    {Param::energy, "energy", "J", "system energy"},
    {Param::apex_height, "apex_height", "m", "start apex height"},
}};

/// Mutable access to one parameter.
double& param_ref(ModelParams& p, Param which);
/// Read one parameter.
double param_value(const ModelParams& p, Param which);
/// The table row of a parameter.
const ParamInfo& param_info(Param which);

/// Fixed-step RK4 and event location in stance.
struct IntegratorOptions {
  double dt = 1e-4;          ///< RK4 step [s], > 0
  double event_tol = 1e-12;  ///< width of the bisection bracket at an event [s], > 0 and < dt
  /// A stance longer than this many spring half-periods pi sqrt(m/k) ends the run as
  /// diverging/stance_timeout (an undamped stance lasts less than about one).
  double stance_timeout_periods = 10.0;
};

/// Outcome classification.
struct ClassifyOptions {
  std::uint32_t max_strides = 100;  ///< apexes after the start before diverging/budget, >= 1
  std::uint32_t max_period = 8;     ///< largest period looked for, 1..64 (kMaxPeriodLimit)
  double periodic_tol = 1e-9;       ///< apex match tolerance (dy/l0 and dvx/sqrt(g l0)), >= 0
  double max_apex_height = 10.0;    ///< apex above this many l0 is diverging/unbounded, > 0
};

struct RunOptions {
  IntegratorOptions integrator;
  ClassifyOptions classify;
};

/// Throws InputError naming the first bad value ("k = -3: must be > 0").
void validate(const ModelParams& p);
/// Throws InputError naming the first bad option.
void validate(const RunOptions& o);

/// Forward speed at the start apex, sqrt(2 (E/m - g y0)) [m/s]; NaN when E < m g y0.
double start_speed(const ModelParams& p);

}  // namespace slipsweep
