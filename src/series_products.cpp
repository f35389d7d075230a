// The series files of one cell: a trace's columns and attributes, and the sampled return map.
#include <cmath>

#include "slipsweep/trace.hpp"

namespace slipsweep {
namespace {

std::vector<Attribute> param_attributes(const ModelParams& p) {
  std::vector<Attribute> attrs;
  for (const ParamInfo& info : kParams) attrs.push_back({std::string(info.name), param_value(p, info.param), ""});
  return attrs;
}

/// Columns from a row table: one Column per heading, filled by row(i, values) for i < n.
template <class RowFn>
std::vector<Column> table(std::vector<Column> cols, std::size_t n, RowFn&& row) {
  std::vector<double> values(cols.size());
  for (Column& c : cols) c.values.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    row(i, values.data());
    for (std::size_t c = 0; c < cols.size(); ++c) cols[c].values.push_back(values[c]);
  }
  return cols;
}

}  // namespace

std::vector<Column> trace_columns(const Trace& trace, bool samples) {
  if (samples)
    return table({{"t", "s", "time since the start apex", {}},
                  {"x", "m", "body forward position", {}},
                  {"y", "m", "body height", {}},
                  {"vx", "m s-1", "forward velocity", {}},
                  {"vy", "m s-1", "vertical velocity", {}},
                  {"phase", "1", "0 flight, 1 stance", {}},
                  {"leg_length", "m", "leg length", {}},
                  {"grf_x", "N", "horizontal ground reaction force", {}},
                  {"grf_y", "N", "vertical ground reaction force", {}},
                  {"foot_x", "m", "foot position in stance (NaN in flight)", {}}},
                 trace.samples.size(), [&](std::size_t i, double* v) {
                   const TraceSample& s = trace.samples[i];
                   const double row[] = {s.t,          s.x,     s.y,     s.vx,    s.vy, double(s.phase),
                                         s.leg_length, s.grf_x, s.grf_y, s.foot_x};
                   std::copy(std::begin(row), std::end(row), v);
                 });
  return table({{"stride", "1", "stride that ends at this apex (0: the start apex)", {}},
                {"t", "s", "time since the start apex", {}},
                {"x", "m", "body forward position", {}},
                {"apex_height", "m", "apex height", {}},
                {"apex_speed", "m s-1", "forward speed at the apex", {}},
                {"energy", "J", "mechanical energy m g y + m vx^2/2 at the apex", {}}},
               trace.apexes.size(), [&](std::size_t i, double* v) {
                 const ApexRecord& a = trace.apexes[i];
                 const double row[] = {double(a.index), a.t, a.x, a.height, a.speed, a.energy};
                 std::copy(std::begin(row), std::end(row), v);
               });
}

std::vector<Attribute> trace_attributes(const Trace& trace, const std::string& cell, bool samples) {
  std::vector<Attribute> attrs = param_attributes(trace.params);
  attrs.push_back({"kind", 0, samples ? "slipsweep trace" : "slipsweep apex trace"});
  attrs.push_back({"cell", 0, cell});
  attrs.push_back({"outcome", 0, std::string(kOutcomeNames[std::size_t(trace.result.outcome)])});
  attrs.push_back({"reason", 0, std::string(kReasonNames[std::size_t(trace.result.reason)])});
  attrs.push_back({"strides", double(trace.result.strides), ""});
  attrs.push_back({"strides_recorded", double(trace.strides_recorded), ""});
  return attrs;
}

ReturnMap sample_return_map(const ModelParams& p, const RunOptions& o, const FixedPointOptions& f,
                            std::size_t samples) {
  if (samples < 2 || samples > kMaxReturnMapSamples)
    throw InputError("samples " + std::to_string(samples) + ": must be in 2 .. " +
                     std::to_string(kMaxReturnMapSamples));
  ReturnMap m;
  m.params = p;
  const ApexMap map(p, o);
  m.fixed_points = find_fixed_points(p, o, f);
  m.y_touchdown = map.y_touchdown();
  m.y_max = p.energy / (p.m * p.g);
  std::uint64_t steps = 0;
  for (std::size_t i = 0; i < samples; ++i) {  // feasible samples only: NaN elsewhere
    const double y = m.y_touchdown + (m.y_max - m.y_touchdown) * (double(i) + 0.5) / double(samples);
    Apex next{std::nan(""), std::nan("")};
    if (!map.stride_at_energy(y, next, steps)) next = {std::nan(""), std::nan("")};
    m.apex_height_in.push_back(y), m.apex_height_out.push_back(next.height), m.apex_speed_out.push_back(next.speed);
  }
  return m;
}

std::vector<Column> return_map_columns(const ReturnMap& m) {
  return {{"apex_height_in", "m", "apex height y_i", m.apex_height_in},
          {"apex_height_out", "m", "next apex height y_i+1 (NaN: no feasible stride)", m.apex_height_out},
          {"apex_speed_out", "m s-1", "forward speed at the next apex", m.apex_speed_out}};
}

std::string return_map_description(const ReturnMap& m) {
  return m.fixed_points.two_dimensional
             ? "2-D map P(y, vx): the curve is its height at the cell's start energy, not a closed map"
             : "1-D map P_E(y) at the cell's energy";
}

std::vector<Attribute> return_map_attributes(const ReturnMap& m, const std::string& cell) {
  const FixedPointResult& fps = m.fixed_points;
  std::vector<Attribute> attrs = param_attributes(m.params);
  attrs.push_back({"kind", 0, "slipsweep returnmap"});
  attrs.push_back({"cell", 0, cell});
  attrs.push_back({"y_touchdown", m.y_touchdown, ""});
  attrs.push_back({"y_max", m.y_max, ""});
  attrs.push_back({"map", 0, return_map_description(m)});
  attrs.push_back({"map_dimension", fps.two_dimensional ? 2.0 : 1.0, ""});
  attrs.push_back({"fixed_point_count", double(fps.points.size()), ""});
  for (std::size_t i = 0; i < fps.points.size(); ++i) {
    const FixedPoint& fp = fps.points[i];
    const std::string key = "fixed_point_" + std::to_string(i) + "_";
    attrs.push_back({key + "apex_height", fp.apex_height, ""});
    attrs.push_back({key + "apex_speed", fp.apex_speed, ""});
    attrs.push_back({key + "multiplier_real", fp.multiplier[0].real(), ""});
    attrs.push_back({key + "multiplier_imag", fp.multiplier[0].imag(), ""});
    attrs.push_back({key + "multiplier2_real", fp.multiplier[1].real(), ""});
    attrs.push_back({key + "multiplier2_imag", fp.multiplier[1].imag(), ""});
    attrs.push_back({key + "spectral_radius", fp.spectral_radius, ""});
    attrs.push_back({key + "stable", fp.stable ? 1.0 : 0.0, ""});
  }
  return attrs;
}

}  // namespace slipsweep
