#pragma once
/// @file boundaries.hpp
/// Stability boundaries along a sweep's last axis (`slipsweep boundaries`): fixed-point
/// branches of the apex map followed by pseudo-arclength continuation in (fixed point,
/// parameter), seeded from the atlas search at the axis' grid values, with the multiplier
/// monitored along every branch; where the set of stable fixed points changes, the point is
/// located to 1e-10 of the axis span:
///  - flip: the multiplier crosses -1 (located on lambda(p) + 1 = 0 along the branch);
///  - fold: it crosses +1 where a stable and an unstable fixed point meet (located as the zero
///    of the extremum of g(y) = P_E(y) - y between them, not by bisection on existence);
///  - graze: a stable fixed point reaches touchdown height l0 cos gamma_td (the end of P_E's
///    domain), located as the zero of g at the domain's end;
///  - end: a stable branch that ends otherwise inside the range (P_E not smooth or not
///    feasible there), at its last point.
///  - neimark_sacker (2-D map): a complex pair of multipliers crosses the unit circle.
/// Every combination of the other axes is a row: a row of conservative cells (c = tau = 0)
/// follows the 1-D map P_E, a row of non-conservative cells the 2-D map P(y, vx) (there the
/// multipliers are the eigenvalues of DP, and flip / fold / neimark_sacker are the zeros of
/// det(DP + I), det(DP - I) and det DP - 1 along the branch); a row that mixes both is refused.
/// Each row is one coroutine on the batch engine: the atlas search of its cells, then the
/// continuation and the location of events, asking for its strides (rounds of independent ones:
/// the differences of a derivative, a multiplier) from the scheduler of its thread, which keeps
/// the lanes full with the strides of many rows; a row's result does not depend on the thread
/// count nor on the rows it ran beside (a stride's outcome is the scalar engine's bits).

#include <cstdint>
#include <string>
#include <vector>

#include "slipsweep/files.hpp"
#include "slipsweep/records.hpp"
#include "slipsweep/runner.hpp"
#include "slipsweep/sweep.hpp"

namespace slipsweep {

enum class BoundaryKind : std::uint8_t { flip, fold, graze, neimark_sacker, end, range };
/// "flip", "fold", "graze", "neimark_sacker", "end", "range" (an end of the axis' range).
const char* boundary_kind_name(BoundaryKind k);

/// One value of the last axis where the set of stable fixed points changes.
struct Boundary {
  double value = 0;             ///< the last axis' value, in its units
  BoundaryKind kind = BoundaryKind::end;
  double apex_height = 0;       ///< the fixed point there [m]
  double apex_speed = 0;        ///< [m/s]
  double multiplier_real = 0;   ///< the critical multiplier (P_E'(y*))
  double multiplier_imag = 0;
  bool stable_above = false;    ///< the fixed point is stable above `value` (else below)
};

/// A point of a fixed-point branch.
struct BranchPoint {
  double param = 0;        ///< the last axis' value
  double apex_height = 0;  ///< y* [m]
  double apex_speed = 0;   ///< vx* [m/s]
  double multiplier = 0;   ///< P_E'(y*); on the 2-D map the real part of the larger-modulus multiplier
  bool stable = false;
  double multiplier_imag = 0;  ///< its imaginary part (2-D map)
};

/// An interval of the last axis over which a stable fixed point exists, with its end kinds.
struct StableInterval {
  double lo = 0, hi = 0;
  BoundaryKind lo_kind = BoundaryKind::range, hi_kind = BoundaryKind::range;
};

/// The boundaries of one row.
struct RowBoundaries {
  std::vector<double> row_values;         ///< the other axes' values (axis units), in axis order
  std::vector<Boundary> boundaries;       ///< ascending value
  std::vector<std::vector<BranchPoint>> branches;
  /// 2-D rows: every flip, fold and neimark_sacker located on a branch, whether or not the set
  /// of stable fixed points changes there (stable_above is meaningless: false), ascending value.
  std::vector<Boundary> bifurcations;
  std::vector<StableInterval> stable;     ///< the union of the stable segments, ascending
  std::uint64_t strides = 0;              ///< strides spent by the continuation (every stride of a round)
  std::uint64_t steps = 0;                ///< RK4 steps: the seeds' atlas search and the continuation
  bool two_dimensional = false;           ///< the row followed the 2-D map P(y, vx) (else P_E)
};

/// An end of the outer axis' range over which a stable interval exists (2-axis sweeps): the
/// outer value between two neighbouring rows, one with a stable interval and one without,
/// refined by bisection on the outer parameter to 1e-6 relative.
struct ExistenceLimit {
  double value = 0;             ///< the outer axis' value, in its units
  double row_lo = 0, row_hi = 0;  ///< the grid rows it lies between
  bool stable_above = false;    ///< a stable interval exists above `value` (else below)
};

struct BoundaryOptions {
  int threads = 0;     ///< 0: all cores
  bool quiet = false;  ///< no progress line
};

struct BoundaryResult {
  std::string param;                   ///< the last axis' name
  std::string units;                   ///< its units
  double lo = 0, hi = 0;               ///< its range
  std::vector<std::string> row_params; ///< the other axes' names
  std::vector<RowBoundaries> rows;     ///< in the grid's C order
  std::vector<ExistenceLimit> existence;  ///< along the outer axis of a 2-axis sweep, ascending
};

/// The boundaries of every row of `sweep` (an apex_height axis is dropped as in the atlas).
/// Throws InputError when the sweep has no axis, its last axis is apex_height or has fewer than
/// two values, or a row mixes conservative and non-conservative cells.
BoundaryResult find_boundaries(const Sweep& sweep, const BoundaryOptions& options);

/// "k = 20000: stable for gamma_td_deg in [21.1464, 23.6945] (flip .. fold)", one line per row.
std::string describe_row(const BoundaryResult& r, std::size_t row);

/// "k: a stable interval of gamma_td_deg exists above k = 4321.5 (between the rows at 4000 and 5000)".
std::string describe_limit(const BoundaryResult& r, const ExistenceLimit& e);

// --- the result file of the boundaries (a registered result kind, result_kinds.hpp) -----------
//
// A boundaries HDF5 file is a result file of the record protocol (output.hpp): its grid is the
// sweep's rows (the sweep without its last axis and without apex_height), one cell per row, and
// a row's variable-length records are stored in fixed slots with a count: up to
// kMaxRowBoundaries boundaries along `boundary`, kMaxRowIntervals stable intervals along
// `interval` and kMaxRowBranchPoints branch points along `branch_point` (a row with more branch
// points keeps an even subsample of them, its ends included; `branch_point_count` is the true
// count). Streaming, checkpoints, resume, --shard, merge and status come from the protocol.

/// The root attribute `kind` of a boundaries file.
inline constexpr const char* kBoundariesKind = "slipsweep boundaries";
inline constexpr const char* kBoundariesTitleSuffix = " (stability boundaries)";
inline constexpr const char* kBoundariesCountField = "boundary_count";
inline constexpr std::size_t kMaxRowBoundaries = 32, kMaxRowIntervals = 16, kMaxRowBranchPoints = 1024;

/// Everything a sweep's boundaries are computed from and filed as: `grid` (the atlas sweep, all
/// its cells; its last axis the continuation parameter), `rows` (the grid without its last axis:
/// the file's grid, one cell per row; its normalized JSON the original sweep's), the row map
/// dimension (1: P_E, 2: P(y, vx)) per row, and the file's schema. Throws InputError as
/// find_boundaries does.
struct BoundarySetup {
  Sweep grid, rows;
  std::vector<char> two_d;
  RecordSchema schema;
};
BoundarySetup boundaries_setup(const Sweep& sweep);

/// The schema of the boundaries file of `rows` (BoundarySetup::rows) following `last` (the
/// continuation axis).
RecordSchema boundaries_schema(const Sweep& rows, const Axis& last);

/// The codec: the rows of one unit (in its cell order) as columns of the boundaries schema, and
/// back (row_values are not stored per cell: left empty; branch points beyond the slots lost).
Columns boundary_columns(std::span<const RowBoundaries> rows);
std::vector<RowBoundaries> boundary_rows(const Columns& columns);

/// The existence limits as JSON: [{"value": v, "row_lo": a, "row_hi": b, "stable_above": true}, ...]
/// (numbers to 17 digits: they read back to the same doubles).
std::string existence_json(const std::vector<ExistenceLimit>& limits);

/// Totals of a boundaries file (its `summary` attribute): rows, rows with a stable interval,
/// boundaries by kind, strides and RK4 steps; the summary of a complete file of a 2-axis sweep
/// also holds its existence limits (`existence_limits`, existence_json's form).
struct BoundarySummary {
  std::uint64_t rows = 0, stable_rows = 0, boundaries = 0, strides = 0, rk4_steps = 0;
  std::uint64_t by_kind[6] = {};  ///< per BoundaryKind
  void add(const RowBoundaries& r);
  std::string json() const;
};

/// Compute the rows of the units of `file` not done yet (of its shard), streamed as the atlas
/// (stream_units; one row per thread at a time, units written as soon as their rows are done).
/// `session` receives the rows computed in this call, by row index.
SweepSummary run_boundaries(const BoundarySetup& setup, ResultFile& file, const RunnerOptions& options,
                            std::vector<std::pair<std::size_t, RowBoundaries>>& session);

/// The result of the rows computed in a session (run_boundaries' `session`), in row order, for
/// describe_row; with the existence limits (on `threads` threads, 0: all cores) when the session
/// holds every row of a 2-axis grid.
BoundaryResult boundary_report(const BoundarySetup& setup, std::vector<std::pair<std::size_t, RowBoundaries>> session,
                               int threads = 0);

/// Write the boundaries (one record per boundary: the other axes' values, param, value, kind,
/// apex_height, apex_speed, multiplier_real, multiplier_imag, stable_side) as CSV or HDF5 by
/// the extension of the claimed output `out` (HDF5 also the branches); through "<path>.partial"
/// (created new) and a rename (over an existing file only if forced).
void write_boundaries(const SeriesOutput& out, const BoundaryResult& r, const std::string& sweep_json);

}  // namespace slipsweep
