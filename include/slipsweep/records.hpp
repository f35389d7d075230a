#pragma once
/// @file records.hpp
/// What a result file stores per cell, as data: a record schema. The partial-file protocol
/// (output.hpp: streaming by chunks, checkpoints, resume, the canonical copy, shards and their
/// merge, status) is written once over a schema; two schemas exist:
///  - basin_schema(): the basin results of `slipsweep run`, one field per row of fields.hpp;
///  - atlas_schema() (atlas.hpp): the stability atlas of `slipsweep fixedpoints`.
///
/// A schema is a table of fields, each stored over the sweep's grid plus trailing index
/// dimensions of its own (the atlas's fixed_point and multiplier), the root attributes of the
/// file and the totals of its `summary` attribute. A schema's codec packs the records of one
/// work unit into Columns, one per field, which the h5 layer writes, checksums, verifies and
/// copies without knowing what they mean.

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "slipsweep/fields.hpp"

namespace slipsweep {

/// A trailing dimension of some fields: stored as a 0 .. size-1 int32 index dimension scale.
struct IndexDimension {
  std::string name;       ///< dataset and dimension name
  std::size_t size = 0;
  std::string units;      ///< "1"
  std::string long_name;
};

/// One field (dataset) of a schema.
struct RecordField {
  std::string name;
  FieldType type = FieldType::f64;  ///< stored type (little-endian)
  std::string units;                ///< UDUNITS ("1" for dimensionless)
  std::string long_name;
  std::vector<std::string> flags;   ///< CF flag names (value k = flags[k]); empty if none
  std::vector<std::size_t> dims;    ///< trailing dimensions after the grid: indices into
                                    ///< RecordSchema::dimensions (empty: one value per cell)
};

/// The records of one work unit as per-field columns: column f holds cells x
/// values_per_cell(f) values of field f's stored type, native byte order, cell after cell in
/// the unit's order (a cell's trailing dimensions in C order): exactly the memory image of the
/// field's part of the unit's chunk.
struct Columns {
  std::size_t cells = 0;
  std::vector<std::vector<unsigned char>> data;  ///< one per field

  /// Value `i` of column `f`, of type T (copied out, no alignment needed).
  template <class T>
  T at(std::size_t f, std::size_t i) const {
    T v;
    std::memcpy(&v, data[f].data() + i * sizeof(T), sizeof v);
    return v;
  }
};

/// Totals over the records of a file: its `summary` attribute. One implementation per schema.
class RecordSummary {
 public:
  virtual ~RecordSummary() = default;
  /// Count the records of one unit.
  virtual void add(const Columns& unit) = 0;
  /// The summary as one line of JSON.
  virtual std::string json() const = 0;
};

/// A record schema: see the file comment.
struct RecordSchema {
  std::vector<RecordField> fields;             ///< dataset and checksum order
  std::vector<IndexDimension> dimensions;      ///< index dimension scales, created in this order
  std::string title_suffix;                    ///< the `title` attribute is the sweep's name + this
  std::string model_conventions;               ///< the `model_conventions` attribute
  /// Root attributes written after `Conventions` (name, value), e.g. the atlas's `kind`.
  std::vector<std::pair<std::string, std::string>> attributes;
  /// The subcommand that computes such a file ("run", "fixedpoints"): named in the commands of
  /// refusals and messages.
  std::string command;
  /// A fresh, empty accumulator of the `summary` attribute.
  std::function<std::unique_ptr<RecordSummary>()> new_summary;

  /// Values per cell of field `f`: the product of its trailing dimensions' sizes (1 for none).
  std::size_t values_per_cell(std::size_t f) const;
  /// Stored bytes of one cell over all fields.
  std::size_t bytes_per_cell() const;
  /// Columns of `cells` cells, sized, filled with zero bytes.
  Columns columns(std::size_t cells) const;
  /// Whether some field is named `name`.
  bool has_field(std::string_view name) const;
  /// The value of the root attribute `kind` among `attributes` ("" when there is none: basin
  /// results); resume and merge compare it with the file's.
  std::string kind() const;
};

/// The `kind` root attribute that marks a stability atlas (atlas files only; basin files have none).
inline constexpr const char* kAtlasKind = "slipsweep fixedpoints";

/// The basin schema: the rows of fields.hpp (no trailing dimensions), summary ResultSummary
/// (output.hpp), command "run".
const RecordSchema& basin_schema();
/// The basin codec: `results` as columns of basin_schema(), and back.
Columns basin_columns(std::span<const RunResult> results);
void basin_records(const Columns& columns, std::vector<RunResult>& results);

}  // namespace slipsweep
