// Existence limits of stable intervals along the outer axis of a 2-axis sweep (boundaries.hpp):
// between two neighbouring rows, one with a stable interval and one without, bisection on the
// outer parameter (a row solved at each trial value) to 1e-6 relative.
#include <algorithm>
#include <cmath>

#include "boundaries_row.hpp"

namespace slipsweep {

std::vector<ExistenceLimit> existence_limits(const Sweep& grid, const std::vector<RowBoundaries>& rows) {
  std::vector<ExistenceLimit> out;
  const Axis& outer = grid.axes.front();
  // rows in ascending order of the outer value
  std::vector<std::size_t> order(rows.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return outer.values[a] < outer.values[b]; });
  const auto has_stable = [&](double v) {
    Sweep one = grid;
    one.axes.front().values = {v};
    const ModelParams q = one.cell_params(0);
    return !(q.c != 0.0 || q.tau != 0.0 ? solve_row_2d(one, 0) : solve_row(one, 0)).stable.empty();
  };
  for (std::size_t k = 0; k + 1 < order.size(); ++k) {
    const std::size_t i = order[k], j = order[k + 1];
    const bool si = !rows[i].stable.empty(), sj = !rows[j].stable.empty();
    if (si == sj) continue;
    double lo = outer.values[i], hi = outer.values[j];  // si at lo, sj at hi
    while (hi - lo > 1e-6 * std::max(std::abs(lo), std::abs(hi))) {
      const double mid = 0.5 * (lo + hi);
      (has_stable(mid) == si ? lo : hi) = mid;
    }
    out.push_back({0.5 * (lo + hi), outer.values[i], outer.values[j], sj});
  }
  return out;
}

}  // namespace slipsweep
