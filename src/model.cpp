#include "slipsweep/model.hpp"

#include <cmath>
#include <sstream>

#include "slipsweep/engine.hpp"

namespace slipsweep {

double& param_ref(ModelParams& p, Param which) {
  switch (which) {
    case Param::m: return p.m;
    case Param::l0: return p.l0;
    case Param::g: return p.g;
    case Param::k: return p.k;
    case Param::c: return p.c;
    case Param::tau: return p.tau;
    case Param::gamma_td: return p.gamma_td;
    case Param::energy: return p.energy;
    case Param::apex_height: return p.apex_height;
  }
  throw std::logic_error("param_ref: unknown parameter");
}

double param_value(const ModelParams& p, Param which) {
  return param_ref(const_cast<ModelParams&>(p), which);
}

const ParamInfo& param_info(Param which) { return kParams[static_cast<std::size_t>(which)]; }

namespace {
std::string fmt(double v) {
  std::ostringstream s;
  s.precision(17);
  s << v;
  return s.str();
}
void require(bool ok, std::string_view name, double v, std::string_view rule) {
  if (!ok) throw InputError(std::string(name) + " = " + fmt(v) + ": " + std::string(rule));
}
}  // namespace

void validate(const ModelParams& p) {
  for (const ParamInfo& info : kParams) {
    const double v = param_value(p, info.param);
    require(std::isfinite(v), info.name, v, "must be a finite number");
  }
  require(p.m > 0, "m", p.m, "must be > 0");
  require(p.l0 > 0, "l0", p.l0, "must be > 0");
  require(p.g > 0, "g", p.g, "must be > 0");
  require(p.k > 0, "k", p.k, "must be > 0");
  require(p.c >= 0, "c", p.c, "must be >= 0");
  require(std::abs(p.gamma_td) < 0.5 * std::numbers::pi, "gamma_td", p.gamma_td,
          "must satisfy |gamma_td| < pi/2 (90 deg)");
  require(p.apex_height > 0, "apex_height", p.apex_height, "must be > 0");
}

void validate(const RunOptions& o) {
  const IntegratorOptions& i = o.integrator;
  const ClassifyOptions& c = o.classify;
  require(std::isfinite(i.dt) && i.dt > 0, "dt", i.dt, "must be > 0");
  require(std::isfinite(i.event_tol) && i.event_tol > 0, "event_tol", i.event_tol, "must be > 0");
  require(i.event_tol < i.dt, "event_tol", i.event_tol, "must be < dt");
  require(std::isfinite(i.stance_timeout_periods) && i.stance_timeout_periods > 0, "stance_timeout_periods",
          i.stance_timeout_periods, "must be > 0");
  require(c.max_strides >= 1, "max_strides", c.max_strides, "must be >= 1");
  require(c.max_period >= 1 && c.max_period <= kMaxPeriodLimit, "max_period", c.max_period,
          "must be in 1..64");
  require(std::isfinite(c.periodic_tol) && c.periodic_tol >= 0, "periodic_tol", c.periodic_tol, "must be >= 0");
  require(std::isfinite(c.max_apex_height) && c.max_apex_height > 0, "max_apex_height", c.max_apex_height,
          "must be > 0");
}

double start_speed(const ModelParams& p) {
  const double e = p.energy / p.m - p.g * p.apex_height;
  return e < 0 ? std::nan("") : std::sqrt(2.0 * e);
}

}  // namespace slipsweep
