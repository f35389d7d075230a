#include "slipsweep/model.hpp"

#include "text_format.hpp"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <sstream>
#include <vector>

namespace slipsweep {

namespace {

/// Every accepted input name: identity forms of kParams, then kParamForms.
const std::vector<ParamForm>& all_forms() {
  static const std::vector<ParamForm> forms = [] {
    std::vector<ParamForm> f;
    for (const ParamInfo& info : kParams) f.push_back({info.name, info.param, info.units, info.long_name, 1.0, 1.0, 0.0, info.rule});
    f.insert(f.end(), kParamForms.begin(), kParamForms.end());
    return f;
  }();
  return forms;
}

/// Check every option of a block against its table row.
template <class Block>
void validate_block(const Block& block) {
  for (const OptionInfo<Block>& opt : option_table(&block)) {
    const std::string bad = rule_violation(opt.key, opt.rule, opt.get(block));
    if (!bad.empty()) throw OptionError(block_name(&block), opt.key, bad);
  }
}

}  // namespace

std::string rule_violation(std::string_view name, const Rule& rule, double v) {
  if (!std::isfinite(v)) return std::string(name) + " = " + shortest(v) + ": must be a finite number";
  if (!satisfies(rule, v)) return std::string(name) + " = " + shortest(v) + ": " + std::string(rule.text);
  return "";
}

std::span<const ParamForm> param_forms() { return all_forms(); }

const ParamForm* find_param_form(std::string_view name) {
  for (const ParamForm& f : all_forms())
    if (f.name == name) return &f;
  return nullptr;
}

std::string form_violation(const ParamForm& form, double written) {
  if (std::string bad = rule_violation(form.name, form.rule, written); !bad.empty()) return bad;
  if (form.conversion != Conversion::affine) return "";  // the SI value depends on the cell
  return param_violation(param_info(form.param), form_to_si(form, written));
}

std::string param_violation(const ParamInfo& info, double v) {
  if (std::string bad = rule_violation(info.name, info.rule, v); !bad.empty()) return bad;
  return rule_violation(info.name, info.range, v);
}

void validate(const ModelParams& p) {
  // all finite first, then the rules in table order
  for (const ParamInfo& info : kParams)
    if (!std::isfinite(p.*info.member)) throw InputError(rule_violation(info.name, kAny, p.*info.member));
  for (const ParamInfo& info : kParams)
    if (std::string bad = param_violation(info, p.*info.member); !bad.empty()) throw InputError(bad);
}

void validate(const RunOptions& o) {
  validate_block(o.integrator);
  const IntegratorOptions& i = o.integrator;
  if (!(i.event_tol < i.dt))
    throw OptionError(block_name(&i), "event_tol", "event_tol = " + shortest(i.event_tol) + ": must be < dt");
  if (const double floor = min_event_tol(i.dt); !(i.event_tol >= floor))
    throw OptionError(block_name(&i), "event_tol",
                      "event_tol = " + shortest(i.event_tol) + ": must be >= " + rounded_up(floor) + " s, 4 ulp of dt = " +
                          shortest(i.dt) + " s (the event bisection cannot narrow its bracket below the spacing of doubles near dt)");
  validate_block(o.classify);
}

double min_event_tol(double dt) {
  const double ulp = std::nextafter(dt, std::numeric_limits<double>::infinity()) - dt;
  return 4.0 * ulp;
}

std::uint64_t timeout_steps(const IntegratorOptions& o, double half_period) {
  const double steps = std::ceil(o.stance_timeout_periods * half_period / o.dt);
  constexpr double two64 = 18446744073709551616.0;  // 2^64: the first value a uint64 cannot hold
  if (!(steps < two64)) return std::numeric_limits<std::uint64_t>::max();  // also NaN
  return steps > 0.0 ? static_cast<std::uint64_t>(steps) : 0;
}

void validate_timeout(const IntegratorOptions& o, double max_half_period) {
  const double steps = std::ceil(o.stance_timeout_periods * max_half_period / o.dt);
  if (steps <= kMaxTimeoutSteps) return;
  const double min_dt = o.stance_timeout_periods * max_half_period / kMaxTimeoutSteps;
  std::ostringstream s;
  s.precision(3);
  s << "dt = " << shortest(o.dt) << ": a stance timeout of " << steps << " steps (stance_timeout_periods = "
    << shortest(o.stance_timeout_periods) << " spring half-periods of up to " << max_half_period
    << " s); dt must be >= " << min_dt << " (at most 2^53 steps)";
  throw OptionError(block_name(&o), "dt", s.str());
}

double start_speed(const ModelParams& p) {
  const double e = p.energy / p.m - p.g * p.apex_height;
  return e < 0 ? std::nan("") : std::sqrt(2.0 * e);
}

}  // namespace slipsweep
