#pragma once
/// @file h5_result.hpp
/// The result-file protocol below ResultFile (output.hpp): the canonical copy as "write a fresh
/// file, taking chunk u from a ChunkSource in grid order", and the atomic publication of the
/// finished file. A partial file is one ChunkSource; shard files (each a partial file holding a
/// subset of the chunks) can be merged by a source that asks each shard in turn.

#include <cstddef>
#include <memory>
#include <string>
#include <vector>

#include "h5_schema.hpp"
#include "slipsweep/fields.hpp"
#include "slipsweep/output.hpp"

namespace slipsweep::h5 {

/// Provider of the finished chunks (work units) of one grid, as columns of the file's schema.
class ChunkSource {
 public:
  virtual ~ChunkSource() = default;
  /// Whether chunk `unit` is available (done).
  virtual bool has_unit(std::size_t unit) const = 0;
  /// The records of available chunk `unit`, C order within the chunk, into `out` (sized for its
  /// cells), verified; RuntimeError if it cannot be read or fails verification.
  virtual void read_unit(std::size_t unit, Columns& out) = 0;
  /// Like read_unit(), and also the chunk's bytes as stored (StoredChunk, h5_schema.hpp) and
  /// their checksum, verified by decoding them into `out`. false: this source has no stored bytes
  /// for the unit (write_canonical then encodes `out` from read_unit).
  virtual bool read_stored(std::size_t unit, StoredChunk& stored, Columns& out, std::uint64_t& checksum) {
    (void)unit, (void)stored, (void)out, (void)checksum;
    return false;
  }
};

/// The chunks of an open partial file, each checked against its known checksum on reading.
class PartialFileSource final : public ChunkSource {
 public:
  /// `objects` with the fields of `schema` open, on `grid`; `done` and `checksum` per unit.
  PartialFileSource(const ResultObjects& objects, const RecordSchema& schema, const Grid& grid,
                    const std::vector<std::uint8_t>& done, const std::vector<std::uint64_t>& checksum)
      : objects_(objects), schema_(schema), grid_(grid), done_(done), checksum_(checksum) {}
  bool has_unit(std::size_t unit) const override { return done_.at(unit) != 0; }
  void read_unit(std::size_t unit, Columns& out) override;
  bool read_stored(std::size_t unit, StoredChunk& stored, Columns& out, std::uint64_t& checksum) override;

 private:
  const ResultObjects& objects_;
  const RecordSchema& schema_;
  const Grid& grid_;
  const std::vector<std::uint8_t>& done_;
  const std::vector<std::uint64_t>& checksum_;
  std::vector<unsigned char> buf_;
};

/// Writes a canonical result file of a schema unit by unit, in increasing unit order: the part
/// of write_canonical() that both the copy at finish() and the copy made while a sweep runs use,
/// so that both give the same bytes.
class CanonicalWriter {
 public:
  /// Create `target` (truncating) with the objects of `schema` for `sweep` on `grid`; on
  /// failure no file is left.
  CanonicalWriter(const std::string& target, const Sweep& sweep, const Grid& grid, const RecordSchema& schema);
  /// An unfinished writer closes and removes its file.
  ~CanonicalWriter();
  CanonicalWriter(const CanonicalWriter&) = delete;
  CanonicalWriter& operator=(const CanonicalWriter&) = delete;
  /// Write unit `unit` (above every unit written so far): `stored` as stored, with its
  /// `checksum`, and `columns` (its records) for the summary; with `stored` nullptr (0 axes),
  /// `columns` is written through HDF5 (with the checksum of what it stores).
  void add(std::size_t unit, const StoredChunk* stored, const Columns& columns, std::uint64_t checksum);
  /// Write the flags, checksums, summary and complete = 1, sync and close the file; returns the
  /// totals of its `summary` attribute. `times`, if given, receives the time of the sync (in
  /// `sync`) and of the rest since the last add (in `copy`).
  std::unique_ptr<RecordSummary> finish(FinishTimes* times = nullptr);
  const std::string& path() const { return target_; }

 private:
  std::string target_;
  const Grid& grid_;
  const RecordSchema& schema_;
  ResultObjects out_;
  std::vector<std::uint8_t> done_;
  std::vector<std::uint64_t> sums_;
  std::unique_ptr<RecordSummary> summary_;
  bool finished_ = false;
};

/// Write the canonical result file `target` (created, truncating) of `schema` for `sweep` on
/// `grid`: every unit `source` has, in grid order (its stored bytes copied as they are,
/// H5Dwrite_chunk, or encoded by encode_stored() to the same bytes), its done flag and checksum,
/// the `summary` attribute (the schema's RecordSummary) and complete = 1; synced and closed. On
/// failure `target` is removed if this call created it. The bytes depend only on the sweep, the
/// schema, the grid and the chunks' contents. Returns the totals it stored in the `summary`
/// attribute. `times`, if given, receives the time of the copy and of the file's sync.
std::unique_ptr<RecordSummary> write_canonical(const std::string& target, const Sweep& sweep, const Grid& grid,
                                               const RecordSchema& schema, ChunkSource& source,
                                               FinishTimes* times = nullptr);

/// Bytes to have free before the canonical copy of the partial file: its size (the copy holds
/// the same chunks and objects, without the space the partial lost to rewritten metadata) plus
/// 16 MiB. RuntimeError naming `path`, the sizes and the way out unless `available` covers it.
inline constexpr std::uint64_t kCopyReserveBytes = 16ull << 20;
void check_room_for_copy(const std::string& path, const std::string& partial, std::uint64_t available);

/// Rename `from` to `to` in one step: replacing an existing `to` only if `replace`, else
/// InputError if `to` exists. RuntimeError on other failures.
void publish(const std::string& from, const std::string& to, bool replace);

/// Whether `path` is a finished slipsweep result file (root attribute `complete` = 1); false
/// for anything it cannot open or read.
bool is_complete_result(const std::string& path);

}  // namespace slipsweep::h5
