#pragma once
/// @file h5_schema.hpp
/// The result schema: which objects a result file holds and how a chunk of results maps onto
/// them, all from the field table of fields.hpp.
///
///   /<field>            one dataset per row of kFields, the grid's shape (C order), chunked like
///                       chunk_layout(), shuffle + deflate 4, fill value = _FillValue = "missing"
///                       (the type's maximum, NaN for float64); scalar and contiguous for 0 axes;
///                       units, long_name, and for flag fields CF flag_values / flag_meanings
///   /<coordinate>       float64 coordinate per axis (axis units), an H5DS dimension scale
///                       attached to every field at the axis's dimension; named coordinate_name()
///   /progress/done      uint8 flag per work unit; group attribute chunk_target (uint64)
///   /progress/checksum  uint64 FNV-1a per work unit of its stored field bytes (0: none)
///   /progress attrs     shard files only: shard_index, shard_count (uint64), shard_rule (the
///                       assignment rule, kShardRule of shard.hpp)
///   root attributes     title, sweep, slipsweep_version, model_conventions, Conventions,
///                       complete (0/1), summary (canonical files)
/// No object times are stored, so the same calls give the same bytes.

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "h5_util.hpp"
#include "slipsweep/fields.hpp"
#include "slipsweep/shard.hpp"
#include "slipsweep/sweep.hpp"

namespace slipsweep::h5 {

inline constexpr const char* kProgressGroup = "progress";
inline constexpr const char* kDoneName = "done";
inline constexpr const char* kChecksumName = "checksum";

/// Refuse axes whose coordinate datasets would clash with each other or with the fields, and
/// a sweep without cells (InputError naming `path`).
void check_names(const std::string& path, const Sweep& sweep);

/// The open objects of a result file. Destroyed in reverse order: datasets before the file.
struct ResultObjects {
  Obj file;
  std::array<Obj, kFields.size()> fields;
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

/// Create `name` (truncating) with every object of the schema for `sweep` on `grid`: root
/// attributes (complete = 0), coordinates, empty fields, progress all 0; flushed.
ResultObjects create_result(const std::string& name, const Sweep& sweep, const Grid& grid);

/// Open the fields of an open file and check that they and the coordinates of `sweep` exist with
/// the grid's shape and the table's types; InputError naming `file` otherwise.
void open_fields(ResultObjects& objects, const std::string& file, const Sweep& sweep,
                 const std::vector<hsize_t>& shape);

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

// --- chunk codec (typed, from the field table) ------------------------------------------------

constexpr std::uint64_t kFnvOffset = 14695981039346656037ull;

/// Write `results` (one per cell of `slab`, C order) into every field; returns the chunk's
/// checksum: 64-bit FNV-1a of the stored little-endian bytes of each field's part, in table order.
std::uint64_t write_chunk(const ResultObjects& objects, const Slab& slab, std::span<const RunResult> results,
                          std::vector<unsigned char>& buf);
/// Read `slab` of every field into `results` (resized to slab.cells); returns the checksum of
/// the bytes read.
std::uint64_t read_chunk(const ResultObjects& objects, const Slab& slab, std::vector<RunResult>& results,
                         std::vector<unsigned char>& buf);
/// The checksum of `slab` as stored, without decoding it.
std::uint64_t stored_checksum(const ResultObjects& objects, const Slab& slab, std::vector<unsigned char>& buf);

// --- stored chunks: the filtered bytes, copied without decoding and encoding them again ---------

/// One chunk of every field as it is stored in the file (after the shuffle and deflate filters).
struct StoredChunk {
  std::array<std::vector<unsigned char>, kFields.size()> bytes;  ///< per field, in table order
  std::array<std::uint32_t, kFields.size()> filter_mask{};       ///< bit i set: filter i was skipped
};
/// Read the chunk holding `slab` of every field as stored (H5Dread_chunk). Not for 0 axes.
void read_stored(const ResultObjects& objects, const Slab& slab, StoredChunk& out);
/// Write `chunk` as stored into the chunk holding `slab` of every field (H5Dwrite_chunk).
void write_stored(const ResultObjects& objects, const Slab& slab, const StoredChunk& chunk);
/// Undo the filters of `chunk` (a chunk of shape grid.layout.chunk_dims of which `slab` is the
/// part inside the grid) into `results` (resized to slab.cells); returns the checksum of the
/// cells inside the grid, as write_chunk() does. RuntimeError if a field does not decode to the
/// chunk's size.
std::uint64_t decode_stored(const Grid& grid, const Slab& slab, const StoredChunk& chunk,
                            std::vector<RunResult>& results, std::vector<unsigned char>& buf);
/// Encode `results` (the cells of `slab`) the way the datasets' filters do: cells outside the
/// grid hold the fill value, then shuffle, then deflate at the datasets' level. The bytes equal
/// those that H5Dwrite stores for the same chunk (tests/test_h5_output.cpp compares them).
/// Returns the chunk's checksum, as write_chunk() does.
std::uint64_t encode_stored(const Grid& grid, const Slab& slab, std::span<const RunResult> results, StoredChunk& out,
                   std::vector<unsigned char>& buf);

}  // namespace slipsweep::h5
