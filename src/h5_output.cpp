/// @file h5_output.cpp
/// (The canonical copy is in h5_canonical.cpp, `status` in h5_status.cpp.)
/// The result-file protocol of output.hpp and h5_result.hpp, on the objects of h5_schema.hpp,
/// for any record schema (records.hpp): the h5 layer moves a unit's records as columns of
/// stored bytes and never looks inside them, except through the schema's RecordSummary.
///
/// A run writes "<path>.partial": write_unit() only writes a chunk's data; flush() syncs it,
/// then writes the flags and checksums of those chunks and syncs again, so a flag on disk always
/// follows its data. resume() re-reads every done chunk and recomputes those whose bytes do not
/// match their checksum (after a kill -9, metadata that HDF5 wrote out of order can leave a chunk
/// index pointing at the wrong bytes). Each chunk is encoded once, by encode_unit() (the
/// datasets' shuffle + deflate by encode_stored, one z_stream per thread) on any thread, outside
/// the writer's lock (runner_parallel.cpp), and written by write_encoded() on the writing thread:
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

}  // namespace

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
  /// Unit `unit` (just written to the partial file as `stored`, nullptr for 0 axes, its records
  /// `columns`) for `canon`.
  void offer_canon(std::size_t unit, h5::StoredChunk* stored, Columns&& columns, std::uint64_t sum) noexcept {
    if (!canon_tried) start_canon();
    if (!canon) return;
    try {
      if (unit < canon_next) {  // written again after its copy: the copy at finish() takes over
        drop_canon();
        return;
      }
      if (unit == canon_next) {
        canon->add(unit, stored, columns, sum);
        ++canon_next;
      } else {
        waiting[unit] = Waiting{stored ? std::move(*stored) : h5::StoredChunk{}, std::move(columns), sum};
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

EncodedUnit::EncodedUnit() = default;
EncodedUnit::~EncodedUnit() = default;
EncodedUnit::EncodedUnit(EncodedUnit&&) noexcept = default;
EncodedUnit& EncodedUnit::operator=(EncodedUnit&&) noexcept = default;

void ResultFile::write_columns(std::size_t unit, const Columns& columns) { write_encoded(encode_unit(unit, columns)); }

EncodedUnit ResultFile::encode_unit(std::size_t unit, Columns columns) const {
  const Impl& m = *impl_;
  m.open_check();
  const std::vector<WorkUnit>& units = m.grid.layout.units;
  if (unit >= units.size())
    throw std::out_of_range("write_unit: unit " + std::to_string(unit) + " of " + std::to_string(units.size()));
  const std::size_t n = units[unit].end - units[unit].begin;
  if (columns.cells != n)
    throw std::invalid_argument("write_unit: unit " + std::to_string(unit) + " has " + std::to_string(n) +
                                " cells, got " + std::to_string(columns.cells) + " records");
  // The chunk is encoded once, here (on the calling thread, with its own z_stream), and its
  // bytes go to the partial file and to the early canonical copy. Only the grid and the schema
  // are read (zlib, no HDF5): both are fixed from the file's opening on.
  EncodedUnit e;
  e.unit_ = unit;
  const h5::Slab slab = h5::unit_slab(m.grid, unit);
  if (!slab.start.empty()) {  // (0 axes: scalar fields, written through HDF5 by write_encoded)
    e.stored_ = std::make_unique<h5::StoredChunk>();
    std::vector<unsigned char> buf;
    // No HDF5 call here, not even with_path's quiet(): the library is not thread-safe, and
    // another thread may be inside it (write_encoded).
    try {
      e.checksum_ = h5::encode_stored(m.schema, m.grid, slab, columns, *e.stored_, buf);
    } catch (const RuntimeError& err) {
      throw RuntimeError(m.partial + ": " + err.what() + " (work unit " + std::to_string(unit) + ")");
    }
  }
  e.columns_ = std::move(columns);
  return e;
}

void ResultFile::write_encoded(EncodedUnit&& e) {
  Impl& m = *impl_;
  m.open_check();
  const std::size_t unit = e.unit_;
  const h5::Slab slab = h5::unit_slab(m.grid, unit);
  h5::with_path(m.partial, [&] {
    try {
      if (!e.stored_) {  // 0 axes: scalar fields through HDF5
        m.checksum[unit] = h5::write_chunk(m.objects, m.schema, slab, e.columns_);
      } else {
        h5::write_stored(m.objects, m.schema, slab, *e.stored_);
        m.checksum[unit] = e.checksum_;
      }
    } catch (const RuntimeError& err) {
      throw RuntimeError(std::string(err.what()) + " (work unit " + std::to_string(unit) + ")");
    }
  });
  // Before its flag: not taken for an earlier session's.
  m.offer_canon(unit, e.stored_.get(), std::move(e.columns_), m.checksum[unit]);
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

}  // namespace slipsweep
