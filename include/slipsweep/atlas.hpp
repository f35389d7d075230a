#pragma once
/// @file atlas.hpp
/// The stability atlas: every fixed point of the apex map over a sweep's grid
/// (`slipsweep fixedpoints`). Its file is a result file of the record schema atlas_schema()
/// (records.hpp), written by the same partial-file protocol as basin results (output.hpp):
/// streamed by chunks to OUT.partial, resumable, shardable, merged, byte-identical whatever the
/// thread count, the schedule, interruptions and shards.
///
/// File layout (names fixed; analysis/plot_stability.py reads them):
///   /<coordinate>                     the sweep's axes as dimension scales (an apex_height
///                                     axis is dropped: it does not change the map)
///   /fixed_point, /multiplier         index dimension scales (max_fixed_points, 2)
///   fixed_point_count                 uint8   grid                    fixed points found
///   fixed_point_apex_height           float64 grid x fixed_point      y* [m], ascending, NaN if none
///   fixed_point_apex_speed            float64 grid x fixed_point      vx* [m/s]
///   fixed_point_multiplier_real/imag  float64 grid x fixed_point x multiplier
///   fixed_point_spectral_radius       float64 grid x fixed_point
///   fixed_point_stable                uint8   grid x fixed_point      1 stable, 0 unstable, 255 none
///   fixed_point_map_dimension         uint8   grid                    1 (P_E) or 2 (P(y, vx))
///   fixed_point_undecided             uint8   grid                    1: a double root not counted
///   steps                             uint64  grid                    RK4 steps spent on the cell
///   /progress                         done flags and checksums per chunk, as in basin files
///   root attributes: title, sweep, slipsweep_version, model_conventions, Conventions, kind
///   ("slipsweep fixedpoints"), fixed_point_options (JSON), dropped_axes, complete, summary

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "slipsweep/fixedpoints.hpp"
#include "slipsweep/records.hpp"
#include "slipsweep/sweep.hpp"

namespace slipsweep {

/// The atlas of `cells` cells keeping `kept` fixed points each, C order: the per-field columns of
/// the atlas schema (in its field order: count, height, speed, mult_re, mult_im, radius, stable,
/// map_dimension, undecided, steps).
struct Atlas {
  std::size_t cells = 0, kept = 0;
  std::vector<std::uint8_t> count, map_dimension, undecided;  // [cells]
  std::vector<std::uint64_t> steps;                 // [cells]
  std::vector<double> height, speed, radius;        // [cells * kept]
  std::vector<std::uint8_t> stable;                 // [cells * kept]
  std::vector<double> mult_re, mult_im;             // [cells * kept * 2]

  Atlas(std::size_t cells, std::size_t kept);
  /// Store the result of cell `cell`.
  void set(std::size_t cell, const FixedPointResult& r);
};

/// Totals of an atlas (its `summary` attribute, atlas_summary_json).
struct AtlasSummary {
  std::uint64_t cells = 0, stable = 0, only_unstable = 0, none = 0, map_1d = 0, map_2d = 0, rk4_steps = 0;
  void add(const AtlasSummary& other);
};
AtlasSummary summarize(const Atlas& a);
/// {"cells": N, "with_stable_fixed_point": N, "only_unstable_fixed_points": N,
///  "without_fixed_point": N, "map_1d_cells": N, "map_2d_cells": N, "rk4_steps": N}
std::string atlas_summary_json(const AtlasSummary& s);
/// The options as one line of JSON.
std::string fixed_point_options_json(const FixedPointOptions& f);

/// The sweep the atlas is computed on: `sweep` without an apex_height axis (its first value
/// becomes the fixed start apex height, a seed only). `dropped` is set when one was dropped.
/// The sweep's normalized JSON (stored in the file, compared on resume and merge) stays the
/// original's.
Sweep atlas_sweep(const Sweep& sweep, bool& dropped);

/// Names of the atlas schema that `status` needs without the sweep: its first field (one value
/// per cell) and the suffix of the `title` attribute after the sweep's name.
inline constexpr const char* kAtlasCountField = "fixed_point_count";
inline constexpr const char* kAtlasTitleSuffix = " (stability atlas)";

/// The record schema of the atlas of `grid` (an atlas sweep: max_fixed_points sets the
/// fixed_point dimension, its options the fixed_point_options attribute); `dropped_apex_height`
/// sets dropped_axes.
RecordSchema atlas_schema(const Sweep& grid, bool dropped_apex_height);

/// Everything a sweep's atlas file is made from: its grid (atlas_sweep), whether an apex_height
/// axis was dropped, and its schema.
struct AtlasSetup {
  Sweep grid;
  bool dropped = false;
  RecordSchema schema;
};
AtlasSetup atlas_setup(const Sweep& sweep);

/// The atlas codec: the fixed points of one unit's cells (in its cell order) as columns of the
/// atlas schema keeping `kept` fixed points per cell (Atlas::set), and back.
Columns atlas_columns(std::span<const FixedPointResult> results, std::size_t kept);
Atlas atlas_of(const Columns& columns, std::size_t kept);

/// The atlas schema's RecordSummary: summarize() over the units added.
class AtlasTotals final : public RecordSummary {
 public:
  explicit AtlasTotals(std::size_t kept) : kept_(kept) {}
  void add(const Columns& unit) override;
  std::string json() const override;
  AtlasSummary totals;

 private:
  std::size_t kept_;
};

}  // namespace slipsweep
