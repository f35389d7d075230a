/// @file sweep_checks.cpp
/// Checks of a sweep over its whole grid (see sweep_checks.hpp). The grid can hold 2^40
/// cells, so nothing here visits every cell: the quantities checked are monotone in, or
/// depend on few of, the parameters, whose values the axes list.

#include "sweep_checks.hpp"
#include "text_format.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <utility>

namespace slipsweep::detail {
namespace {

/// The axis that sets `p`, or nullptr when it is fixed.
const Axis* axis_of(const Sweep& s, Param p) {
  for (const Axis& a : s.axes)
    if (a.param == p) return &a;
  return nullptr;
}

/// Whether `p` is given in a form that depends on the cell (speed for the energy).
bool cell_dependent(const Sweep& s, Param p) {
  if (const Axis* a = axis_of(s, p)) return a->conversion != Conversion::affine;
  return std::any_of(s.cell_dependent.begin(), s.cell_dependent.end(),
                     [&](const CellDependentValue& d) { return d.param == p; });
}

/// The smallest and largest value [SI] of `p` over the grid; nullopt when it depends on the cell.
std::optional<std::pair<double, double>> grid_range(const Sweep& s, Param p) {
  if (cell_dependent(s, p)) return std::nullopt;
  const Axis* a = axis_of(s, p);
  if (!a) return std::pair{param_value(s.base, p), param_value(s.base, p)};
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (std::size_t j = 0; j < a->values.size(); ++j) lo = std::min(lo, a->param_at(j)), hi = std::max(hi, a->param_at(j));
  return std::pair{lo, hi};
}

/// Every value [SI] of `p` over the grid (the axis' values or the fixed one).
std::vector<double> grid_values(const Sweep& s, Param p) {
  const Axis* a = axis_of(s, p);
  if (!a) return {param_value(s.base, p)};
  std::vector<double> v(a->values.size());
  for (std::size_t j = 0; j < v.size(); ++j) v[j] = a->param_at(j);
  return v;
}

/// "(m = 80 kg, k = 5e+04 N m-1)" and T of the shortest stance.
std::string describe(const ShortestStance& st) {
  return "T = pi sqrt(m/k) = " + significant(st.half_period, 3) + " s, the spring half-period of the lightest, stiffest cell (m = " +
         shortest(st.m) + " kg, k = " + shortest(st.k) + " N m-1)";
}

}  // namespace

std::optional<std::string> grid_too_large(const std::vector<std::uint64_t>& counts, std::uint64_t& cells) {
  cells = 1;
  std::string dims;
  for (std::uint64_t n : counts) dims += (dims.empty() ? "" : " x ") + std::to_string(n);
  for (std::uint64_t n : counts) {
    if (n != 0 && cells > std::numeric_limits<std::uint64_t>::max() / n)
      return "the grid " + dims + " has more cells than a 64-bit count can hold";
    cells *= n;
  }
  if (cells > kMaxCells)
    return "the grid " + dims + " has " + std::to_string(cells) + " cells, more than the limit 2^40 = " +
           std::to_string(kMaxCells);
  return std::nullopt;
}

/// Every value below 1.6 (radians typed as degrees: 1.6 rad is 92 deg) or a value above 45
/// (an angle of attack, measured from the ground, typed as the angle from vertical).
std::string angle_warning(std::string_view name, const std::vector<double>& values) {
  if (name != "gamma_td_deg" || values.empty()) return "";
  const auto hi = std::max_element(values.begin(), values.end(), [](double a, double b) { return std::abs(a) < std::abs(b); });
  if (std::abs(*hi) < 1.6)
    return "warning: every value is below 1.6 degrees; if these are radians, write gamma_td instead";
  if (std::abs(*hi) > 45.0)
    return "warning: values up to " + shortest(*hi) + " degrees from vertical; if these are angles of attack "
           "(from the ground), write alpha0_deg instead (alpha0_deg = 90 - gamma_td_deg)";
  return "";
}

std::optional<ShortestStance> shortest_stance(const Sweep& s) {
  const auto m = grid_range(s, Param::m), k = grid_range(s, Param::k);
  if (!m || !k) return std::nullopt;
  return ShortestStance{m->first, k->second, half_period(m->first, k->second)};
}

std::string step_size_error(const Sweep& s) {
  const auto st = shortest_stance(s);
  const double dt = s.options.integrator.dt;
  if (!st || !(dt > st->half_period / kMinStepsPerStance)) return "";
  return "dt = " + shortest(dt) + ": more than T/20 = " + rounded_down(st->half_period / kMinStepsPerStance) + " s, with " +
         describe(*st) + "; RK4 needs at least 20 steps per stance";
}

std::string step_size_warning(const Sweep& s) {
  const auto st = shortest_stance(s);
  const double dt = s.options.integrator.dt;
  if (!st || !(dt > st->half_period / kCoarseStepsPerStance)) return "";
  return "warning: dt = " + shortest(dt) + " is coarse: " + significant(st->half_period / dt, 3) + " steps per stance, with " +
         describe(*st) + "; results depend on dt more than below T/100 = " +
         rounded_down(st->half_period / kCoarseStepsPerStance) + " s";
}

std::vector<std::string> start_warnings(const Sweep& s) {
  // gamma_td, l0 and apex_height have affine forms only: their values are the axes' or fixed.
  const std::vector<double> gamma = grid_values(s, Param::gamma_td), l0 = grid_values(s, Param::l0);
  std::vector<double> y0 = grid_values(s, Param::apex_height);
  const std::uint64_t cells = s.cell_count();
  // cells per (gamma_td, l0, apex_height) combination: the other axes
  const std::uint64_t others = cells / (gamma.size() * l0.size() * y0.size());
  const std::string of = " of " + std::to_string(cells) + " cells ";
  std::vector<std::string> out;

  const auto behind = static_cast<std::uint64_t>(std::count_if(gamma.begin(), gamma.end(), [](double g) { return g < 0; }));
  if (behind > 0)
    out.push_back("warning: " + std::to_string(behind * l0.size() * y0.size() * others) + of +
                  "have gamma_td < 0 (alpha0 > 90 deg): the foot lands behind the hip, the leg past vertical "
                  "(alpha0 is measured from the ground ahead of the body)");

  // start apex y0 <= l0 cos(gamma_td): count the y0 at or below each touchdown height
  constexpr std::size_t kMaxPairs = std::size_t{1} << 24;  // (l0, gamma_td) pairs counted
  if (gamma.size() * l0.size() > kMaxPairs) return out;
  std::sort(y0.begin(), y0.end());
  std::uint64_t low = 0;
  for (double l : l0)
    for (double g : gamma) {
      ModelParams p;
      p.l0 = l;
      p.gamma_td = g;
      low += static_cast<std::uint64_t>(std::upper_bound(y0.begin(), y0.end(), touchdown_height(p)) - y0.begin());
    }
  if (low > 0)
    out.push_back("warning: " + std::to_string(low * others) + of +
                  "start at or below the touchdown height (apex_height <= l0 cos(gamma_td)); they fall in the first stride");
  return out;
}

std::string speed_energy_note(const Sweep& s) {
  // the start-apex speed, fixed or swept, given as a speed or as a Froude number
  std::optional<std::pair<double, double>> written;
  Conversion form = Conversion::speed;
  for (const CellDependentValue& d : s.cell_dependent)
    if (d.conversion == Conversion::speed || d.conversion == Conversion::froude)
      written = std::pair{d.value, d.value}, form = d.conversion;
  for (const Axis& a : s.axes)
    if (a.conversion == Conversion::speed || a.conversion == Conversion::froude)
      written = std::pair{*std::min_element(a.values.begin(), a.values.end()),
                          *std::max_element(a.values.begin(), a.values.end())},
      form = a.conversion;
  if (!written) return "";
  const std::string name = form == Conversion::speed ? "speed" : "froude";
  std::string swept;
  for (Param p : {Param::m, Param::g, Param::apex_height})
    if (const Axis* a = axis_of(s, p); a && a->values.size() > 1) swept += (swept.empty() ? "" : ", ") + a->name;
  if (swept.empty()) return "";
  // E = m g y0 + m v^2/2 grows with each of m, g, y0 and v >= 0 (v = sqrt(Fr g l0) with each of
  // Fr, g, l0): its extremes are at the extremes.
  const auto m = grid_range(s, Param::m), g = grid_range(s, Param::g), y0 = grid_range(s, Param::apex_height),
             l0 = grid_range(s, Param::l0);
  if (!m || !g || !y0 || !l0) return "";
  std::pair<double, double> v = *written;
  if (form == Conversion::froude)
    v = {std::sqrt(written->first * g->first * l0->first), std::sqrt(written->second * g->second * l0->second)};
  const double e_lo = m->first * g->first * y0->first + 0.5 * m->first * v.first * v.first;
  const double e_hi = m->second * g->second * y0->second + 0.5 * m->second * v.second * v.second;
  return (form == Conversion::speed ? "speed is the forward speed at the start apex"
                                    : "froude is the Froude number v^2 / (g l0) of the forward speed at the start apex") +
         std::string(", so with ") + swept +
         " swept the energy E = m g y0 + m v^2/2 differs between cells: " + significant(e_lo, 4) + " to " + significant(e_hi, 4) +
         " J (give energy instead of " + name + " to hold it fixed)";
}

}  // namespace slipsweep::detail
