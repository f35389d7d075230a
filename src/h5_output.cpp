/// @file h5_output.cpp
/// The result-file protocol of output.hpp and h5_result.hpp, on the objects of h5_schema.hpp,
/// for any record schema (records.hpp): the h5 layer moves a unit's records as columns of
/// stored bytes and never looks inside them, except through the schema's RecordSummary.
///
/// A run writes "<path>.partial": write_unit() only writes a chunk's data; flush() syncs it,
/// then writes the flags and checksums of those chunks and syncs again, so a flag on disk always
/// follows its data. resume() re-reads every done chunk and recomputes those whose bytes do not
/// match their checksum (after a kill -9, metadata that HDF5 wrote out of order can leave a chunk
/// index pointing at the wrong bytes). Each chunk is encoded once, by write_columns() on the
/// writing thread (encode_stored: the datasets' shuffle + deflate, one z_stream per thread), and
/// its stored bytes go to the partial file and, once every earlier unit is done, to the canonical
/// file "<path>.tmp" written while the sweep runs (CanonicalWriter; not for shards or 0 axes).
/// finish() completes that copy, or else writes "<path>.tmp" from the partial file as a
/// ChunkSource (its chunks copied as stored and verified by decoding them in memory); either
/// way it renames it to `path` and removes the partial file. A shard
/// file (/progress shard attributes) computes only its own chunks and is not copied: finish()
/// syncs it and renames the partial file to `path`; h5_merge.cpp copies the shards.
/// The partial file remembers whether the run was forced (/progress attribute `overwrite`): only
/// then may finish() replace an existing `path`. Every failing HDF5 call becomes a one-line
/// RuntimeError; HDF5's own error printing is off.

#include <fcntl.h>
#include <stdio.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <limits>
#include <map>
#include <memory>
#include <stdexcept>
#include <system_error>
#include <utility>

#include "h5_result.hpp"
#include "h5_schema.hpp"
#include "h5_util.hpp"
#include "slipsweep/files.hpp"
#include "slipsweep/output.hpp"
#include "slipsweep/result_kinds.hpp"

namespace slipsweep {
namespace h5 {
namespace fs = std::filesystem;

/// /progress attribute of a partial file: 1 when the run was forced.
constexpr const char* kOverwriteAttr = "overwrite";

namespace {

/// Keep every piece of metadata of the partial file in memory until a checkpoint flushes it:
/// chunks are written to disk as soon as they are done, and an index node evicted between
/// checkpoints could otherwise reach the disk before the end-of-file address that covers its
/// chunk, leaving (after a kill -9) an index pointing beyond the file that no rewrite can fix.
void hold_metadata_until_flush(hid_t file) {
  H5AC_cache_config_t config{};
  config.version = H5AC__CURR_CACHE_CONFIG_VERSION;
  check(H5Fget_mdc_config(file, &config), "reading the metadata cache configuration");
  config.incr_mode = H5C_incr__off;
  config.flash_incr_mode = H5C_flash_incr__off;
  config.decr_mode = H5C_decr__off;
  config.evictions_enabled = false;
  check(H5Fset_mdc_config(file, &config), "setting the metadata cache configuration");
}

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

std::string megabytes(std::uint64_t bytes) { return std::to_string((bytes + (1u << 20) - 1) >> 20) + " MiB"; }

}  // namespace

// --- the canonical copy ----------------------------------------------------------------------

void PartialFileSource::read_unit(std::size_t unit, Columns& out) {
  const std::uint64_t sum = read_chunk(objects_, schema_, unit_slab(grid_, unit), out);
  if (sum != checksum_.at(unit))
    throw RuntimeError("work unit " + std::to_string(unit) + " no longer matches its checksum");
}

bool PartialFileSource::read_stored(std::size_t unit, StoredChunk& stored, Columns& out, std::uint64_t& checksum) {
  const Slab slab = unit_slab(grid_, unit);
  if (slab.start.empty()) return false;  // 0 axes: scalar (contiguous) fields, no chunk to copy
  h5::read_stored(objects_, schema_, slab, stored);
  checksum = decode_stored(schema_, grid_, slab, stored, out, buf_);
  if (checksum != checksum_.at(unit))
    throw RuntimeError("work unit " + std::to_string(unit) + " no longer matches its checksum");
  return true;
}

CanonicalWriter::CanonicalWriter(const std::string& target, const Sweep& sweep, const Grid& grid,
                                 const RecordSchema& schema)
    : target_(target), grid_(grid), schema_(schema), out_(create_result(target, sweep, grid, schema)),
      done_(grid.layout.units.size(), 0), sums_(grid.layout.units.size(), 0), summary_(schema.new_summary()) {}

CanonicalWriter::~CanonicalWriter() {
  if (finished_) return;
  out_.close_objects();
  out_.file.close();
  std::error_code ec;
  fs::remove(target_, ec);
}

void CanonicalWriter::add(std::size_t unit, const StoredChunk* stored, const Columns& columns,
                          std::uint64_t checksum) {
  const Slab slab = unit_slab(grid_, unit);
  if (stored) write_stored(out_, schema_, slab, *stored);
  else checksum = write_chunk(out_, schema_, slab, columns);
  done_[unit] = 1;
  sums_[unit] = checksum;
  summary_->add(columns);
}

std::unique_ptr<RecordSummary> CanonicalWriter::finish(FinishTimes* times) {
  const auto start = Clock::now();
  write_progress(out_, done_, sums_);
  write_attr_string(out_.file.get(), "summary", summary_->json());
  write_attr_u8(out_.file.get(), "complete", 1);
  out_.close_objects();
  const auto synced = Clock::now();
  sync_file(out_.file.get(), target_);
  if (times) {
    times->copy += std::chrono::duration<double>(synced - start).count();
    times->sync += seconds_since(synced);
  }
  if (out_.file.close() < 0) fail("closing the file");
  finished_ = true;
  return std::move(summary_);
}

std::unique_ptr<RecordSummary> write_canonical(const std::string& target, const Sweep& sweep, const Grid& grid,
                                               const RecordSchema& schema, ChunkSource& source,
                                               FinishTimes* times) {
  const auto start = Clock::now();
  CanonicalWriter writer(target, sweep, grid, schema);
  Columns records;
  std::vector<unsigned char> buf;
  StoredChunk stored;
  // Each chunk is copied as stored: decoded once (to verify it and for the summary), never
  // encoded again. A source without stored bytes is encoded here the way HDF5's filters do.
  for (std::size_t u = 0; u < grid.layout.units.size(); ++u) {
    if (!source.has_unit(u)) continue;
    const Slab slab = unit_slab(grid, u);
    std::uint64_t sum = 0;
    if (slab.start.empty()) {  // 0 axes: scalar fields through HDF5
      source.read_unit(u, records);
      writer.add(u, nullptr, records, 0);  // the checksum of what write_chunk() stores
      continue;
    }
    if (!source.read_stored(u, stored, records, sum)) {
      source.read_unit(u, records);
      sum = encode_stored(schema, grid, slab, records, stored, buf);
    }
    writer.add(u, &stored, records, sum);
  }
  if (times) times->copy += seconds_since(start);
  return writer.finish(times);
}

void check_room_for_copy(const std::string& path, const std::string& partial, std::uint64_t available) {
  std::error_code ec;
  const std::uintmax_t size = fs::file_size(partial, ec);
  if (ec) throw RuntimeError(partial + ": cannot read the file size: " + ec.message());
  const std::uint64_t need = static_cast<std::uint64_t>(size) + kCopyReserveBytes;
  if (available < need)
    throw RuntimeError(path + ": not enough free space for the final copy (needs about " + megabytes(need) + ", " +
                       megabytes(available) + " free); the results stay in " + partial +
                       ": free space, then run again with --resume");
}

bool is_complete_result(const std::string& path) {
  try {
    Obj fapl = file_access(false);
    const hid_t fid = H5Fopen(path.c_str(), H5F_ACC_RDONLY, fapl.get());
    if (fid < 0) return false;
    Obj f(fid, H5Fclose);
    return has_attr(fid, "complete") && read_attr_u64(fid, "complete") == 1;
  } catch (const RuntimeError&) {
    return false;
  }
}

void publish(const std::string& from, const std::string& to, bool replace) {
  if (replace) {  // rename(2) replaces `to` atomically: there is always a result at `to`
    if (::rename(from.c_str(), to.c_str()) != 0)
      throw RuntimeError(from + ": cannot rename to " + to + ": " + std::strerror(errno));
    return;
  }
#ifdef RENAME_NOREPLACE
  if (::renameat2(AT_FDCWD, from.c_str(), AT_FDCWD, to.c_str(), RENAME_NOREPLACE) == 0) return;
  if (errno == EEXIST) throw InputError(to + ": exists; use --force to overwrite");
  if (errno != EINVAL && errno != ENOSYS && errno != ENOTSUP)
    throw RuntimeError(from + ": cannot rename to " + to + ": " + std::strerror(errno));
#endif
  // No RENAME_NOREPLACE here: a hard link fails if `to` exists; a file system without hard
  // links leaves a check-then-rename.
  if (::link(from.c_str(), to.c_str()) == 0) {
    ::unlink(from.c_str());
    return;
  }
  if (errno == EEXIST) throw InputError(to + ": exists; use --force to overwrite");
  std::error_code ec;
  if (fs::exists(to, ec)) throw InputError(to + ": exists; use --force to overwrite");
  if (::rename(from.c_str(), to.c_str()) != 0)
    throw RuntimeError(from + ": cannot rename to " + to + ": " + std::strerror(errno));
}

}  // namespace h5

// ---------------------------------------------------------------------------------------------
// ResultFile

namespace fs = std::filesystem;

struct ResultFile::Impl {
  OutputLock lock;               ///< on `path`, for the whole life of the file (released last)
  std::string path;
  std::string partial;
  Sweep sweep;                   ///< what the file is for (finish writes the canonical file)
  RecordSchema schema;           ///< what it stores per cell
  h5::Grid grid;
  bool overwrite = false;        ///< the run was forced: finish() may replace an existing `path`
  ShardSpec shard;               ///< the chunks this file is for (count 0: all)
  std::vector<std::uint8_t> done;       ///< in memory: committed or pending
  std::vector<std::uint64_t> checksum;  ///< of the data last written per unit (0: none)
  std::vector<hsize_t> pending;         ///< units written since the last commit
  std::size_t rejected = 0;
  bool finished = false;
  h5::ResultObjects objects;
  std::vector<unsigned char> buf;
  h5::StoredChunk stored;     ///< the unit being written
  h5::StoredChunk read_back;  ///< a unit of an earlier session, from the partial file
  Columns scratch;            ///< the records of `read_back`
  /// The canonical file "<path>.tmp", written while the sweep runs (not for shards or 0 axes):
  /// unit u goes in once units 0..u are done, so that finish() has only to complete it. Its
  /// calls are those of the copy at finish(), so it has the same bytes. nullptr once anything
  /// failed with it (a unit written again after its copy, an I/O error): finish() then copies
  /// the partial file as before.
  std::unique_ptr<h5::CanonicalWriter> canon;
  bool canon_tried = false;    ///< started on the first written unit, by the writing thread
  std::size_t canon_next = 0;  ///< units below are in `canon` or absent
  struct Waiting {
    h5::StoredChunk stored;
    Columns columns;  ///< for the summary
    std::uint64_t checksum = 0;
  };
  std::map<std::size_t, Waiting> waiting;  ///< done in this session, above canon_next

  /// Start `canon` (at the first unit written): an error only means no early copy.
  void start_canon() {
    canon_tried = true;
    if (shard.sharded() || grid.shape.empty()) return;
    try {
      canon = std::make_unique<h5::CanonicalWriter>(path + ".tmp", sweep, grid, schema);
      advance_canon(false);
    } catch (...) {
      drop_canon();
    }
  }
  void drop_canon() noexcept {
    canon.reset();
    waiting.clear();
  }
  /// Add to `canon` every unit from canon_next on that is done: waiting ones from memory, those
  /// of earlier sessions from the partial file (verified); stop at the first unit not done, or
  /// skip it when finishing.
  void advance_canon(bool finishing) {
    const std::size_t units = grid.layout.units.size();
    while (canon && canon_next < units) {
      const std::size_t u = canon_next;
      if (auto w = waiting.find(u); w != waiting.end()) {
        canon->add(u, &w->second.stored, w->second.columns, w->second.checksum);
        waiting.erase(w);
      } else if (done[u]) {
        const h5::Slab slab = h5::unit_slab(grid, u);
        h5::read_stored(objects, schema, slab, read_back);
        const std::uint64_t sum = h5::decode_stored(schema, grid, slab, read_back, scratch, buf);
        if (sum != checksum[u])
          throw RuntimeError("work unit " + std::to_string(u) + " no longer matches its checksum");
        canon->add(u, &read_back, scratch, sum);
      } else if (!finishing) {
        return;
      }
      ++canon_next;
    }
  }
  /// Unit `unit` (just written to the partial file as `stored`, its records `columns`) for `canon`.
  void offer_canon(std::size_t unit, const Columns& columns, std::uint64_t sum) noexcept {
    if (!canon_tried) start_canon();
    if (!canon) return;
    try {
      if (unit < canon_next) {  // written again after its copy: the copy at finish() takes over
        drop_canon();
        return;
      }
      if (unit == canon_next) {
        canon->add(unit, &stored, columns, sum);
        ++canon_next;
      } else {
        waiting[unit] = Waiting{stored, columns, sum};
      }
      advance_canon(false);
    } catch (...) {
      drop_canon();
    }
  }

  /// An unfinished file keeps the units written since the last checkpoint.
  ~Impl() {
    if (finished || !objects.file || pending.empty()) return;
    try {
      commit();
    } catch (...) {  // the data may not be on disk: those units are recomputed on resume
    }
  }
  void open_check() const {
    if (finished || !objects.file) throw std::logic_error(partial + ": the result file is already finished");
  }
  /// Sync the data, then write the pending units' checksums and flags, then sync again.
  void commit() {
    if (pending.empty()) {
      h5::check(H5Fflush(objects.file.get(), H5F_SCOPE_GLOBAL), "flushing (checkpoint)");
      return;
    }
    h5::sync_file(objects.file.get(), partial);
    std::sort(pending.begin(), pending.end());
    pending.erase(std::unique(pending.begin(), pending.end()), pending.end());
    std::vector<std::uint64_t> sums(pending.size());
    for (std::size_t i = 0; i < pending.size(); ++i) sums[i] = checksum[pending[i]];
    h5::write_progress_points(objects, pending, sums, 1);
    h5::sync_file(objects.file.get(), partial);
    pending.clear();
  }
  /// InputError if `path` exists and this run may not replace it (it was not forced).
  void check_not_taken(bool at_finish) const {
    if (overwrite || !entry_exists(path)) return;
    throw InputError(path + (at_finish ? ": appeared while the sweep ran" : ": exists") +
                     " and the run was not started with --force; the results stay in " + partial + ": move " +
                     path + " away, then run again with --resume");
  }
};

ResultFile::ResultFile(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
ResultFile::ResultFile(ResultFile&&) noexcept = default;
ResultFile& ResultFile::operator=(ResultFile&&) noexcept = default;
ResultFile::~ResultFile() = default;

const ChunkLayout& ResultFile::layout() const { return impl_->grid.layout; }
const RecordSchema& ResultFile::schema() const { return impl_->schema; }
const ShardSpec& ResultFile::shard() const { return impl_->shard; }
const std::vector<std::uint8_t>& ResultFile::done() const { return impl_->done; }
std::size_t ResultFile::units_rejected() const { return impl_->rejected; }
std::uint64_t ResultFile::free_bytes() const {
  std::error_code ec;
  const fs::space_info info = fs::space(impl_->partial, ec);
  return ec ? std::numeric_limits<std::uint64_t>::max() : info.available;
}

ResultFile ResultFile::create(const std::string& path, const Sweep& sweep, bool force, std::size_t chunk_target,
                              const ShardSpec& shard, const RecordSchema& schema) {
  h5::quiet();
  const std::string partial = path + ".partial";
  std::error_code ec;
  h5::check_names(path, sweep, schema);
  const fs::path parent = fs::path(path).parent_path();
  if (!parent.empty() && !fs::is_directory(parent, ec)) {
    fs::create_directories(parent, ec);
    if (ec) throw RuntimeError(path + ": cannot create the directory '" + parent.string() + "': " + ec.message());
  }
  // The lock on the output's name first: nothing is looked at, removed or created before it.
  OutputLock lock = OutputLock::acquire(path);
  if (!force && entry_exists(path)) throw InputError(path + ": exists; use --force to overwrite");
  if (!force && entry_exists(partial)) {
    require_regular_or_absent(partial, "an interrupted run");
    throw InputError(partial + ": an interrupted run exists; use --resume to continue it or --force to start over");
  }
  // Forced: the interrupted run's file (or a link planted at its name) goes, as an entry; a
  // canonical copy left by a killed command too.
  remove_stale(partial);
  remove_stale(path + ".tmp");

  auto impl = std::make_unique<Impl>();
  impl->lock = std::move(lock);
  impl->path = path;
  impl->partial = partial;
  impl->overwrite = force;
  impl->sweep = sweep;
  impl->schema = schema;
  impl->grid = h5::grid_of(sweep, chunk_target);
  impl->shard = shard;
  check_shard_count(shard, impl->grid.layout.units.size());
  impl->done.assign(impl->grid.layout.units.size(), 0);
  impl->checksum.assign(impl->grid.layout.units.size(), 0);
  try {
    h5::with_path(partial, [&] {
      impl->objects = h5::create_result(partial, sweep, impl->grid, schema);
      // Protocol state of the partial file only (the canonical copy does not have it).
      h5::Obj group = h5::open_group(impl->objects.file.get(), h5::kProgressGroup);
      h5::write_attr_u8(group.get(), h5::kOverwriteAttr, force ? 1 : 0);
      if (shard.sharded()) h5::write_shard(impl->objects.file.get(), shard);
      h5::check(H5Fflush(impl->objects.file.get(), H5F_SCOPE_GLOBAL), "flushing the new file");
      h5::hold_metadata_until_flush(impl->objects.file.get());
    });
  } catch (...) {
    OutputLock held = std::move(impl->lock);  // the file is ours until it is removed
    impl.reset();                             // close every handle first
    fs::remove(partial, ec);
    throw;
  }
  return ResultFile(std::move(impl));
}

ResultFile ResultFile::resume(const std::string& path, const Sweep& sweep, const ShardSpec& shard,
                              const RecordSchema& schema) {
  h5::quiet();
  const std::string partial = path + ".partial";
  h5::check_names(path, sweep, schema);
  OutputLock lock = OutputLock::acquire(path);
  if (!entry_exists(partial)) {
    if (entry_exists(path) && h5::is_complete_result(path))
      throw InputError(path + " is complete; nothing to resume");
    throw InputError(partial + ": nothing to resume (no interrupted run found)");
  }
  require_regular_or_absent(partial, "the interrupted run");
  remove_stale(path + ".tmp");

  auto impl = std::make_unique<Impl>();
  impl->lock = std::move(lock);
  impl->path = path;
  impl->partial = partial;
  impl->sweep = sweep;
  impl->schema = schema;
  const std::vector<std::size_t> shape = sweep.shape();
  impl->grid.shape.assign(shape.begin(), shape.end());

  const auto damaged = [&](const std::string& reason) {
    return InputError(partial + ": damaged, cannot be resumed (" + reason + "); delete it to start over");
  };
  try {
    h5::Obj fapl = h5::file_access(true);
    const hid_t fid = H5Fopen(partial.c_str(), H5F_ACC_RDWR, fapl.get());
    if (fid < 0) {
      const h5::Failure why = h5::failure();
      if (why.lock)
        throw InputError(partial + ": cannot be opened for writing (" + why.reason +
                         "); is another slipsweep run still writing it?");
      throw damaged(why.reason);
    }
    impl->objects.file = h5::Obj(fid, H5Fclose);
    h5::hold_metadata_until_flush(fid);
    const hid_t f = fid;
    if (!h5::has_attr(f, "sweep")) throw InputError(partial + ": not a slipsweep result file (no 'sweep' attribute)");
    const std::string diff = describe_difference(h5::read_attr_string(f, "sweep"), sweep.normalized_json);
    if (!diff.empty()) throw InputError(partial + ": the file was written for a different sweep: " + diff);
    // The same kind of records: a basin run does not continue an atlas, nor the reverse.
    const std::string kind = h5::file_kind(f), want = schema.kind();
    if (kind != want) {
      const ResultKind &held = result_kind(kind), &wanted = result_kind(want);
      throw InputError(partial + ": holds " + held.label + ", not " + wanted.label + "; resume it with slipsweep " +
                       held.command + " SWEEP --resume");
    }
    h5::open_fields(impl->objects, partial, sweep, impl->grid.shape, schema);
    h5::Progress progress = h5::read_progress(f, partial, impl->grid.shape, &impl->objects);
    impl->grid.layout = std::move(progress.layout);
    impl->grid.chunk_target = static_cast<std::size_t>(progress.chunk_target);
    impl->done = std::move(progress.done);
    impl->checksum = std::move(progress.checksum);
    {
      h5::Obj group = h5::open_group(f, h5::kProgressGroup);
      impl->overwrite = h5::has_attr(group.get(), h5::kOverwriteAttr) &&
                        h5::read_attr_u64(group.get(), h5::kOverwriteAttr) == 1;
    }
    impl->shard = h5::read_shard(f, partial);
    if (impl->shard.sharded() != shard.sharded() ||
        (shard.sharded() && (impl->shard.index != shard.index || impl->shard.count != shard.count)))
      throw InputError(partial + ": holds " +
                       (impl->shard.sharded() ? "shard " + impl->shard.text() : std::string("the whole sweep")) +
                       ", not " + (shard.sharded() ? "shard " + shard.text() : std::string("the whole sweep")) +
                       (impl->shard.sharded() ? "; resume it with --shard " + impl->shard.text() : std::string()));
    impl->check_not_taken(false);
    // Every done unit must read back with its checksum; the others are recomputed and their
    // flags cleared on disk (so `status` does not count them).
    std::vector<hsize_t> rejected;
    for (std::size_t u = 0; u < impl->done.size(); ++u) {
      if (!impl->done[u]) continue;
      bool ok = false;
      try {
        ok = h5::stored_checksum(impl->objects, impl->schema, h5::unit_slab(impl->grid, u), impl->buf) ==
             impl->checksum[u];
      } catch (const RuntimeError&) {  // unreadable: as good as wrong
      }
      if (!ok) {
        impl->done[u] = 0;
        impl->checksum[u] = 0;
        rejected.push_back(u);
      }
    }
    impl->rejected = rejected.size();
    h5::write_progress_points(impl->objects, rejected, std::vector<std::uint64_t>(rejected.size(), 0), 0);
    // Running again: not complete until finish().
    h5::write_attr_u8(f, "complete", 0);
    h5::delete_attr_if_present(f, "summary");
    h5::check(H5Fflush(f, H5F_SCOPE_GLOBAL), "flushing");
  } catch (const RuntimeError& e) {
    throw damaged(e.what());
  }
  return ResultFile(std::move(impl));
}

void ResultFile::write_unit(std::size_t unit, std::span<const RunResult> results) {
  if (!impl_->schema.kind().empty())
    throw std::logic_error("write_unit: basin results for a file of another schema");
  write_columns(unit, basin_columns(results));
}

void ResultFile::write_columns(std::size_t unit, const Columns& columns) {
  Impl& m = *impl_;
  m.open_check();
  const std::vector<WorkUnit>& units = m.grid.layout.units;
  if (unit >= units.size())
    throw std::out_of_range("write_unit: unit " + std::to_string(unit) + " of " + std::to_string(units.size()));
  const std::size_t n = units[unit].end - units[unit].begin;
  if (columns.cells != n)
    throw std::invalid_argument("write_unit: unit " + std::to_string(unit) + " has " + std::to_string(n) +
                                " cells, got " + std::to_string(columns.cells) + " records");
  // The chunk is encoded once, here (on the writing thread, with its own z_stream), and its
  // bytes go to the partial file and to the early canonical copy.
  const h5::Slab slab = h5::unit_slab(m.grid, unit);
  h5::with_path(m.partial, [&] {
    try {
      if (slab.start.empty()) {  // 0 axes: scalar fields through HDF5
        m.checksum[unit] = h5::write_chunk(m.objects, m.schema, slab, columns);
      } else {
        m.checksum[unit] = h5::encode_stored(m.schema, m.grid, slab, columns, m.stored, m.buf);
        h5::write_stored(m.objects, m.schema, slab, m.stored);
      }
    } catch (const RuntimeError& e) {
      throw RuntimeError(std::string(e.what()) + " (work unit " + std::to_string(unit) + ")");
    }
  });
  m.offer_canon(unit, columns, m.checksum[unit]);  // before its flag: not taken for an earlier session's
  // The flag and checksum go to disk at the next checkpoint, after the data.
  m.pending.push_back(unit);
  m.done[unit] = 1;
}

void ResultFile::flush() {
  Impl& m = *impl_;
  m.open_check();
  h5::with_path(m.partial, [&] { m.commit(); });
}

ResultSummary ResultFile::finish(FinishTimes* times) {
  const std::unique_ptr<RecordSummary> totals = finish_records(times);
  const auto* basin = dynamic_cast<const BasinSummary*>(totals.get());
  return basin != nullptr ? basin->totals : ResultSummary{};
}

std::unique_ptr<RecordSummary> ResultFile::finish_records(FinishTimes* times) {
  Impl& m = *impl_;
  m.open_check();
  FinishTimes spent;
  auto t = h5::Clock::now();
  const auto lap = [&](double& phase) {
    const auto now = h5::Clock::now();
    phase += std::chrono::duration<double>(now - t).count();
    t = now;
  };
  const std::string tmp = m.path + ".tmp";
  if (m.canon && !m.shard.sharded()) {
    // Complete the copy made while the sweep ran and publish it. The partial file's last flags
    // matter only if that fails: they are committed then, before the error leaves.
    std::unique_ptr<RecordSummary> summary;
    bool copied = false;
    try {
      m.advance_canon(true);
      summary = m.canon->finish(&spent);
      copied = true;
    } catch (...) {  // copy the partial file instead (below)
    }
    m.drop_canon();
    t = h5::Clock::now();
    if (copied) {
      try {
        m.check_not_taken(true);
        h5::publish(tmp, m.path, m.overwrite);
      } catch (...) {
        std::error_code ec;
        fs::remove(tmp, ec);
        h5::with_path(m.partial, [&] { m.commit(); });
        throw;
      }
      // Published: the partial file has served its purpose. It is removed before it is closed,
      // so that the metadata its closing writes never lands in a file that a later --resume
      // could find (a kill -9 before the removal leaves it as at its last checkpoint).
      std::error_code ec;
      fs::remove(m.partial, ec);
      m.pending.clear();
      m.objects.close_objects();
      m.objects.file.close();
      m.finished = true;
      lap(spent.publish);
      if (times) *times = spent;
      return summary;
    }
  }
  h5::with_path(m.partial, [&] { m.commit(); });
  m.check_not_taken(true);
  lap(spent.commit);
  if (m.shard.sharded()) {  // a shard is renamed, not copied: the merge makes the canonical file
    std::size_t missing = 0;
    for (std::size_t u = 0; u < m.done.size(); ++u) missing += m.shard.owns(u) && !m.done[u];
    if (missing > 0)
      throw RuntimeError(m.partial + ": cannot finish shard " + m.shard.text() + ": " + std::to_string(missing) +
                         " of its chunks are not done");
    h5::with_path(m.partial, [&] { h5::sync_file(m.objects.file.get(), m.partial); });
    lap(spent.sync);
    m.objects.close_objects();
    const herr_t closed = m.objects.file.close();
    m.finished = true;
    if (closed < 0) h5::fail(m.partial + ": closing the file");
    h5::publish(m.partial, m.path, m.overwrite);
    lap(spent.publish);
    if (times) *times = spent;
    return nullptr;
  }
  // The copy is written while the partial file exists: room for it first.
  {
    std::error_code ec;
    const fs::space_info space = fs::space(fs::absolute(m.partial, ec).parent_path(), ec);
    if (!ec) h5::check_room_for_copy(m.path, m.partial, space.available);
  }
  std::unique_ptr<RecordSummary> summary;
  h5::with_path(tmp, [&] {
    h5::PartialFileSource source(m.objects, m.schema, m.grid, m.done, m.checksum);
    summary = h5::write_canonical(tmp, m.sweep, m.grid, m.schema, source, &spent);
  });
  t = h5::Clock::now();
  std::error_code ec;
  m.objects.close_objects();
  const herr_t closed = m.objects.file.close();
  m.finished = true;
  if (closed < 0) {
    fs::remove(tmp, ec);
    h5::fail(m.partial + ": closing the file");
  }
  try {
    h5::publish(tmp, m.path, m.overwrite);
  } catch (...) {
    fs::remove(tmp, ec);
    throw;
  }
  fs::remove(m.partial, ec);
  lap(spent.publish);
  if (times) *times = spent;
  return summary;
}

// ---------------------------------------------------------------------------------------------
// Status

FileStatus read_status(const std::string& file) {
  h5::quiet();
  std::error_code ec;
  std::string name = file;
  if (!fs::exists(name, ec)) {
    if (fs::exists(file + ".partial", ec))
      name = file + ".partial";
    else
      throw InputError(file + ": no such result file (nor " + file + ".partial)");
  }
  return h5::with_path(name, [&] {
    // No file lock: `status` may look at a file a running sweep is writing (it sees the last
    // checkpoint).
    h5::Obj fapl = h5::file_access(false);
    hid_t fid = H5Fopen(name.c_str(), H5F_ACC_RDONLY, fapl.get());
    if (fid < 0) {
      const std::string reason = h5::reason();
      // Already open in this process by a ResultFile: HDF5 shares the file only when the access
      // properties match.
      h5::Obj same_as_writer = h5::file_access(true);
      fid = H5Fopen(name.c_str(), H5F_ACC_RDONLY, same_as_writer.get());
      if (fid < 0) throw InputError(name + ": cannot be read (" + reason + ")");
    }
    h5::Obj f(fid, H5Fclose);
    if (!h5::has_attr(f.get(), "sweep") || !h5::has_attr(f.get(), "title"))
      throw InputError(name + ": not a slipsweep result file (no 'sweep' attribute)");
    FileStatus st;
    st.sweep_name = h5::read_attr_string(f.get(), "title");
    // The file's kind, and the grid's shape from the kind's field with one value per cell.
    const ResultKind& kind = result_kind(h5::file_kind(f.get()));
    st.command = kind.command;
    if (st.sweep_name.ends_with(kind.title_suffix))
      st.sweep_name.resize(st.sweep_name.size() - kind.title_suffix.size());
    const std::string& first = kind.cell_field;
    if (!h5::link_exists(f.get(), first.c_str()))
      throw InputError(name + ": not a complete slipsweep result file (no dataset '" + first + "')");
    std::vector<hsize_t> shape;
    {
      h5::Obj ds = h5::open_dataset(f.get(), first);
      shape = h5::dataset_dims(ds.get(), first);
    }
    const h5::Progress progress = h5::read_progress(f.get(), name, shape, nullptr);
    st.cells_total = 1;
    for (hsize_t n : shape) st.cells_total *= static_cast<std::size_t>(n);
    st.units_total = progress.layout.units.size();
    for (std::size_t u = 0; u < progress.done.size(); ++u)
      if (progress.done[u]) {
        ++st.units_done;
        st.cells_done += progress.layout.units[u].end - progress.layout.units[u].begin;
      }
    st.complete = h5::has_attr(f.get(), "complete") && h5::read_attr_u64(f.get(), "complete") == 1;
    st.partial = name != file || name.ends_with(".partial");
    st.shard = h5::read_shard(f.get(), name);
    if (st.shard.sharded()) {
      for (std::size_t u = 0; u < progress.done.size(); ++u) {
        if (!st.shard.owns(u)) continue;
        const std::size_t cells = progress.layout.units[u].end - progress.layout.units[u].begin;
        ++st.shard_units;
        st.shard_cells += cells;
        if (progress.done[u]) ++st.shard_units_done, st.shard_cells_done += cells;
      }
      st.complete = !st.partial && st.shard_units_done == st.shard_units;
    }
    return st;
  });
}

}  // namespace slipsweep
