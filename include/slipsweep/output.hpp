#pragma once
/// @file output.hpp
/// The HDF5 result file: one dataset per field of fields.hpp shaped like the grid, a
/// dimension-scale coordinate per axis, CF attributes, and per-chunk `done` flags so that a
/// sweep streams chunk by chunk and can resume. All HDF5 code lives in h5_output.cpp.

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

class ResultFile {
 public:
  /// Start a new result for `sweep` at `path`. Writes to "<path>.partial" until finish().
  /// Throws InputError if `path` exists and !force; RuntimeError on I/O failure.
  /// `chunk_target` is the cells per chunk / work unit (chunk_layout; 0: default_chunk_target);
  /// it is stored in the file.
  static ResultFile create(const std::string& path, const Sweep& sweep, bool force, std::size_t chunk_target = 0);
  /// Reopen "<path>.partial" of an interrupted run. Throws InputError if it is missing, not a
  /// slipsweep file, truncated, or its stored sweep differs from `sweep` (naming the difference).
  static ResultFile resume(const std::string& path, const Sweep& sweep);

  ResultFile(ResultFile&&) noexcept;
  ResultFile& operator=(ResultFile&&) noexcept;
  ~ResultFile();  ///< closes without renaming: an unfinished file stays "<path>.partial"

  const ChunkLayout& layout() const;
  /// One flag per work unit: 1 when its results are on disk.
  const std::vector<std::uint8_t>& done() const;
  /// Write the results of work unit `unit` (results.size() == unit's cell count) and mark it done
  /// (the flag is written after the data). Not thread-safe: call from one thread at a time.
  void write_unit(std::size_t unit, std::span<const RunResult> results);
  /// Flush everything written so far to disk (a checkpoint).
  void flush();
  /// Store the summary attributes, close and rename "<path>.partial" to `path`.
  void finish(const std::string& summary_json);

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
