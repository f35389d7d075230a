#include "slipsweep/sweep.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace slipsweep {

std::vector<std::size_t> Sweep::shape() const {
  std::vector<std::size_t> s;
  s.reserve(axes.size());
  for (const Axis& a : axes) s.push_back(a.values.size());
  return s;
}

std::size_t Sweep::cell_count() const {
  std::size_t n = 1;
  for (const Axis& a : axes) n *= a.values.size();
  return n;
}

std::vector<std::size_t> Sweep::unravel(std::size_t flat) const {
  std::vector<std::size_t> index(axes.size());
  for_each_index(flat, [&](std::size_t axis, std::size_t j) { index[axis] = j; });
  return index;
}

ModelParams Sweep::cell_params(std::size_t flat) const {
  ModelParams p = base;
  bool dependent_axes = false;
  for_each_index(flat, [&](std::size_t axis, std::size_t j) {
    const Axis& a = axes[axis];
    if (a.conversion == Conversion::affine)
      param_ref(p, a.param) = a.param_at(j);
    else
      dependent_axes = true;
  });
  // forms that depend on the cell's other parameters (speed -> energy), after them
  for (const CellDependentValue& d : cell_dependent) param_ref(p, d.param) = convert_in_cell(d.conversion, d.value, p);
  if (dependent_axes)
    for_each_index(flat, [&](std::size_t axis, std::size_t j) {
      const Axis& a = axes[axis];
      if (a.conversion != Conversion::affine) param_ref(p, a.param) = convert_in_cell(a.conversion, a.values[j], p);
    });
  return p;
}

std::size_t Sweep::nearest_cell(const std::vector<std::pair<std::string, double>>& at) const {
  for (const auto& [name, value] : at) {
    const bool known = std::any_of(axes.begin(), axes.end(), [&](const Axis& a) { return a.name == name; });
    if (!known) throw InputError("--at " + name + ": not an axis of sweep '" + this->name + "'");
  }
  std::size_t flat = 0;
  for (const Axis& a : axes) {
    const auto it = std::find_if(at.begin(), at.end(), [&](const auto& kv) { return kv.first == a.name; });
    std::size_t best = 0;
    if (it == at.end()) {
      if (a.values.size() != 1)
        throw InputError("--at: axis '" + a.name + "' has " + std::to_string(a.values.size()) +
                         " values; give " + a.name + "=VALUE");
    } else {
      double dist = std::numeric_limits<double>::infinity();
      for (std::size_t j = 0; j < a.values.size(); ++j) {
        const double d = std::abs(a.values[j] - it->second);
        if (d < dist) dist = d, best = j;
      }
    }
    flat = flat * a.values.size() + best;
  }
  return flat;
}

ChunkLayout chunk_layout(const std::vector<std::size_t>& shape, std::size_t target_cells) {
  ChunkLayout layout;
  if (shape.empty()) {  // a single run: one unscaled cell
    layout.units.push_back({0, 1});
    return layout;
  }
  target_cells = std::max<std::size_t>(target_cells, 1);
  const std::size_t d = shape.size();
  std::size_t total = 1;
  for (std::size_t n : shape) total *= n;
  layout.chunk_dims.assign(d, 1);
  const std::size_t last = shape[d - 1];
  std::size_t unit_cells;  // cells per full chunk, a contiguous flat range
  std::size_t row_len;     // flat length along which chunks are cut without a gap
  if (last >= target_cells || d == 1) {
    layout.chunk_dims[d - 1] = std::min(last, target_cells);
    unit_cells = layout.chunk_dims[d - 1];
    row_len = last;
  } else {
    const std::size_t rows = std::min(shape[d - 2], std::max<std::size_t>(1, target_cells / last));
    layout.chunk_dims[d - 1] = last;
    layout.chunk_dims[d - 2] = rows;
    unit_cells = rows * last;
    row_len = shape[d - 2] * last;
  }
  // Each block of row_len cells is cut into chunks of unit_cells; the last of a block may be short.
  for (std::size_t block = 0; block < total; block += row_len)
    for (std::size_t b = block; b < block + row_len; b += unit_cells)
      layout.units.push_back({b, std::min(b + unit_cells, block + row_len)});
  return layout;
}

}  // namespace slipsweep
