// Choosing one cell of a sweep by name = value pairs (`--at`, Python's `at=`), and describing it.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <string>

#include "slipsweep/sweep.hpp"
#include "text_format.hpp"

namespace slipsweep {
namespace {

const Axis* find_axis(const Sweep& sweep, const std::string& name) {
  const auto a = std::find_if(sweep.axes.begin(), sweep.axes.end(), [&](const Axis& x) { return x.name == name; });
  return a == sweep.axes.end() ? nullptr : &*a;
}

/// A value given in another input form of an axis's parameter (alpha0_deg=68 for a
/// gamma_td_deg axis) as the axis's own coordinate; pairs that name an axis, or no parameter,
/// are returned unchanged. Forms that depend on the cell (speed <-> energy) cannot be
/// converted: InputError naming both.
std::pair<std::string, double> in_axis_form(const Sweep& sweep, const std::pair<std::string, double>& item,
                                            const std::string& option) {
  const auto& [name, v] = item;
  if (find_axis(sweep, name) != nullptr) return item;
  const ParamForm* form = find_param_form(name);
  if (form == nullptr) return item;
  const auto axis =
      std::find_if(sweep.axes.begin(), sweep.axes.end(), [&](const Axis& a) { return a.param == form->param; });
  if (axis == sweep.axes.end()) return item;
  if (form->conversion != Conversion::affine || axis->conversion != Conversion::affine)
    throw InputError(option + " " + name + ": the sweep's axis for this parameter is " + axis->name +
                     ", which depends on the cell's other parameters: give " + axis->name + "=VALUE");
  return {axis->name, (form_to_si(*form, v) - axis->offset) / axis->to_si};
}

/// InputError unless `v` lies within half a grid step of the axis's range (one value: equal to
/// it, to 1e-9 relative).
void check_in_range(const Axis& axis, double v, const std::string& option) {
  std::vector<double> sorted = axis.values;
  std::sort(sorted.begin(), sorted.end());
  const std::size_t n = sorted.size();
  const std::string given = option + " " + axis.name + "=" + significant(v, 12);
  if (n == 1) {
    if (std::abs(v - sorted[0]) > 1e-9 * std::abs(sorted[0]))
      throw InputError(given + ": the axis " + axis.name + " has the single value " + significant(sorted[0], 12));
    return;
  }
  const double below = 0.5 * (sorted[1] - sorted[0]), above = 0.5 * (sorted[n - 1] - sorted[n - 2]);
  if (v < sorted[0] - below || v > sorted[n - 1] + above)
    throw InputError(given + ": outside the axis " + axis.name + ", whose " + std::to_string(n) + " values run from " +
                     significant(sorted[0], 12) + " to " + significant(sorted[n - 1], 12) + " " + axis.units +
                     " (values within half a grid step of that range are taken)");
}

}  // namespace

CellChoice choose_cell(const Sweep& sweep, std::vector<std::pair<std::string, double>> at, const std::string& option) {
  CellChoice choice;
  for (auto& item : at) {
    if (!std::isfinite(item.second))
      throw InputError(option + " " + item.first + ": " + significant(item.second, 12) + " is not a finite number");
    const auto converted = in_axis_form(sweep, item, option);
    if (converted.first != item.first)
      choice.notes.push_back(option + " " + item.first + "=" + significant(item.second, 12) + " is " + converted.first +
                             "=" + significant(converted.second, 12));
    item = converted;
  }
  for (std::size_t i = 0; i < at.size(); ++i) {
    for (std::size_t j = 0; j < i; ++j)
      if (at[j].first == at[i].first) throw InputError(option + " " + at[i].first + ": given twice");
    if (const Axis* axis = find_axis(sweep, at[i].first)) check_in_range(*axis, at[i].second, option);
    // an unknown name: nearest_cell names it
  }
  choice.cell = sweep.nearest_cell(at);
  // The grid values of the cell, printed when they differ from the values given.
  const std::vector<std::size_t> index = sweep.unravel(choice.cell);
  std::string given, taken;
  bool snapped = false;
  for (const auto& [name, v] : at) {
    const std::size_t i = std::size_t(find_axis(sweep, name) - sweep.axes.data());
    const double value = sweep.axes[i].values[index[i]];
    snapped = snapped || value != v;
    given += (given.empty() ? "" : ",") + name + "=" + significant(v, 12);
    taken += (taken.empty() ? "" : ",") + name + "=" + significant(value, 12);
  }
  if (snapped) choice.notes.push_back(option + " " + given + " -> " + taken + " (cell " + std::to_string(choice.cell) + ")");
  return choice;
}

std::string describe_cell(const Sweep& sweep, std::size_t cell) {
  std::string s;
  const std::vector<std::size_t> index = sweep.unravel(cell);
  for (std::size_t i = 0; i < sweep.axes.size(); ++i) {
    std::ostringstream v;
    v << sweep.axes[i].name << "=" << sweep.axes[i].values[index[i]];
    s += (s.empty() ? "" : ",") + v.str();
  }
  return s.empty() ? "(single run)" : s;
}

}  // namespace slipsweep
