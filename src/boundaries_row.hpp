#pragma once
// The boundaries of one row (boundaries.cpp) and the existence limits along an outer axis
// (boundaries_existence.cpp); internal to the library.

#include <vector>

#include "slipsweep/boundaries.hpp"
#include "slipsweep/fixedpoints.hpp"

namespace slipsweep {

/// The boundaries of row `row` of `grid` (an atlas sweep, at least one axis): seeds from the
/// atlas search at the last axis' grid values, branches, events, stable intervals.
RowBoundaries solve_row(const Sweep& grid, std::size_t row);

/// The same for a row of non-conservative cells, on the 2-D map P(y, vx) (boundaries_2d.cpp).
RowBoundaries solve_row_2d(const Sweep& grid, std::size_t row);

/// The existence limits along the outer axis of a 2-axis grid whose rows are `rows`.
std::vector<ExistenceLimit> existence_limits(const Sweep& grid, const std::vector<RowBoundaries>& rows);

/// The cells of one row (cells first .. first + n of the grid) for the atlas search of its
/// seeds, the search's results by position on the last axis (1-D and 2-D rows alike).
class RowSeedQueue final : public FixedPointQueue {
 public:
  RowSeedQueue(const Sweep& grid, std::size_t first, std::size_t n) : grid_(grid), first_(first), results(n) {}
  bool next(std::size_t& id, ModelParams& params) override {
    if (next_ == results.size()) return false;
    id = next_++;
    params = grid_.cell_params(first_ + id);
    return true;
  }
  void done(std::size_t id, const FixedPointResult& r) override { results[id] = r; }

 private:
  const Sweep& grid_;
  std::size_t first_, next_ = 0;

 public:
  std::vector<FixedPointResult> results;
};

/// The values of the other axes (all but the last) of row `row`.
inline std::vector<double> row_values(const Sweep& grid, std::size_t row) {
  const std::vector<std::size_t> idx = grid.unravel(row * grid.axes.back().values.size());
  std::vector<double> values;
  for (std::size_t a = 0; a + 1 < grid.axes.size(); ++a) values.push_back(grid.axes[a].values[idx[a]]);
  return values;
}

}  // namespace slipsweep
