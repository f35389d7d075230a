#pragma once
/// @file atlas.hpp
/// The stability atlas: every fixed point of the apex map over a sweep's grid
/// (`slipsweep fixedpoints`). Its file is a result file of the record schema atlas_schema()
/// (records.hpp), written by the same partial-file protocol as basin results (output.hpp):
/// streamed by chunks to OUT.partial, resumable, shardable, merged, byte-identical whatever the
/// thread count, the schedule, interruptions and shards.
///
/// The file layout (datasets, dimensions, attributes) is written out once, in
/// docs/file-format.md ("The stability atlas"), whose field table tests/test_fields_doc.cpp
/// checks against SLIPSWEEP_ATLAS_FIELDS below.

#include <array>
#include <cstdint>
#include <limits>
#include <span>
#include <string_view>
#include <string>
#include <vector>

#include "slipsweep/fixedpoints.hpp"
#include "slipsweep/records.hpp"
#include "slipsweep/sweep.hpp"

namespace slipsweep {

/// Where an atlas field has values: one per cell, one per kept fixed point, or two (the
/// multipliers) per kept fixed point. The trailing dimensions of the file follow from it.
enum class AtlasShape : std::uint8_t { cell, point, point_multiplier };

/// Values per cell of a field of shape `s` when `kept` fixed points are kept per cell.
constexpr std::size_t atlas_values(AtlasShape s, std::size_t kept) {
  return s == AtlasShape::cell ? 1 : s == AtlasShape::point ? kept : 2 * kept;
}

/// CF flags of fixed_point_stable (255, the fill value, past the last fixed point).
inline constexpr std::array<std::string_view, 2> kStableFlags{"unstable", "stable"};
/// The fill value of float64 atlas fields: no fixed point there, or a cell not computed.
inline constexpr double kNoFixedPoint = std::numeric_limits<double>::quiet_NaN();

/// The gait quantities of the stride from each kept fixed point (docs/model.md, "Gait
/// quantities"): X(name, RunResult gait member = Atlas member, stored type, shape, fill,
/// units, long_name, flags). Their values are those of the basin fields of the same member
/// for a run that starts at the fixed point (FixedPoint::gait).
#define SLIPSWEEP_ATLAS_GAIT_FIELDS(X)                                                                          \
  X(fixed_point_peak_grf, peak_grf, f64, point, kNoFixedPoint, "1",                                            \
    "peak ground reaction force of the stride from the fixed point, in body weights m g", kNoFlags)           \
  X(fixed_point_stance_time, stance_time, f64, point, kNoFixedPoint, "s",                                       \
    "stance time of the stride from the fixed point", kNoFlags)                                               \
  X(fixed_point_flight_time, flight_time, f64, point, kNoFixedPoint, "s",                                       \
    "flight time of the stride from the fixed point, apex to touchdown plus liftoff to apex", kNoFlags)       \
  X(fixed_point_duty_factor, duty_factor, f64, point, kNoFixedPoint, "1",                                       \
    "stance time over stride time of the stride from the fixed point", kNoFlags)                              \
  X(fixed_point_stride_length, stride_length, f64, point, kNoFixedPoint, "m",                                   \
    "forward distance from apex to apex of the stride from the fixed point", kNoFlags)                        \
  X(fixed_point_max_leg_compression, max_leg_compression, f64, point, kNoFixedPoint, "m",                       \
    "l0 minus the smallest leg length in the stance of the stride from the fixed point", kNoFlags)            \
  X(fixed_point_liftoff_angle, liftoff_angle, f64, point, kNoFixedPoint, "degree",                              \
    "leg angle from the vertical at the liftoff of the stride from the fixed point, foot behind", kNoFlags)   \
  X(fixed_point_average_speed, average_speed, f64, point, kNoFixedPoint, "m s-1",                               \
    "stride length over stride time of the stride from the fixed point", kNoFlags)

#ifdef SLIPSWEEP_TEST_EXTRA_FIELD
/// The test build's extra atlas field (CMake option SLIPSWEEP_TEST_EXTRA_FIELD): a row no
/// code but the table knows, to show that a new row needs no other edit.
#define SLIPSWEEP_ATLAS_TEST_EXTRA_FIELD(X) \
  X(test_extra_atlas, test_extra_atlas, u32, point, 7, "1", "a field of the test build only", kNoFlags)
#else
#define SLIPSWEEP_ATLAS_TEST_EXTRA_FIELD(X)
#endif

/// The atlas fields, one table: X(name, Atlas member, stored type, shape, fill value (a cell
/// not computed, a fixed point past the last found), units (UDUNITS), long_name, CF flag names
/// or kNoFlags). Order = dataset and checksum order. The Atlas struct, the schema
/// (atlas_schema), the codec (atlas_columns, atlas_of) and the docs check follow it; what a
/// FixedPointResult puts into each field is Atlas::set (atlas.cpp).
#define SLIPSWEEP_ATLAS_FIELDS(X)                                                                               \
  X(fixed_point_count, count, u8, cell, 0, "1", "fixed points of the apex map found in the cell", kNoFlags)    \
  X(fixed_point_apex_height, height, f64, point, kNoFixedPoint, "m", "apex height of the fixed point", kNoFlags) \
  X(fixed_point_apex_speed, speed, f64, point, kNoFixedPoint, "m s-1",                                         \
    "forward speed at the apex of the fixed point", kNoFlags)                                                  \
  X(fixed_point_multiplier_real, mult_re, f64, point_multiplier, kNoFixedPoint, "1",                           \
    "real part of the Floquet multiplier of the apex map", kNoFlags)                                           \
  X(fixed_point_multiplier_imag, mult_im, f64, point_multiplier, kNoFixedPoint, "1",                           \
    "imaginary part of the Floquet multiplier of the apex map", kNoFlags)                                      \
  X(fixed_point_spectral_radius, radius, f64, point, kNoFixedPoint, "1", "largest modulus of the multipliers", \
    kNoFlags)                                                                                                  \
  X(fixed_point_stable, stable, u8, point, 255, "1", "stability of the fixed point", kStableFlags)            \
  X(fixed_point_map_dimension, map_dimension, u8, cell, 0, "1",                                                \
    "dimension of the apex map searched: 1 (P_E at fixed energy) or 2 (P(y, vx))", kNoFlags)                   \
  X(fixed_point_undecided, undecided, u8, cell, 0, "1",                                                        \
    "1: the 1-D search met a double root within tolerance (a fold) that it did not count", kNoFlags)           \
  X(steps, steps, u64, cell, 0, "1", "RK4 steps spent on the cell's fixed-point search", kNoFlags)             \
  SLIPSWEEP_ATLAS_GAIT_FIELDS(X)                                                                               \
  SLIPSWEEP_ATLAS_TEST_EXTRA_FIELD(X)

/// One row of the atlas table.
struct AtlasFieldInfo {
  std::string_view name;
  FieldType type;
  AtlasShape shape;
  double fill;  ///< the value before Atlas::set (exact in every stored type)
  std::string_view units;
  std::string_view long_name;
  std::span<const std::string_view> flags;
};

inline constexpr std::array kAtlasFields{
#define SLIPSWEEP_ATLAS_INFO(name, member, stored, shape, fill, units, long_name, flags) \
  AtlasFieldInfo{#name, FieldType::stored, AtlasShape::shape, double(fill), units, long_name,               \
                 std::span<const std::string_view>(flags)},
    SLIPSWEEP_ATLAS_FIELDS(SLIPSWEEP_ATLAS_INFO)
#undef SLIPSWEEP_ATLAS_INFO
};

/// The atlas of `cells` cells keeping `kept` fixed points each, C order: one column per row of
/// SLIPSWEEP_ATLAS_FIELDS, of its stored type, cells x atlas_values(shape, kept) values.
struct Atlas {
  std::size_t cells = 0, kept = 0;
#define SLIPSWEEP_ATLAS_MEMBER(name, member, stored, shape, fill, units, long_name, flags) \
  std::vector<stored_t<FieldType::stored>> member;
  SLIPSWEEP_ATLAS_FIELDS(SLIPSWEEP_ATLAS_MEMBER)
#undef SLIPSWEEP_ATLAS_MEMBER

  /// `cells` cells, every value its field's fill value.
  Atlas(std::size_t cells, std::size_t kept);
  /// Store the result of cell `cell`.
  void set(std::size_t cell, const FixedPointResult& r);
  /// Call `f(column)` for every column, in table order.
  template <class F>
  void for_each_column(F&& f) {
#define SLIPSWEEP_ATLAS_VISIT(name, member, stored, shape, fill, units, long_name, flags) f(member);
    SLIPSWEEP_ATLAS_FIELDS(SLIPSWEEP_ATLAS_VISIT)
#undef SLIPSWEEP_ATLAS_VISIT
  }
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
