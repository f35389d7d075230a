#pragma once
/// @file h5_schema.hpp
/// The objects of a result file and how a chunk of records maps onto them, all from a record
/// schema (records.hpp: the basin results of fields.hpp, or the stability atlas).
///
///   /<coordinate>       float64 coordinate per axis (axis units), an H5DS dimension scale
///                       attached to every field at the axis's dimension; named coordinate_name()
///   /<dimension>        int32 index 0 .. n-1 per index dimension of the schema, a dimension scale
///                       attached at the trailing dimensions of the fields that have it
///   /<field>            one dataset per field of the schema, the grid's shape (C order) plus the
///                       field's trailing dimensions, chunked like chunk_layout() over the grid
///                       (whole trailing dimensions), shuffle + deflate 4, fill value =
///                       _FillValue = "missing" (the type's maximum, NaN for float64); scalar and
///                       contiguous for 0 axes and no trailing dimension; units, long_name, and
///                       for flag fields CF flag_values / flag_meanings
///   /progress/done      uint8 flag per work unit; group attribute chunk_target (uint64)
///   /progress/checksum  uint64 FNV-1a per work unit of its stored field bytes (0: none)
///   /progress attrs     shard files only: shard_index, shard_count (uint64), shard_rule (the
///                       assignment rule, kShardRule of shard.hpp)
///   root attributes     title (sweep name + the schema's suffix), sweep, slipsweep_version,
///                       model_conventions, Conventions, the schema's own (the atlas: kind, ...),
///                       complete (0/1), summary (canonical files)
/// No object times are stored, so the same calls give the same bytes.

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "h5_util.hpp"
#include "slipsweep/fields.hpp"
#include "slipsweep/records.hpp"
#include "slipsweep/shard.hpp"
#include "slipsweep/sweep.hpp"

namespace slipsweep::h5 {

inline constexpr const char* kProgressGroup = "progress";
inline constexpr const char* kDoneName = "done";
inline constexpr const char* kChecksumName = "checksum";

/// Refuse axes whose coordinate datasets would clash with each other or with the fields (of
/// fields.hpp and of `schema`) or index dimensions, and a sweep without cells (InputError naming
/// `path`).
void check_names(const std::string& path, const Sweep& sweep, const RecordSchema& schema);

/// The root attribute `kind` of an open file ("" when it has none: basin results).
std::string file_kind(hid_t f);

/// The deflate level of every chunked field (create_field, and encode_stored's z_stream).
inline constexpr int kDeflateLevel = 4;

/// The missing value (_FillValue) of a stored type in native byte order: its maximum, NaN for
/// floating point (8 bytes, the first field_bytes used).
struct Missing {
  unsigned char bytes[8];
};
Missing missing_of(FieldType t);
/// Continue FNV-1a hash `h` over `n` values of `size` bytes held in native order, taking each
/// value's bytes as stored in the file (little-endian).
std::uint64_t fnv1a_stored(std::uint64_t h, const unsigned char* p, std::size_t n, std::size_t size);

/// The open objects of a result file. Destroyed in reverse order: datasets before the file.
struct ResultObjects {
  Obj file;
  std::vector<Obj> fields;  ///< one per field of the schema
  Obj done_ds;
  Obj checksum_ds;
  /// Close everything but the file.
  void close_objects() noexcept;
};

/// The grid of a result file: its shape and its chunks (= work units).
struct Grid {
  std::vector<hsize_t> shape;  ///< empty for 0 axes
  ChunkLayout layout;
  std::size_t chunk_target = 0;
};
Grid grid_of(const Sweep& sweep, std::size_t chunk_target);

/// Create `name` (truncating) with every object of `schema` for `sweep` on `grid`: root
/// attributes (complete = 0), coordinates, index dimensions, empty fields, progress all 0; flushed.
ResultObjects create_result(const std::string& name, const Sweep& sweep, const Grid& grid,
                            const RecordSchema& schema);

/// Open the fields of `schema` in an open file and check that they and the coordinates of
/// `sweep` exist with the grid's shape (plus their trailing dimensions) and the schema's types;
/// InputError naming `file` otherwise.
void open_fields(ResultObjects& objects, const std::string& file, const Sweep& sweep,
                 const std::vector<hsize_t>& shape, const RecordSchema& schema);

/// /progress of an open file.
struct Progress {
  std::uint64_t chunk_target = 0;
  ChunkLayout layout;
  std::vector<std::uint8_t> done;       ///< 0/1 per unit
  std::vector<std::uint64_t> checksum;  ///< read only when asked for
};
/// Read /progress (with `objects`, also the checksums, and keep both datasets open in it) of an
/// open file whose grid has shape `shape`. Structural problems throw InputError naming `file`.
Progress read_progress(hid_t f, const std::string& file, const std::vector<hsize_t>& shape,
                       ResultObjects* objects);
/// Write the done flags and checksums of all units.
void write_progress(const ResultObjects& objects, const std::vector<std::uint8_t>& done,
                    const std::vector<std::uint64_t>& checksum);
/// Write done = `flag` and the checksums `sums` of units `at`.
void write_progress_points(const ResultObjects& objects, const std::vector<hsize_t>& at,
                           const std::vector<std::uint64_t>& sums, std::uint8_t flag);

/// Mark the open file `f` as shard `spec` (the /progress attributes shard_index, shard_count,
/// shard_rule).
void write_shard(hid_t f, const ShardSpec& spec);
/// The shard an open file holds (count 0: not a shard file). InputError naming `file` if its
/// shard attributes are inconsistent or use another assignment rule.
ShardSpec read_shard(hid_t f, const std::string& file);

/// The part of the grid that work unit `unit` covers: one chunk (nothing for 0 axes).
Slab unit_slab(const Grid& grid, std::size_t unit);

// --- chunk transfer (columns of the schema) ----------------------------------------------------

constexpr std::uint64_t kFnvOffset = 14695981039346656037ull;

/// Write `columns` (one record per cell of `slab`, C order) into every field of `schema`;
/// returns the chunk's checksum: 64-bit FNV-1a of the stored little-endian bytes of each field's
/// part, in schema order.
std::uint64_t write_chunk(const ResultObjects& objects, const RecordSchema& schema, const Slab& slab,
                          const Columns& columns);
/// Read `slab` of every field into `columns` (sized for slab.cells); returns the checksum of the
/// bytes read.
std::uint64_t read_chunk(const ResultObjects& objects, const RecordSchema& schema, const Slab& slab,
                         Columns& columns);
/// The checksum of `slab` as stored, without keeping it.
std::uint64_t stored_checksum(const ResultObjects& objects, const RecordSchema& schema, const Slab& slab,
                              std::vector<unsigned char>& buf);

// --- stored chunks: the filtered bytes, copied without decoding and encoding them again ---------
// A field's chunk is the grid's chunk (grid.layout.chunk_dims) times the field's whole trailing
// dimensions; an edge chunk holds the fill value outside the grid. Stored bytes exist only for
// chunked datasets: not for a sweep of 0 axes (whose fields without trailing dimensions are
// scalar and contiguous), which goes through write_chunk / read_chunk.

/// One chunk of every field of a schema as it is stored in the file (after the shuffle and
/// deflate filters).
struct StoredChunk {
  std::vector<std::vector<unsigned char>> bytes;  ///< per field, in schema order
  std::vector<std::uint32_t> filter_mask;         ///< per field; bit i set: filter i was skipped
};
/// Read the chunk holding `slab` of every field of `schema` as stored (H5Dread_chunk). Not for 0 axes.
void read_stored(const ResultObjects& objects, const RecordSchema& schema, const Slab& slab, StoredChunk& out);
/// Write `chunk` as stored into the chunk holding `slab` of every field (H5Dwrite_chunk).
void write_stored(const ResultObjects& objects, const RecordSchema& schema, const Slab& slab,
                  const StoredChunk& chunk);
/// Undo the filters of `chunk` (the chunk of which `slab` is the part inside the grid) into
/// `columns` (sized for slab.cells); returns the checksum of the values inside the grid, as
/// write_chunk() does. RuntimeError if a field does not decode to its chunk's size.
std::uint64_t decode_stored(const RecordSchema& schema, const Grid& grid, const Slab& slab, const StoredChunk& chunk,
                            Columns& columns, std::vector<unsigned char>& buf);
/// Encode `columns` (the records of the cells of `slab`) the way the datasets' filters do:
/// values outside the grid hold the fill value, then shuffle, then deflate at the datasets'
/// level (one z_stream per thread, reset per chunk). The bytes equal those that H5Dwrite stores
/// for the same chunk (tests/test_h5_output.cpp compares them, for basin and atlas schemas).
/// Returns the chunk's checksum, as write_chunk() does. Little-endian hosts (the stored types).
std::uint64_t encode_stored(const RecordSchema& schema, const Grid& grid, const Slab& slab, const Columns& columns,
                            StoredChunk& out, std::vector<unsigned char>& buf);

}  // namespace slipsweep::h5
