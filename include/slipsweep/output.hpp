#pragma once
/// @file output.hpp
/// The HDF5 result file: one dataset per field of fields.hpp shaped like the grid, a
/// dimension-scale coordinate per axis, CF attributes, and per-chunk `done` flags and checksums
/// so that a sweep streams chunk by chunk and can resume. All HDF5 code lives in h5_output.cpp.

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "slipsweep/outcome.hpp"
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

class ResultFile {
 public:
  /// Start a new result for `sweep` at `path`. Writes to "<path>.partial" until finish().
  /// Throws InputError if `path` exists and !force; RuntimeError on I/O failure.
  /// `chunk_target` is the cells per chunk / work unit (chunk_layout; 0: default_chunk_target);
  /// it is stored in the file.
  static ResultFile create(const std::string& path, const Sweep& sweep, bool force, std::size_t chunk_target = 0);
  /// Reopen "<path>.partial" of an interrupted run. Throws InputError if it is missing, not a
  /// slipsweep file, truncated, or its stored sweep differs from `sweep` (naming the difference).
  /// Every unit flagged done on disk is read back and checked against its stored checksum; a
  /// mismatch or read error makes it not done (to be recomputed), see units_rejected().
  static ResultFile resume(const std::string& path, const Sweep& sweep);

  ResultFile(ResultFile&&) noexcept;
  ResultFile& operator=(ResultFile&&) noexcept;
  /// Closes without renaming: an unfinished file stays "<path>.partial". Commits the done flags
  /// of units written since the last flush() first (never throws; a failure loses only them).
  ~ResultFile();

  const ChunkLayout& layout() const;
  /// One flag per work unit: 1 when its results were written (by write_unit, or verified by
  /// resume). On disk a flag is 1 only once the unit's data was flushed (see flush()).
  const std::vector<std::uint8_t>& done() const;
  /// Units that resume() found flagged done but whose data failed verification (checksum
  /// mismatch or read error); they are not done and get recomputed. 0 for a created file.
  std::size_t units_rejected() const;
  /// Free bytes on the file system that holds the file (checked at checkpoints).
  std::uint64_t free_bytes() const;
  /// Write the results of work unit `unit` (results.size() == unit's cell count) and mark it done
  /// in done(); its flag and checksum (64-bit FNV-1a of the stored little-endian bytes of each
  /// field's part of the unit, in kFields order) go to disk at the next flush().
  /// Not thread-safe: call from one thread at a time.
  void write_unit(std::size_t unit, std::span<const RunResult> results);
  /// Checkpoint: flush the data written so far, then write the done flags and checksums of the
  /// units written since the last flush and flush again, so a flag on disk always follows its data.
  void flush();
  /// Write the canonical result: a fresh file with the same layout, filled chunk by chunk in
  /// order from "<path>.partial", with the `summary` attribute (cells, outcome counts, RK4
  /// steps) computed from the data and no object times; then remove the partial file and put
  /// the result at `path`. Its bytes depend only on the sweep and its results, never on the
  /// thread count, the schedule or interruptions and resumes.
  void finish();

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
  bool complete = false;
};
FileStatus read_status(const std::string& file);

}  // namespace slipsweep
