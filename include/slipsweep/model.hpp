#pragma once
/// @file model.hpp
/// The SLIP model's parameters and the run options, as plain data with validation
/// (conventions: docs/model.md). No JSON, no HDF5 here.
///
/// Each concept is declared once, in a table; everything else is generated from it:
///  - SLIPSWEEP_PARAMS: the parameters (ModelParams members and defaults, enum Param, kParams
///    with units, long_name and validation rule);
///  - kParamForms: alternative input forms of a parameter (gamma_td_deg = gamma_td in degrees);
///  - SLIPSWEEP_INTEGRATOR_OPTIONS / SLIPSWEEP_CLASSIFY_OPTIONS: the option blocks (struct
///    members and defaults, kIntegratorOptions / kClassifyOptions with JSON key, rule and doc).

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <numbers>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>

namespace slipsweep {

/// Bad input (a JSON file, a command-line value, a parameter): exit code 2.
struct InputError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// Largest supported max_period (the apex history is a fixed ring of 2 p + 1 entries).
inline constexpr std::uint32_t kMaxPeriodLimit = 64;

// ---- validation rules ---------------------------------------------------------------------

/// What a value must satisfy besides being finite.
enum class RuleKind : std::uint8_t {
  any,        ///< any finite value
  positive,   ///< v > 0
  nonneg,     ///< v >= 0
  abs_below,  ///< |v| < a
  in_range,   ///< a <= v <= b
  between,    ///< a < v < b
};

/// A validation rule and its text for messages ("must be > 0").
struct Rule {
  RuleKind kind = RuleKind::any;
  double a = 0.0, b = 0.0;
  std::string_view text;
};

/// Whether a finite value satisfies the rule.
constexpr bool satisfies(const Rule& r, double v) {
  switch (r.kind) {
    case RuleKind::any: return true;
    case RuleKind::positive: return v > 0.0;
    case RuleKind::nonneg: return v >= 0.0;
    case RuleKind::abs_below: return v < r.a && -v < r.a;
    case RuleKind::in_range: return v >= r.a && v <= r.b;
    case RuleKind::between: return v > r.a && v < r.b;
  }
  return false;
}

inline constexpr Rule kAny{RuleKind::any, 0, 0, ""};
inline constexpr Rule kPositive{RuleKind::positive, 0, 0, "must be > 0"};
inline constexpr Rule kNonneg{RuleKind::nonneg, 0, 0, "must be >= 0"};

/// "" when v is finite and satisfies the rule, else "<name> = <v>: <rule text>".
std::string rule_violation(std::string_view name, const Rule& rule, double v);

// ---- parameters ---------------------------------------------------------------------------

/// A physical range: a <= v <= b, with the text for messages.
constexpr Rule physical_range(double a, double b, std::string_view text) { return Rule{RuleKind::in_range, a, b, text}; }

/// X(name, default, units, long_name, rule, range, optional): the physical parameters of one
/// run. Defaults are the passive Seyfarth (2002) example. `optional` parameters may be left
/// out of a sweep (they then take their default, 0); the others are required. `rule` is what
/// the value must satisfy to make sense at all; `range` the span this model supports, decades
/// beyond any animal or legged robot (a fruit fly to an elephant, the Moon to the Sun), so
/// that absurd scales (k = 1e300) are refused instead of every cell ending after one step.
///  m [kg] body mass; l0 [m] leg rest length; g [m/s^2] gravity; k [N/m] leg stiffness;
///  c [N s/m] leg damper; tau [N m] constant hip torque in stance, > 0 pushes forward;
///  gamma_td [rad] touchdown leg angle from vertical; energy [J] system energy at the start
///  apex; apex_height [m] height of the start apex.
#define SLIPSWEEP_PARAMS(X)                                                                            \
  X(m, 80.0, "kg", "body mass", ::slipsweep::kPositive,                                              \
    ::slipsweep::physical_range(1e-6, 1e6, "outside the supported range 1e-6..1e6 kg"), false)        \
  X(l0, 1.0, "m", "leg rest length", ::slipsweep::kPositive,                                         \
    ::slipsweep::physical_range(1e-4, 1e2, "outside the supported range 1e-4..100 m"), false)         \
  X(g, 9.81, "m s-2", "gravitational acceleration", ::slipsweep::kPositive,                          \
    ::slipsweep::physical_range(1e-3, 1e3, "outside the supported range 1e-3..1000 m s-2"), false)    \
  X(k, 20000.0, "N m-1", "leg stiffness", ::slipsweep::kPositive,                                    \
    ::slipsweep::physical_range(1e-4, 1e9, "outside the supported range 1e-4..1e9 N m-1"), false)     \
  X(c, 0.0, "N s m-1", "leg damping coefficient", ::slipsweep::kNonneg,                              \
    ::slipsweep::physical_range(0.0, 1e9, "outside the supported range 0..1e9 N s m-1"), true)        \
  X(tau, 0.0, "N m", "hip torque during stance", ::slipsweep::kAny,                                  \
    ::slipsweep::physical_range(-1e9, 1e9, "outside the supported range -1e9..1e9 N m"), true)        \
  X(gamma_td, 22.0 * std::numbers::pi / 180.0, "rad", "touchdown leg angle from vertical",           \
    (::slipsweep::Rule{::slipsweep::RuleKind::abs_below, 0.5 * std::numbers::pi, 0,                  \
                       "must satisfy |gamma_td| < pi/2 (90 deg)"}),                                  \
    ::slipsweep::kAny, false)                                                                        \
  X(energy, 1860.0, "J", "system energy", ::slipsweep::kAny,                                         \
    ::slipsweep::physical_range(-1e15, 1e15, "outside the supported range -1e15..1e15 J"), false)     \
  X(apex_height, 1.0, "m", "start apex height", ::slipsweep::kPositive,                              \
    ::slipsweep::physical_range(1e-6, 1e4, "outside the supported range 1e-6..1e4 m"), false)

/// Physical parameters of one run (SI units; see SLIPSWEEP_PARAMS).
struct ModelParams {
#define SLIPSWEEP_MEMBER_ROW(name, def, ...) double name = def;
  SLIPSWEEP_PARAMS(SLIPSWEEP_MEMBER_ROW)
#undef SLIPSWEEP_MEMBER_ROW
};

/// The parameters by name, as sweeps and files name them.
enum class Param : std::uint8_t {
#define SLIPSWEEP_ENUM_ROW(name, ...) name,
  SLIPSWEEP_PARAMS(SLIPSWEEP_ENUM_ROW)
#undef SLIPSWEEP_ENUM_ROW
};

/// One row of the parameter table.
struct ParamInfo {
  Param param;
  std::string_view name;       ///< JSON / HDF5 name
  std::string_view units;      ///< UDUNITS string
  std::string_view long_name;  ///< meaning, for plots
  double ModelParams::*member;  ///< where it lives
  double default_value;        ///< ModelParams default
  Rule rule;                   ///< validation of the SI value
  Rule range;                  ///< the physical range this model supports (SI), checked after rule
  bool optional;               ///< may be left out of a sweep (then default_value)
};

inline constexpr std::array kParams{
#define SLIPSWEEP_INFO_ROW(name, def, units, long_name, rule, range, optional) \
  ParamInfo{Param::name, #name, units, long_name, &ModelParams::name, def, rule, range, optional},
    SLIPSWEEP_PARAMS(SLIPSWEEP_INFO_ROW)
#undef SLIPSWEEP_INFO_ROW
};

/// The table row of a parameter.
constexpr const ParamInfo& param_info(Param which) { return kParams[static_cast<std::size_t>(which)]; }
/// Mutable access to one parameter.
inline double& param_ref(ModelParams& p, Param which) { return p.*param_info(which).member; }
/// Read one parameter.
inline double param_value(const ModelParams& p, Param which) { return p.*param_info(which).member; }

/// How a form's written value becomes its parameter.
enum class Conversion : std::uint8_t {
  affine,  ///< offset + written * num / den
  speed,   ///< energy from the start-apex forward speed v [m/s]: E = m g y0 + m v^2/2, with the
           ///< cell's m, g and apex_height (so it is applied per cell, after the other parameters)
  k_rel,   ///< leg stiffness from the relative stiffness k_rel = k l0 / (m g): k = k_rel m g / l0
  froude,  ///< energy from the Froude number Fr = v^2 / (g l0) of the start-apex speed v:
           ///< v = sqrt(Fr g l0), then E as for speed
};

/// An input form of a parameter: a name a sweep may give it under, in other units or as a
/// related quantity. SI value = offset + written * num / den for a fixed value; an axis
/// value v gives offset + v * (num / den) (Axis::to_si = num / den, Axis::offset = offset);
/// with offset 0 the addition is skipped. The two roundings are those of the files written
/// so far and are kept; for a parameter's own name num = den = 1 and both are exact.
struct ParamForm {
  std::string_view name;       ///< as written in JSON, axes and --at
  Param param;                 ///< the parameter it sets
  std::string_view units;      ///< units of the written value
  std::string_view long_name;  ///< meaning of the written value
  double num = 1.0, den = 1.0, offset = 0.0;
  Rule rule;                   ///< validation of the written value (then the parameter's rule applies to SI)
  Conversion conversion = Conversion::affine;
};

/// Alternative input forms; a sweep gives each parameter in exactly one form. A new form is
/// one row here. The angle of attack alpha0 is the leg angle from the ground at touchdown,
/// pi/2 - gamma_td.
inline constexpr std::array kParamForms{
    ParamForm{"gamma_td_deg", Param::gamma_td, "degree", "touchdown leg angle from vertical (degrees)",
              std::numbers::pi, 180.0, 0.0,
              Rule{RuleKind::abs_below, 90.0, 0, "must satisfy |gamma_td_deg| < 90"}},
    ParamForm{"alpha0", Param::gamma_td, "rad", "angle of attack: touchdown leg angle from the ground",
              -1.0, 1.0, 0.5 * std::numbers::pi,
              Rule{RuleKind::between, 0.0, std::numbers::pi, "must satisfy 0 < alpha0 < pi (180 deg)"}},
    ParamForm{"alpha0_deg", Param::gamma_td, "degree",
              "angle of attack: touchdown leg angle from the ground (degrees)", -std::numbers::pi, 180.0,
              0.5 * std::numbers::pi, Rule{RuleKind::between, 0.0, 180.0, "must satisfy 0 < alpha0_deg < 180"}},
    ParamForm{"speed", Param::energy, "m s-1", "forward speed at the start apex", 1.0, 1.0, 0.0,
              Rule{RuleKind::in_range, 0.0, 1e4, "must be >= 0 and at most 1e4 m s-1"}, Conversion::speed},
    ParamForm{"k_rel", Param::k, "1", "relative leg stiffness k l0 / (m g)", 1.0, 1.0, 0.0,
              Rule{RuleKind::between, 0.0, 1e6, "must satisfy 0 < k_rel < 1e6"}, Conversion::k_rel},
    ParamForm{"froude", Param::energy, "1", "Froude number v^2 / (g l0) of the forward speed at the start apex",
              1.0, 1.0, 0.0, Rule{RuleKind::in_range, 0.0, 1e6, "must be >= 0 and at most 1e6"}, Conversion::froude},
};

/// The form named `name`: a parameter's own name (identity form) or a row of kParamForms;
/// nullptr when unknown.
const ParamForm* find_param_form(std::string_view name);
/// Every accepted input name: the parameters, then kParamForms.
std::span<const ParamForm> param_forms();
/// System energy [J] for a start-apex forward speed v [m/s]: m g y0 + m v^2/2.
inline double energy_from_speed(const ModelParams& p, double v) { return p.m * p.g * p.apex_height + 0.5 * p.m * v * v; }
/// The parameter value of a form that depends on the cell (Conversion other than affine),
/// given the cell's other parameters.
inline double convert_in_cell(Conversion conversion, double written, const ModelParams& cell) {
  switch (conversion) {
    case Conversion::speed: return energy_from_speed(cell, written);
    case Conversion::k_rel: return written * cell.m * cell.g / cell.l0;
    case Conversion::froude: return energy_from_speed(cell, std::sqrt(written * cell.g * cell.l0));
    case Conversion::affine: break;
  }
  return written;
}
/// SI value of a fixed (non-axis) value written in an affine `form`.
inline double form_to_si(const ParamForm& form, double written) {
  const double scaled = written * form.num / form.den;
  return form.offset == 0.0 ? scaled : form.offset + scaled;
}
/// "" when `written` is valid in `form` and its SI value valid for the parameter; else the
/// message ("gamma_td_deg = 95: must satisfy |gamma_td_deg| < 90").
std::string form_violation(const ParamForm& form, double written);

// ---- run options --------------------------------------------------------------------------

/// X(type, name, default, rule, doc): fixed-step RK4 and event location in stance.
/// The cross rules (event_tol < dt, a stance timeout of at most kMaxTimeoutSteps steps) are
/// checked by validate() after the table rules.
#define SLIPSWEEP_INTEGRATOR_OPTIONS(X)                                                                  \
  X(double, dt, 1e-4, ::slipsweep::kPositive, "RK4 step [s]")                                          \
  X(double, event_tol, 1e-12, ::slipsweep::kPositive,                                                  \
    "width of the bisection bracket at an event [s], < dt")                                            \
  X(double, stance_timeout_periods, 10.0, ::slipsweep::kPositive,                                      \
    "a stance longer than this many spring half-periods pi sqrt(m/k) ends the run as "                 \
    "diverging/stance_timeout (an undamped stance lasts less than about one)")

/// X(type, name, default, rule, doc): outcome classification.
#define SLIPSWEEP_CLASSIFY_OPTIONS(X)                                                                    \
  X(std::uint32_t, max_strides, 100, (::slipsweep::Rule{::slipsweep::RuleKind::in_range, 1, 4294967295.0, \
                                                        "must be >= 1"}),                              \
    "apexes after the start before diverging/budget")                                                  \
  X(std::uint32_t, max_period, 8,                                                                      \
    (::slipsweep::Rule{::slipsweep::RuleKind::in_range, 1, ::slipsweep::kMaxPeriodLimit, "must be in 1..64"}), \
    "largest period looked for")                                                                       \
  X(double, periodic_tol, 1e-9, ::slipsweep::kNonneg, "apex match tolerance (dy/l0 and dvx/sqrt(g l0))") \
  X(double, max_apex_height, 10.0, ::slipsweep::kPositive, "apex above this many l0 is diverging/unbounded") \
  X(double, cycle_tol, 1e-6, ::slipsweep::kNonneg,                                                      \
    "tolerance of the minimal-period test: a cycle found at period p is reported at the smallest "     \
    "divisor d of p whose lag-d apex differences over the cycle are within it")                        \
  X(double, converge_tol, 1e-3, ::slipsweep::kNonneg,                                                   \
    "largest extrapolated distance to the limit (normalized apex units) for which a run that used "    \
    "its stride budget is periodic/converging")

#define SLIPSWEEP_OPTION_MEMBER_ROW(type, name, def, rule, doc) type name = def;
/// Fixed-step RK4 and event location in stance (see SLIPSWEEP_INTEGRATOR_OPTIONS).
struct IntegratorOptions {
  SLIPSWEEP_INTEGRATOR_OPTIONS(SLIPSWEEP_OPTION_MEMBER_ROW)
};
/// Outcome classification (see SLIPSWEEP_CLASSIFY_OPTIONS).
struct ClassifyOptions {
  SLIPSWEEP_CLASSIFY_OPTIONS(SLIPSWEEP_OPTION_MEMBER_ROW)
};
#undef SLIPSWEEP_OPTION_MEMBER_ROW

struct RunOptions {
  IntegratorOptions integrator;
  ClassifyOptions classify;
};

/// One option of a block: a real (double member) or a count (uint32 member).
template <class Block>
struct OptionInfo {
  std::string_view key;                       ///< JSON key in the block
  double Block::*real = nullptr;              ///< set for a real option
  std::uint32_t Block::*count = nullptr;      ///< set for a count option
  Rule rule;
  std::string_view doc;

  constexpr OptionInfo(std::string_view k, double Block::*m, Rule r, std::string_view d)
      : key(k), real(m), rule(r), doc(d) {}
  constexpr OptionInfo(std::string_view k, std::uint32_t Block::*m, Rule r, std::string_view d)
      : key(k), count(m), rule(r), doc(d) {}
  /// The value as a double (counts are exact).
  double get(const Block& b) const { return real ? b.*real : static_cast<double>(b.*count); }
};

#define SLIPSWEEP_OPTION_INFO_ROW(type, name, def, rule, doc) OptionInfo<Block>{#name, &Block::name, rule, doc},
/// The integrator options' table.
inline constexpr std::array kIntegratorOptions = [] {
  using Block = IntegratorOptions;
  return std::array{SLIPSWEEP_INTEGRATOR_OPTIONS(SLIPSWEEP_OPTION_INFO_ROW)};
}();
/// The classify options' table.
inline constexpr std::array kClassifyOptions = [] {
  using Block = ClassifyOptions;
  return std::array{SLIPSWEEP_CLASSIFY_OPTIONS(SLIPSWEEP_OPTION_INFO_ROW)};
}();
#undef SLIPSWEEP_OPTION_INFO_ROW

/// The table of an option block.
constexpr std::span<const OptionInfo<IntegratorOptions>> option_table(const IntegratorOptions*) {
  return kIntegratorOptions;
}
constexpr std::span<const OptionInfo<ClassifyOptions>> option_table(const ClassifyOptions*) {
  return kClassifyOptions;
}

/// JSON name of an option block.
constexpr std::string_view block_name(const IntegratorOptions*) { return "integrator"; }
constexpr std::string_view block_name(const ClassifyOptions*) { return "classify"; }

/// A bad option, naming its block and key (the JSON path is block.key); what() is
/// "<key> = <value>: <rule>".
struct OptionError : InputError {
  OptionError(std::string_view block_, std::string_view key_, const std::string& what)
      : InputError(what), block(block_), key(key_) {}
  std::string_view block;  ///< "integrator" or "classify"
  std::string_view key;    ///< the option's key
};

/// Stance timeouts longer than this many RK4 steps are refused: the batch engine counts
/// steps in doubles, exact up to 2^53.
inline constexpr double kMaxTimeoutSteps = 9007199254740992.0;  // 2^53

/// Stance timeout in RK4 steps for a spring half-period pi sqrt(m/k) [s]:
/// ceil(stance_timeout_periods * half_period / dt), saturated to [0, 2^64 - 1] (NaN gives the maximum).
std::uint64_t timeout_steps(const IntegratorOptions& o, double half_period);

/// "" when the SI value `v` of a parameter satisfies its rule and lies in its physical range;
/// else "<name> = <v>: <rule or range text>".
std::string param_violation(const ParamInfo& info, double v);
/// Throws InputError naming the first bad value ("k = -3: must be > 0").
void validate(const ModelParams& p);
/// Smallest event_tol [s] for a step dt [s]: 4 ulp(dt). The event bisection halves a bracket
/// inside [0, dt]; doubles there are spaced at most ulp(dt) apart, so a narrower bracket
/// cannot be reached and the bisection would never end.
double min_event_tol(double dt);
/// Throws OptionError naming the first bad option (the table rules, then event_tol < dt and
/// event_tol >= min_event_tol(dt)).
void validate(const RunOptions& o);
/// Throws OptionError (at integrator.dt) when a stance timeout for the longest spring
/// half-period `max_half_period` [s] would exceed kMaxTimeoutSteps steps.
void validate_timeout(const IntegratorOptions& o, double max_half_period);

/// Spring half-period pi sqrt(m/k) [s].
inline double half_period(double m, double k) { return std::numbers::pi * std::sqrt(m / k); }

/// Forward speed at the start apex, sqrt(2 (E/m - g y0)) [m/s]; NaN when E < m g y0.
double start_speed(const ModelParams& p);

/// Touchdown height of the hip, l0 cos(gamma_td) [m] (both engines, traces and tests use this).
inline double touchdown_height(const ModelParams& p) { return p.l0 * std::cos(p.gamma_td); }
/// Horizontal hip position relative to the foot at touchdown, -l0 sin(gamma_td) [m].
inline double touchdown_offset(const ModelParams& p) { return -p.l0 * std::sin(p.gamma_td); }

}  // namespace slipsweep
