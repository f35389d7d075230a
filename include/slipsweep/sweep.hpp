#pragma once
/// @file sweep.hpp
/// A sweep: fixed parameters, axes and options, expanded to a C-order grid of cells.
/// Parsing and validation of the JSON form live in sweep_json.cpp (see load_sweep).

#include <cstddef>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "slipsweep/fixedpoint_options.hpp"
#include "slipsweep/model.hpp"

namespace slipsweep {

/// One axis of the grid.
struct Axis {
  std::string name;             ///< as written in the JSON: a parameter name or a kParamForms name
  Param param;                  ///< the model parameter it sets
  double to_si = 1.0;           ///< factor from the axis values to the parameter (ParamForm num / den)
  std::string units;            ///< units of the axis values (the form's units)
  std::vector<double> values;   ///< coordinate values, in the axis units
  double offset = 0.0;          ///< the form's offset: parameter = offset + value * to_si
  Conversion conversion = Conversion::affine;  ///< the form's conversion (non-affine: applied per cell)

  /// The parameter value [SI] at coordinate j: offset + values[j] * to_si.
  double param_at(std::size_t j) const {
    const double scaled = values[j] * to_si;
    return offset == 0.0 ? scaled : offset + scaled;
  }
};

/// A contiguous range of flat (C-order) cell indices: one work unit and one HDF5 chunk.
struct WorkUnit {
  std::size_t begin = 0;
  std::size_t end = 0;
};

/// How the grid is cut into HDF5 chunks / work units.
struct ChunkLayout {
  std::vector<std::size_t> chunk_dims;  ///< HDF5 chunk shape (empty for a 0-axis sweep)
  std::vector<WorkUnit> units;          ///< in increasing flat order; each is one chunk
};

/// A fixed parameter given in a form that depends on the cell (speed): converted per cell.
struct CellDependentValue {
  Param param;
  Conversion conversion;
  double value;  ///< as written
};

/// The one unravel of a flat C-order index (the last dimension varies fastest) over a shape of
/// `rank` dimensions with extents size(d): calls index(d, j) for every dimension, last first,
/// with j the index along d. Sweeps (cells) and the HDF5 layer (chunk origins) use it.
template <class SizeFn, class IndexFn>
void unravel_flat(std::size_t rank, SizeFn&& size, std::size_t flat, IndexFn&& index) {
  for (std::size_t d = rank; d-- > 0;) {
    const std::size_t n = size(d);
    index(d, flat % n);
    flat /= n;
  }
}

struct Sweep {
  std::string name;                  ///< "name" of the JSON (the file stem if absent)
  ModelParams base;                  ///< fixed parameters (axis parameters hold their first value)
  std::vector<Axis> axes;            ///< in the JSON's order; may be empty (a single run)
  std::vector<CellDependentValue> cell_dependent;  ///< fixed values converted per cell (after the axes)
  /// Likely mistakes that are still valid input ("<source>: <json path>: ..."), for the command
  /// line to print on stderr: angles in gamma_td_deg that look like radians or like an angle
  /// of attack.
  std::vector<std::string> warnings;
  /// Facts about valid input that a reader of the sweep may not expect, for `validate`'s
  /// summary (the energy of a sweep given by its start speed differs between cells).
  std::vector<std::string> notes;
  RunOptions options;                ///< integrator and classify options, defaults filled in
  FixedPointOptions fixed_points;    ///< the "fixed_points" block, defaults filled in
  std::string output;                ///< output path as given (relative to the current directory)
  std::string normalized_json;       ///< the sweep with defaults filled in (stored in the HDF5 file)

  /// Grid shape, axes in order (empty for a single run).
  std::vector<std::size_t> shape() const;
  /// Number of cells (1 for a single run).
  std::size_t cell_count() const;
  /// Calls index(axis, j) for every axis of the cell with flat C-order index `flat`, with j
  /// its coordinate index on that axis (the last axis varies fastest), last axis first.
  /// The one unravel of a flat index: cell_params, unravel and cell descriptions use it.
  template <class IndexFn>
  void for_each_index(std::size_t flat, IndexFn&& index) const {
    unravel_flat(axes.size(), [this](std::size_t i) { return axes[i].values.size(); }, flat, index);
  }
  /// Coordinate indices (one per axis, in axis order) of the cell with flat index `flat`.
  std::vector<std::size_t> unravel(std::size_t flat) const;
  /// Parameters of the cell with flat C-order index `flat`.
  ModelParams cell_params(std::size_t flat) const;
  /// Flat index of the grid point nearest to the given (axis name, value) pairs, values in axis
  /// units; axes not named keep index 0 only if they have one value, otherwise InputError.
  std::size_t nearest_cell(const std::vector<std::pair<std::string, double>>& at) const;
};

/// The most errors one InputError of parse_sweep lists (one line each); more are counted.
inline constexpr std::size_t kMaxReportedErrors = 20;
/// JSON nesting deeper than this is refused while parsing (a sweep needs 4 levels).
inline constexpr std::size_t kMaxJsonDepth = 64;
/// Largest sweep file [bytes]: 16 MiB.
inline constexpr std::uint64_t kMaxSweepFileBytes = std::uint64_t{16} << 20;

/// Parse and validate a sweep. `source` names the file in error messages.
/// Throws InputError on bad input: one line "<source>: <json path>: <what>" per error, every
/// error of the text (up to kMaxReportedErrors lines, then a count of the others); a syntax
/// error or nesting deeper than kMaxJsonDepth ends the parse with its one line.
Sweep parse_sweep(const std::string& json_text, const std::string& source);
/// The text of a sweep file: a regular file or a pipe of at most kMaxSweepFileBytes; anything
/// else (a directory, a device, a larger file) is refused with InputError naming `path`.
std::string read_sweep_file(const std::string& path);
/// Read (read_sweep_file), parse and validate a sweep file.
Sweep load_sweep(const std::string& path);
/// A fixed model parameter set from outside the file: (input name, value in that form's
/// unit), e.g. ("speed", 6) or ("alpha0_deg", 68).
using ParamOverride = std::pair<std::string, double>;
/// load_sweep with `overrides` applied to the file's "model" block before validation: each
/// replaces the parameter's value in whatever form the file gives it (or adds it). InputError
/// for an unknown name, a parameter given twice, or one that is an axis of the sweep.
Sweep load_sweep(const std::string& path, const std::vector<ParamOverride>& overrides);
/// The same on JSON text (`source` names it in messages, `option` the overrides: "--set", or
/// Python's "set").
Sweep parse_sweep(const std::string& json_text, const std::string& source, const std::vector<ParamOverride>& overrides,
                  const std::string& option = "--set");
/// "speed=6,k=2e4" (the --set and --at syntax) as (name, value) pairs; InputError naming
/// `option` and the bad piece.
std::vector<ParamOverride> parse_assignments(const std::string& text, const std::string& option);

/// One cell chosen by name = value pairs, and what the choice printed.
struct CellChoice {
  std::size_t cell = 0;            ///< flat C-order index of the chosen cell
  std::vector<std::string> notes;  ///< conversions from another input form, and the grid values
                                   ///< taken when they differ from those given
};
/// The cell that `at` names (`--at`, parsed by parse_assignments; Python's `at=`): each value in its axis's units, or in
/// another input form of an axis's parameter (alpha0_deg=68 for a gamma_td_deg axis); the
/// nearest grid point. Each value must lie within half a grid step of its axis's range (an axis
/// with one value takes only that value, to 1e-9 relative); axes with one value may be left
/// out. InputError, naming `option`, for an unknown name, a name given twice, a value outside,
/// or a form that depends on the cell (speed for an energy axis).
CellChoice choose_cell(const Sweep& sweep, std::vector<std::pair<std::string, double>> at,
                       const std::string& option = "--at");
/// "k=20000,gamma_td_deg=22": the cell's grid values ("(single run)" for a sweep without axes).
std::string describe_cell(const Sweep& sweep, std::size_t cell);

/// Bytes of output per cell: the sum of the field sizes of fields.hpp (before compression).
std::uint64_t output_bytes_per_cell();
/// Estimated size of the output file [bytes], before compression.
std::uint64_t estimated_output_bytes(const Sweep& sweep);
/// Throws InputError when the grid is too large to index or its output would not fit twice (the
/// partial file and the final copy) in the free space of the file system holding `output_path`.
/// `bytes_per_cell`: of the file's record schema before compression (0: basin results,
/// output_bytes_per_cell()).
void check_output_fits(const Sweep& sweep, const std::string& output_path, std::uint64_t bytes_per_cell = 0);
/// "" when two normalized sweep JSON texts describe the same sweep (the "output" key is
/// ignored); otherwise the first difference, e.g. "model.k: 20000 in the file, 25000 in the sweep".
std::string describe_difference(const std::string& file_json, const std::string& sweep_json);

/// Largest cells per HDF5 chunk / work unit.
inline constexpr std::size_t kChunkTargetCells = 4096;

/// Cells per chunk / work unit for a grid of `cells`: about cells/256, within [64, 4096], so
/// that small grids still give every thread many units and large ones keep chunks large.
/// Depends on the grid only, never on the thread count.
inline std::size_t default_chunk_target(std::size_t cells) {
  const std::size_t t = cells / 256;
  return t < 64 ? 64 : (t > kChunkTargetCells ? kChunkTargetCells : t);
}

/// Cut the grid into chunks of about `target_cells` cells that are contiguous flat ranges:
/// chunk shape (1,..,1,a,n_last) with a = max(1, target/n_last), or (1,..,1,target) when the
/// last axis alone exceeds the target.
ChunkLayout chunk_layout(const std::vector<std::size_t>& shape, std::size_t target_cells = 4096);

}  // namespace slipsweep
