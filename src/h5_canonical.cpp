/// @file h5_canonical.cpp
/// The canonical copy of a result file (h5_result.hpp): chunks copied as stored from a source
/// (the partial file, or the shards of a merge) into "<path>.tmp" in grid order, then published
/// by one rename; the room check before the copy.

#include <fcntl.h>
#include <stdio.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <memory>
#include <string>
#include <system_error>
#include <utility>

#include "h5_result.hpp"
#include "h5_schema.hpp"
#include "h5_util.hpp"
#include "slipsweep/output.hpp"

namespace slipsweep::h5 {
namespace fs = std::filesystem;

namespace {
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

}  // namespace slipsweep::h5
