#pragma once
/// @file atlas.hpp
/// The stability atlas: every fixed point of the apex map over a sweep's grid
/// (`slipsweep fixedpoints`), in memory and as an HDF5 file (h5_atlas.cpp).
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
///   steps                             uint64  grid                    RK4 steps spent on the cell
///   root attributes: title, sweep, slipsweep_version, model_conventions, Conventions, complete,
///   summary, fixed_point_options (JSON), dropped_axes

#include <cstdint>
#include <string>
#include <vector>

#include "slipsweep/fixedpoints.hpp"
#include "slipsweep/sweep.hpp"

namespace slipsweep {

/// The atlas of a grid of `cells` cells keeping `kept` fixed points each, C order.
struct Atlas {
  std::size_t cells = 0, kept = 0;
  std::vector<std::uint8_t> count, map_dimension;   // [cells]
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
};
AtlasSummary summarize(const Atlas& a);
/// {"cells": N, "with_stable_fixed_point": N, "only_unstable_fixed_points": N,
///  "without_fixed_point": N, "map_1d_cells": N, "map_2d_cells": N, "rk4_steps": N}
std::string atlas_summary_json(const AtlasSummary& s);
/// The options as one line of JSON.
std::string fixed_point_options_json(const FixedPointOptions& f);

/// The sweep the atlas is computed on: `sweep` without an apex_height axis (its first value
/// becomes the fixed start apex height, a seed only). `dropped` is set when one was dropped.
Sweep atlas_sweep(const Sweep& sweep, bool& dropped);

/// Write the atlas file `path` for `grid` (the atlas sweep) with the original sweep's
/// normalized JSON: to "<path>.tmp", synced, then renamed (replacing `path` only if `force`;
/// InputError if it exists otherwise). RuntimeError on I/O failure; no temporary file is left.
void write_atlas(const std::string& path, const Sweep& original, const Sweep& grid, const Atlas& atlas,
                 bool dropped_apex_height, bool force);

}  // namespace slipsweep
