#pragma once
// The boundaries of one row (boundaries.cpp) and the existence limits along an outer axis
// (boundaries_existence.cpp); internal to the library.

#include <vector>

#include "slipsweep/boundaries.hpp"

namespace slipsweep {

/// The boundaries of row `row` of `grid` (an atlas sweep, at least one axis): seeds from the
/// atlas search at the last axis' grid values, branches, events, stable intervals.
RowBoundaries solve_row(const Sweep& grid, std::size_t row);

/// The same for a row of non-conservative cells, on the 2-D map P(y, vx) (boundaries_2d.cpp).
RowBoundaries solve_row_2d(const Sweep& grid, std::size_t row);

/// The existence limits along the outer axis of a 2-axis grid whose rows are `rows`.
std::vector<ExistenceLimit> existence_limits(const Sweep& grid, const std::vector<RowBoundaries>& rows);

}  // namespace slipsweep
