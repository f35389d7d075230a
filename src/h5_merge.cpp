/// @file h5_merge.cpp
/// merge_shards (shard.hpp): the N shard files of a sweep joined into its canonical result.
///
/// Every shard is opened read-only and checked before anything is written: a slipsweep shard
/// file (/progress shard attributes, kShardRule) of the same sweep, kind (basin results or a
/// stability atlas: the root attribute `kind`, which selects the record schema), slipsweep
/// version and chunk layout; together exactly shards 0 .. N-1 of one N, each complete (all of
/// its chunks done, none of another shard's, not a .partial). Then write_canonical() (h5_result.hpp) writes
/// "<out>.tmp" taking chunk u from shard u mod N as stored (H5Dread_chunk / H5Dwrite_chunk),
/// verifying its checksum as it decodes it in memory; the same call that finishes a single run,
/// so the bytes are the same. The temporary file is
/// renamed to `out` in one step (publish). The shards' raw-data chunk caches are off: every
/// chunk is read exactly once, so the merge holds about one chunk of each field in memory
/// whatever N is.

#include <chrono>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "h5_result.hpp"
#include "h5_schema.hpp"
#include "h5_util.hpp"
#include "slipsweep/files.hpp"
#include "slipsweep/result_kinds.hpp"
#include "slipsweep/shard.hpp"

namespace slipsweep {
namespace fs = std::filesystem;

namespace {

/// One opened shard file.
struct Shard {
  std::string given;       ///< the path as given
  std::string name;        ///< the file opened (given, or given + ".partial")
  bool partial = false;
  ShardSpec spec;
  std::string sweep_json;  ///< the stored sweep
  std::string kind;        ///< the root attribute `kind` ("" for basin results)
  h5::ResultObjects objects;
  h5::Progress progress;
};

/// OUT.h5 of a shard file name OUT.shard-I-of-N.h5 (for the commands in the refusals).
std::string output_of(const std::string& shard_name) {
  std::string s = shard_name;
  if (s.ends_with(".partial")) s.resize(s.size() - 8);
  const auto at = s.rfind(".shard-");
  return at == std::string::npos ? "OUT.h5" : s.substr(0, at) + ".h5";
}

/// What a shard of `kind` is.
std::string kind_text(const std::string& kind) {
  const ResultKind& k = result_kind(kind);
  return "a shard of " + k.label + " (slipsweep " + k.command + ")";
}

std::string run_command(const MergeOptions& options, const Shard& s, const char* mode) {
  return "slipsweep " + result_kind(s.kind).command + " " +
         (options.sweep_path.empty() ? std::string("SWEEP.json") : options.sweep_path) +
         " --shard " + s.spec.text() + " -o " + output_of(s.given) + " " + mode;
}

void read_shard_attributes(Shard& s, hid_t fid);

/// Run `body` on shard `s`: an HDF5 failure in it (a damaged file) becomes one line naming the file.
template <class F>
void refuse_damaged(const Shard& s, F&& body) {
  try {
    body();
  } catch (const RuntimeError& e) {
    throw InputError(s.name + ": damaged, cannot be merged (" + e.what() + ")");
  }
}

/// Open `given` (or its .partial) read-only and read everything the checks need.
std::unique_ptr<Shard> open_shard(const std::string& given) {
  auto s = std::make_unique<Shard>();
  s->given = given;
  s->name = given;
  std::error_code ec;
  if (!fs::exists(given, ec)) {
    if (fs::exists(given + ".partial", ec)) s->name = given + ".partial", s->partial = true;
    else throw InputError(given + ": no such shard file (nor " + given + ".partial)");
  }
  s->partial = s->partial || given.ends_with(".partial");
  h5::Obj fapl = h5::file_access(false);
  // Each chunk is read once: no raw-data chunk cache (memory stays flat in the shard count).
  h5::check(H5Pset_cache(fapl.get(), 0, 1, 0, 0.75), "turning off the chunk cache");
  const hid_t fid = H5Fopen(s->name.c_str(), H5F_ACC_RDONLY, fapl.get());
  if (fid < 0) throw InputError(s->name + ": cannot be read (" + h5::reason() + ")");
  s->objects.file = h5::Obj(fid, H5Fclose);
  refuse_damaged(*s, [&] { read_shard_attributes(*s, fid); });
  return s;
}

/// The root and /progress attributes of a shard that the checks need.
void read_shard_attributes(Shard& sh, hid_t fid) {
  Shard* s = &sh;
  if (!h5::has_attr(fid, "sweep")) throw InputError(s->name + ": not a slipsweep result file (no 'sweep' attribute)");
  s->sweep_json = h5::read_attr_string(fid, "sweep");
  s->kind = h5::file_kind(fid);
  const std::string version =
      h5::has_attr(fid, "slipsweep_version") ? h5::read_attr_string(fid, "slipsweep_version") : "?";
  if (version != SLIPSWEEP_VERSION)
    throw InputError(s->name + ": written by slipsweep " + version + ", this is slipsweep " SLIPSWEEP_VERSION
                     ": merge with the binary that computed the shards");
  s->spec = h5::read_shard(fid, s->name);
  if (!s->spec.sharded())
    throw InputError(s->name + ": not a shard file (no /progress shard attributes): a result of the whole sweep " +
                     "needs no merge");
}

/// The shards' chunks in grid order, each verified against its checksum.
class ShardSource final : public h5::ChunkSource {
 public:
  ShardSource(std::vector<Shard*> by_index, const RecordSchema& schema, const h5::Grid& grid,
              const MergeOptions& options)
      : by_index_(std::move(by_index)), schema_(schema), grid_(grid), options_(options) {}
  bool has_unit(std::size_t) const override { return true; }
  void read_unit(std::size_t unit, Columns& out) override {
    Shard& s = *by_index_[unit % by_index_.size()];
    std::uint64_t sum = 0;
    try {
      sum = h5::read_chunk(s.objects, schema_, h5::unit_slab(grid_, unit), out);
    } catch (const RuntimeError& e) {
      damaged(s, unit, std::string(" cannot be read (") + e.what() + ")");
    }
    if (sum != s.progress.checksum.at(unit)) damaged(s, unit, " does not match its checksum");
  }
  // The chunk as stored in its shard, copied without encoding it again (verified by decoding it).
  bool read_stored(std::size_t unit, h5::StoredChunk& stored, Columns& out, std::uint64_t& checksum) override {
    const h5::Slab slab = h5::unit_slab(grid_, unit);
    if (slab.start.empty()) return false;  // 0 axes: scalar fields through read_unit
    Shard& s = *by_index_[unit % by_index_.size()];
    try {
      h5::read_stored(s.objects, schema_, slab, stored);
      checksum = h5::decode_stored(schema_, grid_, slab, stored, out, buf_);
    } catch (const RuntimeError& e) {
      damaged(s, unit, std::string(" cannot be read (") + e.what() + ")");
    }
    if (checksum != s.progress.checksum.at(unit)) damaged(s, unit, " does not match its checksum");
    return true;
  }

 private:
  /// A chunk of shard `s` that cannot be used: one line naming it and the command that computes
  /// the shard again.
  [[noreturn]] void damaged(const Shard& s, std::size_t unit, const std::string& what) const {
    throw InputError(s.name + ": chunk " + std::to_string(unit) + what +
                     ": the shard is damaged; compute it again with: " + run_command(options_, s, "--force"));
  }

  std::vector<Shard*> by_index_;
  const RecordSchema& schema_;
  const h5::Grid& grid_;
  const MergeOptions& options_;
  std::vector<unsigned char> buf_;
};

}  // namespace

MergeReport merge_shards(const std::string& out, const std::vector<std::string>& paths, const Sweep* sweep_file,
                         const MergeOptions& options) {
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  h5::quiet();
  if (paths.empty()) throw InputError("merge: no shard files given");
  std::error_code ec;
  // The lock on the output's name first (two merges into one file at once would corrupt it).
  const OutputLock lock = OutputLock::acquire(out);
  if (!options.force && entry_exists(out)) throw InputError(out + ": exists; use --force to overwrite");
  std::vector<std::string> inputs = paths;
  for (const std::string& p : paths) inputs.push_back(p + ".partial");
  if (!options.sweep_path.empty()) inputs.push_back(options.sweep_path);
  refuse_output_is_input(out, inputs, "merge: the merged file");

  // Open every shard and check that they belong together.
  std::vector<std::unique_ptr<Shard>> shards;
  for (const std::string& p : paths) shards.push_back(open_shard(p));
  const Shard& first = *shards.front();
  for (const auto& s : shards) {
    if (!options.command.empty() && result_kind(s->kind).command != options.command)
      throw InputError(s->name + ": is " + kind_text(s->kind) + ", not a shard of slipsweep " + options.command);
    if (s->kind != first.kind)
      throw InputError(first.name + " is " + kind_text(first.kind) + ", " + s->name + " is " + kind_text(s->kind) +
                       ": shards of different computations");
    if (sweep_file) {
      const std::string diff = describe_difference(s->sweep_json, sweep_file->normalized_json);
      if (!diff.empty())
        throw InputError(s->name + ": the shard was written for a different sweep than " + options.sweep_path + ": " +
                         diff);
    } else if (s->sweep_json != first.sweep_json) {
      const std::string diff = describe_difference(first.sweep_json, s->sweep_json);
      throw InputError(first.name + " and " + s->name + " are shards of different sweeps: " +
                       (diff.empty() ? "their sweep files differ in 'output' or 'description'"
                                     : diff + " (first file, second file)"));
    }
    if (s->spec.count != first.spec.count)
      throw InputError(first.name + " is shard " + first.spec.text() + ", " + s->name + " is shard " + s->spec.text() +
                       ": shards of different shard counts");
  }
  const std::size_t n = first.spec.count;
  std::vector<Shard*> by_index(n, nullptr);
  for (const auto& s : shards) {
    Shard*& slot = by_index[s->spec.index];
    if (slot) throw InputError(slot->name + " and " + s->name + " are both shard " + s->spec.text());
    slot = s.get();
  }
  for (std::size_t i = 0; i < n; ++i)
    if (!by_index[i])
      throw InputError("shard " + std::to_string(i) + " of " + std::to_string(n) + " is missing (" +
                       std::to_string(shards.size()) + " of " + std::to_string(n) + " shards given; expected " +
                       shard_path(output_of(first.given), {i, n}) + ")");

  // The sweep of the merged file: the sweep file if given (its bytes are what a run of it
  // writes), else the shards' stored sweep, kept verbatim.
  Sweep stored = sweep_file ? *sweep_file : parse_sweep(first.sweep_json, first.name + ": attribute 'sweep'");
  if (!sweep_file) stored.normalized_json = first.sweep_json;
  // The schema of the shards' kind, and the sweep of their grid (an atlas drops apex_height).
  Sweep sweep;
  const RecordSchema schema = result_kind(first.kind).schema(stored, sweep);
  h5::Grid grid;
  const std::vector<std::size_t> shape = sweep.shape();
  grid.shape.assign(shape.begin(), shape.end());

  // Each shard complete: its own chunks all done (and nobody else's), and finished.
  std::uint64_t shard_bytes = 0;
  for (Shard* s : by_index) {
    refuse_damaged(*s, [&] {
      h5::open_fields(s->objects, s->name, sweep, grid.shape, schema);
      s->progress = h5::read_progress(s->objects.file.get(), s->name, grid.shape, &s->objects);
    });
    if (s == by_index.front()) {
      grid.layout = s->progress.layout;
      grid.chunk_target = static_cast<std::size_t>(s->progress.chunk_target);
    } else if (s->progress.chunk_target != grid.chunk_target) {
      throw InputError(s->name + " has chunks of " + std::to_string(s->progress.chunk_target) + " cells, " +
                       by_index.front()->name + " of " + std::to_string(grid.chunk_target) +
                       ": not shards of one run");
    }
    std::size_t own = 0, missing = 0;
    for (std::size_t u = 0; u < s->progress.done.size(); ++u) {
      if (!s->spec.owns(u)) {
        if (s->progress.done[u])
          throw InputError(s->name + ": holds chunk " + std::to_string(u) + ", which belongs to shard " +
                           std::to_string(u % n) + " of " + std::to_string(n) + ": damaged");
        continue;
      }
      ++own;
      missing += !s->progress.done[u];
    }
    if (missing > 0 || s->partial)
      throw InputError("shard " + s->spec.text() + " is incomplete: " + s->name + " has " + std::to_string(missing) +
                       " of its " + std::to_string(own) + " chunks missing; resume it with: " +
                       run_command(options, *s, "--resume"));
    shard_bytes += fs::file_size(s->name, ec);
  }

  // Room for the merged file (no larger than the shards together) before writing it.
  const fs::path dir = fs::absolute(out, ec).parent_path();
  const fs::space_info space = fs::space(dir, ec);
  const std::uint64_t need = shard_bytes + h5::kCopyReserveBytes;
  if (!ec && space.available < need)
    throw RuntimeError(out + ": not enough free space for the merged file (needs about " +
                       std::to_string((need + (1u << 20) - 1) >> 20) + " MiB, " +
                       std::to_string(space.available >> 20) + " MiB free)");

  const std::string tmp = out + ".tmp";
  remove_stale(tmp);  // left by a killed merge (we hold the lock)
  ShardSource source(by_index, schema, grid, options);
  h5::with_path(tmp, [&] { h5::write_canonical(tmp, sweep, grid, schema, source); });
  shards.clear();  // close the shard files
  try {
    h5::publish(tmp, out, options.force);
  } catch (...) {
    fs::remove(tmp, ec);
    throw;
  }
  MergeReport report;
  report.shards = n;
  report.units = grid.layout.units.size();
  report.cells = sweep.cell_count();
  report.bytes_written = fs::file_size(out, ec);
  report.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  return report;
}

MergeReport merge_sweep_shards(const std::string& out, const Sweep& sweep, std::size_t count,
                               const MergeOptions& options) {
  if (count == 0) throw InputError("--shards 0: the shard count must be at least 1");
  if (!options.sweep_path.empty()) refuse_output_is_input(out, {options.sweep_path}, "merge: the merged file");
  std::error_code ec;
  if (!options.force && fs::exists(out, ec)) throw InputError(out + ": exists; use --force to overwrite");
  // The command that computes a missing shard: the one asked for, else that of the kind of the
  // shards present, else the default kind's.
  std::string command = options.command;
  for (std::size_t i = 0; i < count && command.empty(); ++i) {
    const std::string p = shard_path(out, {i, count});
    if (entry_exists(p)) {
      try {
        command = result_kind(open_shard(p)->kind).command;
      } catch (const InputError&) {  // refused below, when the merge reads it
      }
    }
  }
  if (command.empty()) command = result_kinds().front().command;
  std::vector<std::string> paths;
  for (std::size_t i = 0; i < count; ++i) {
    paths.push_back(shard_path(out, {i, count}));
    if (!fs::exists(paths.back(), ec) && !fs::exists(paths.back() + ".partial", ec))
      throw InputError("shard " + std::to_string(i) + " of " + std::to_string(count) + " is missing: no " +
                       paths.back() + " (nor .partial); compute it with: slipsweep " + command + " " +
                       (options.sweep_path.empty() ? std::string("SWEEP.json") : options.sweep_path) + " --shard " +
                       std::to_string(i) + "/" + std::to_string(count) + " -o " + out);
  }
  return merge_shards(out, paths, &sweep, options);
}

}  // namespace slipsweep
