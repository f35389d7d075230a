// The stability atlas's cell records (atlas.hpp): one cell's fixed points as columns, totals,
// and the atlas sweep.
#include "slipsweep/atlas.hpp"
#include "slipsweep/runner.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <type_traits>

namespace slipsweep {

Atlas::Atlas(std::size_t n, std::size_t k)
    : cells(n),
      kept(k)
#define SLIPSWEEP_ATLAS_INIT(name, member, stored, shape, fill, units, long_name, flags) \
  , member(n * atlas_values(AtlasShape::shape, k), static_cast<stored_t<FieldType::stored>>(fill))
          SLIPSWEEP_ATLAS_FIELDS(SLIPSWEEP_ATLAS_INIT)
#undef SLIPSWEEP_ATLAS_INIT
{
}

// The gait columns copy the RunResult member of the same name: same stored type.
#define SLIPSWEEP_ATLAS_GAIT_CHECK(name, member, stored, shape, fill, units, long_name, flags)       \
  static_assert(std::is_same_v<decltype(RunResult::member), stored_t<FieldType::stored>>,            \
                #name " is not stored as RunResult::" #member);
SLIPSWEEP_ATLAS_GAIT_FIELDS(SLIPSWEEP_ATLAS_GAIT_CHECK)
#undef SLIPSWEEP_ATLAS_GAIT_CHECK

void Atlas::set(std::size_t cell, const FixedPointResult& r) {
  count[cell] = static_cast<std::uint8_t>(std::min<std::uint32_t>(r.found, 254));
  map_dimension[cell] = r.two_dimensional ? 2 : 1;
  undecided[cell] = r.undecided ? 1 : 0;
  steps[cell] = r.steps;
  for (std::size_t i = 0; i < r.points.size() && i < kept; ++i) {
    const FixedPoint& p = r.points[i];
    const std::size_t at = cell * kept + i;
    height[at] = p.apex_height;
    speed[at] = p.apex_speed;
    radius[at] = p.spectral_radius;
    stable[at] = std::isnan(p.spectral_radius) ? 255 : (p.stable ? 1 : 0);
    for (std::size_t m = 0; m < 2; ++m) {
      mult_re[2 * at + m] = p.multiplier[m].real();
      mult_im[2 * at + m] = std::isnan(p.multiplier[m].real()) ? kNoFixedPoint : p.multiplier[m].imag();
    }
#define SLIPSWEEP_ATLAS_GAIT_SET(name, member, stored, shape, fill, units, long_name, flags) member[at] = p.gait.member;
    SLIPSWEEP_ATLAS_GAIT_FIELDS(SLIPSWEEP_ATLAS_GAIT_SET)
#undef SLIPSWEEP_ATLAS_GAIT_SET
  }
}

AtlasSummary summarize(const Atlas& a) {
  AtlasSummary s;
  s.cells = a.cells;
  for (std::size_t c = 0; c < a.cells; ++c) {
    s.rk4_steps += a.steps[c];
    (a.map_dimension[c] == 2 ? s.map_2d : s.map_1d)++;
    bool any_stable = false;
    for (std::size_t i = 0; i < a.kept; ++i) any_stable = any_stable || a.stable[c * a.kept + i] == 1;
    if (any_stable) ++s.stable;
    else if (a.count[c] > 0) ++s.only_unstable;
    else ++s.none;
  }
  return s;
}

Sweep atlas_sweep(const Sweep& sweep, bool& dropped) {
  Sweep s = sweep;
  dropped = false;
  for (std::size_t i = 0; i < s.axes.size(); ++i)
    if (s.axes[i].param == Param::apex_height) {
      s.base.apex_height = s.axes[i].values.front() * s.axes[i].to_si;
      s.axes.erase(s.axes.begin() + static_cast<std::ptrdiff_t>(i));
      dropped = true;
      break;
    }
  return s;
}

SweepSummary run_atlas(const Sweep& grid, ResultFile& file, const RunnerOptions& options, AtlasSummary& session) {
  const std::size_t kept = grid.fixed_points.max_fixed_points;
  return stream_units(file, options, grid.cell_count(), [&](const auto& todo, const auto& stop, const auto& written) {
    // A unit's columns are made, counted and compressed on the thread that finished it; only
    // the HDF5 writes of its bytes and the session's totals are one thread at a time.
    const auto stage =
        encode_then_write<FixedPointResult>(file, written, [&](std::size_t, std::span<const FixedPointResult> results) {
          Columns columns = atlas_columns(results, kept);
          auto totals = std::make_shared<AtlasTotals>(kept);
          totals->add(columns);
          return std::pair(std::move(columns),
                           std::function<void()>([&session, totals] { session.add(totals->totals); }));
        });
    run_atlas_units_staged(grid, options.threads, file.layout(), todo, stop, stage, options.engine);
  });
}

}  // namespace slipsweep
