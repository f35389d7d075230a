#pragma once
/// @file output.hpp
/// The HDF5 result file: one dataset per field of a record schema (records.hpp: the basin
/// results of fields.hpp, or the stability atlas) shaped like the grid plus the field's trailing
/// index dimensions, a dimension-scale coordinate per axis, CF attributes, and per-chunk `done`
/// flags and checksums so that a sweep streams chunk by chunk and can resume. HDF5 code lives in
/// the h5_*.cpp files: h5_util (handles, errors, attributes), h5_schema (the objects of a result
/// file, from the schema) and h5_output (this interface: the partial-file protocol and the
/// canonical copy).

#include <array>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "slipsweep/fields.hpp"
#include "slipsweep/records.hpp"
#include "slipsweep/shard.hpp"
#include "slipsweep/sweep.hpp"

namespace slipsweep {

/// Run-time failure (I/O, HDF5): exit code 1.
struct RuntimeError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// The HDF5 coordinate dataset name of an axis: its name, or "start_" + its name when that is
/// also a field name of fields.hpp (the axis `apex_height`, the start apex height, is stored as
/// `start_apex_height` next to the output field `apex_height`).
std::string coordinate_name(const Axis& axis);

/// Totals over the finished cells of a result: the `summary` attribute of a canonical file.
struct ResultSummary {
  std::uint64_t cells = 0;
  std::array<std::uint64_t, kOutcomeNames.size()> outcome_counts{};  ///< per Outcome value
  std::uint64_t rk4_steps = 0;
  void add(const RunResult& r) {
    ++cells;
    const auto o = static_cast<std::size_t>(r.outcome);
    if (o < outcome_counts.size()) ++outcome_counts[o];
    rk4_steps += r.steps;
  }
};
/// The summary as one line of JSON: {"cells": N, "outcome_counts": {"periodic": N, ...},
/// "rk4_steps": N} (summary_json.cpp).
std::string summary_json(const ResultSummary& s);

/// The basin schema's RecordSummary (records.hpp): a ResultSummary over the units added.
class BasinSummary final : public RecordSummary {
 public:
  void add(const Columns& unit) override;
  std::string json() const override;
  ResultSummary totals;
};

/// Free space below which a sweep stops at its next checkpoint, resumable [bytes].
inline constexpr std::uint64_t kLowDiskReserveBytes = 16ull << 20;

/// Wall time of the steps of ResultFile::finish() [s] (`slipsweep run --verbose`).
struct FinishTimes {
  double commit = 0.0;   ///< the last checkpoint of the partial file (data synced, then flags)
  double copy = 0.0;     ///< the canonical copy: chunks read, verified and written (shards: 0)
  double sync = 0.0;     ///< fsync of the finished file
  double publish = 0.0;  ///< closing, renaming to the output and removing the partial file
};

namespace h5 {
struct StoredChunk;
}

/// The records of one work unit of a ResultFile, encoded as the file stores them
/// (ResultFile::encode_unit: the datasets' filters applied in memory), to be written by
/// ResultFile::write_encoded. Made on any thread.
class EncodedUnit {
 public:
  EncodedUnit();
  ~EncodedUnit();
  EncodedUnit(EncodedUnit&&) noexcept;
  EncodedUnit& operator=(EncodedUnit&&) noexcept;
  std::size_t unit() const { return unit_; }

 private:
  friend class ResultFile;
  std::size_t unit_ = 0;
  Columns columns_;
  std::unique_ptr<h5::StoredChunk> stored_;  ///< nullptr for 0 axes (written through HDF5)
  std::uint64_t checksum_ = 0;
};

/// A result file being written: its records follow `schema` (default: basin results). Every
/// file of every schema goes through the same protocol.
class ResultFile {
 public:
  /// Start a new result for `sweep` at `path`. Writes to "<path>.partial" until finish().
  /// Throws InputError if `path` or "<path>.partial" exists and !force; RuntimeError on I/O
  /// failure. `force` is remembered in the partial file: only a forced run may replace `path`.
  /// `chunk_target` is the cells per chunk / work unit (chunk_layout; 0: default_chunk_target);
  /// it is stored in the file. With `shard` (sharded()), the file is that shard: only its chunks
  /// are to be written (shard()), `path` is its shard file (shard_path), and the shard count must
  /// not exceed the chunks (InputError).
  /// The file's records follow `schema`.
  static ResultFile create(const std::string& path, const Sweep& sweep, bool force, std::size_t chunk_target = 0,
                           const ShardSpec& shard = {}, const RecordSchema& schema = basin_schema());
  /// Reopen "<path>.partial" of an interrupted run. Throws InputError if it is missing, not a
  /// slipsweep file, truncated, or its stored sweep differs from `sweep` (naming the difference).
  /// Every unit flagged done on disk is read back and checked against its stored checksum; a
  /// mismatch or read error makes it not done (to be recomputed), see units_rejected().
  /// Throws InputError if `path` exists and the interrupted run was not started with force, or
  /// if the partial file is not the shard `shard` asks for (or a shard when none is asked for),
  /// or if it holds records of another schema (its fields differ from `schema`'s).
  static ResultFile resume(const std::string& path, const Sweep& sweep, const ShardSpec& shard = {},
                           const RecordSchema& schema = basin_schema());

  ResultFile(ResultFile&&) noexcept;
  ResultFile& operator=(ResultFile&&) noexcept;
  /// Closes without renaming: an unfinished file stays "<path>.partial". Commits the done flags
  /// of units written since the last flush() first (never throws; a failure loses only them).
  ~ResultFile();

  const ChunkLayout& layout() const;
  const RecordSchema& schema() const;
  /// The chunks this run computes: all, or those of its shard (shard().owns(unit)).
  const ShardSpec& shard() const;
  /// One flag per work unit: 1 when its results were written (by write_unit, or verified by
  /// resume). On disk a flag is 1 only once the unit's data was flushed (see flush()).
  const std::vector<std::uint8_t>& done() const;
  /// Units that resume() found flagged done but whose data failed verification (checksum
  /// mismatch or read error); they are not done and get recomputed. 0 for a created file.
  std::size_t units_rejected() const;
  /// Free bytes on the file system that holds the file (checked at checkpoints).
  std::uint64_t free_bytes() const;
  /// Write the records of work unit `unit` as columns of the schema (columns.cells == unit's
  /// cell count) and mark it done in done(); its flag and checksum (64-bit FNV-1a of the stored
  /// little-endian bytes of each field's part of the unit, in schema order) go to disk at the
  /// next flush(). Not thread-safe: call from one thread at a time.
  void write_columns(std::size_t unit, const Columns& columns);
  /// The first half of write_columns: `columns` of work unit `unit` checked and encoded (shuffle
  /// and deflate, as the datasets' filters do, and the checksum). Touches nothing that the
  /// writing thread changes: any number of threads may call it, also while write_encoded runs,
  /// so that the compression of one unit does not wait for the writes of others.
  EncodedUnit encode_unit(std::size_t unit, Columns columns) const;
  /// The second half of write_columns: write the unit that encode_unit() made. Not thread-safe
  /// (one thread at a time, as write_columns).
  void write_encoded(EncodedUnit&& encoded);
  /// write_columns of basin results (basin_columns; the file must have the basin schema).
  void write_unit(std::size_t unit, std::span<const RunResult> results);
  /// Checkpoint: flush the data written so far, then write the done flags and checksums of the
  /// units written since the last flush and flush again, so a flag on disk always follows its data.
  void flush();
  /// Write the canonical result: a fresh file "<path>.tmp" with the same layout, filled chunk
  /// by chunk in grid order from "<path>.partial" (each chunk checked against its checksum; the
  /// chunks written in this session go in while the sweep runs, as soon as every earlier one is
  /// done, so that a sweep run in order leaves finish() only the flags and the summary),
  /// with the `summary` attribute (the schema's RecordSummary) computed from the data and no
  /// object times;
  /// then rename it to `path` (atomically replacing an existing result only if the run was
  /// forced) and remove the partial file. Its bytes depend only on the sweep and its results,
  /// never on the thread count, the schedule or interruptions and resumes.
  /// Before copying: InputError if `path` exists and the run was not forced, RuntimeError if
  /// the file system lacks room for the copy. On any failure the partial file stays intact
  /// (resumable, all its chunks done) and no temporary file is left.
  /// A shard file is not copied: once all of its chunks are done, the partial file (with its
  /// /progress flags and checksums, which the merge checks) is synced and renamed to `path`;
  /// RuntimeError if some of its chunks are not done.
  /// Returns the totals of the whole file (those of its `summary`; nullptr for a shard).
  /// `times`, if given, receives where the call spent its time.
  std::unique_ptr<RecordSummary> finish_records(FinishTimes* times = nullptr);
  /// finish_records() of a basin file: its totals (empty for a shard or another schema).
  ResultSummary finish(FinishTimes* times = nullptr);

 private:
  struct Impl;
  explicit ResultFile(std::unique_ptr<Impl>);
  std::unique_ptr<Impl> impl_;
};


/// Progress of a result file (complete or ".partial"), for `slipsweep status`.
struct FileStatus {
  std::string sweep_name;
  std::size_t cells_total = 0;
  std::size_t cells_done = 0;
  std::size_t units_total = 0;
  std::size_t units_done = 0;
  bool complete = false;  ///< a canonical file; for a shard: all of its chunks done, not .partial
  ShardSpec shard;               ///< the shard the file holds (count 0: not a shard file)
  std::size_t shard_units = 0;   ///< chunks of the shard
  std::size_t shard_units_done = 0;
  std::size_t shard_cells = 0;   ///< cells of the shard's chunks
  std::size_t shard_cells_done = 0;
  bool partial = false;          ///< read from "<file>.partial"
  std::string command = "run";   ///< the subcommand that computes the file: "run", or
                                 ///< "fixedpoints" for a stability atlas (RecordSchema::command)
};
FileStatus read_status(const std::string& file);

}  // namespace slipsweep
