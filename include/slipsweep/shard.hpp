#pragma once
/// @file shard.hpp
/// Sharded sweeps: shard I of N computes a fixed subset of the grid's chunks (work units) into
/// its own result file OUT.shard-I-of-N.h5; `merge_shards` joins N complete shards into the
/// canonical OUT.h5, byte for byte the file a single `slipsweep run` of the sweep writes.
///
/// Assignment rule (stored in every shard file, checked by the merge): chunk u belongs to shard
/// u mod N. Chunks are contiguous runs of cells in grid order, so interleaving gives every
/// shard an even sample of every region of the grid (the cost of a cell varies smoothly over
/// the grid; docs/cluster.md gives the measured balance of the shipped sweeps).

#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "slipsweep/sweep.hpp"

namespace slipsweep {

/// Which chunks a run computes: the whole grid (count == 0) or shard `index` of `count`.
struct ShardSpec {
  std::size_t index = 0;
  std::size_t count = 0;  ///< 0: not a shard (the whole sweep)
  bool sharded() const { return count != 0; }
  /// Whether chunk `unit` belongs to this run (every chunk when not sharded).
  bool owns(std::size_t unit) const { return count == 0 || unit % count == index; }
  /// "I/N" as given to --shard.
  std::string text() const;
};

/// The largest shard count accepted (a shard is at least one chunk; a million shards of a
/// sweep is already far past any job array a scheduler takes).
inline constexpr std::size_t kMaxShards = 1000000;

/// The assignment rule's name as stored in shard files (/progress attribute shard_rule).
inline constexpr const char* kShardRule = "interleaved: chunk u belongs to shard u mod shard_count";

/// Parse the --shard value "I/N" (0 <= I < N, decimal) or "slurm" (from `env`, see
/// shard_from_slurm). InputError naming the bad text otherwise.
ShardSpec parse_shard(const std::string& text, const std::function<const char*(const char*)>& env);

/// Shard of a Slurm job array task: I = SLURM_ARRAY_TASK_ID - SLURM_ARRAY_TASK_MIN,
/// N = SLURM_ARRAY_TASK_COUNT, requiring SLURM_ARRAY_TASK_MAX - MIN + 1 == COUNT (the array is
/// one contiguous range). InputError outside an array job or for another task range.
ShardSpec shard_from_slurm(const std::function<const char*(const char*)>& env);

/// InputError unless the grid's `units` chunks can be split into spec.count shards (N <= units).
void check_shard_count(const ShardSpec& spec, std::size_t units);

/// OUT.shard-I-of-N.h5 for OUT.h5 (".h5" removed once if present, then the suffix added).
std::string shard_path(const std::string& out, const ShardSpec& spec);

/// Chunks of `units` that shard `spec` owns, in grid order.
std::vector<std::size_t> shard_units(const ShardSpec& spec, std::size_t units);

/// Options of merge_shards.
struct MergeOptions {
  bool force = false;       ///< replace an existing output
  std::string sweep_path;   ///< the sweep file the shards must match ("" in the list form); also
                            ///< named in the resume/run commands of the refusals
  std::string command = {}; ///< the shards must be of the kind this subcommand computes
                            ///< ("fixedpoints" for merge --fixedpoints); "" (the default): the
                            ///< kind is read from the files (result_kinds.hpp)
};

/// What merge_shards did.
struct MergeReport {
  std::size_t shards = 0;
  std::size_t units = 0;
  std::uint64_t cells = 0;
  std::uint64_t bytes_written = 0;  ///< size of the merged file
  double seconds = 0.0;
};

/// Write the canonical result `out` from the shard files `shards` (any order; together they
/// must be shards 0 .. N-1 of one N, all complete, of one sweep and one kind -- basin results or
/// a stability atlas, read from the files; with `sweep` given, of that sweep, the original sweep
/// file for an atlas). Every chunk is checked against its checksum while it is copied. Refusals are
/// InputError naming the problem (a missing shard and which index, an incomplete shard with its
/// missing chunk count and the command that resumes it, shards of different sweeps with the
/// first difference, different shard counts, a shard given twice, `out` existing without
/// force); a chunk that fails its checksum is a RuntimeError. On any failure nothing is left at
/// `out` (nor a temporary file); an existing `out` is replaced only if forced, in one rename.
MergeReport merge_shards(const std::string& out, const std::vector<std::string>& shards, const Sweep* sweep,
                         const MergeOptions& options);
/// merge_shards of shard_path(out, {I, count}) for I = 0 .. count-1, against `sweep` (read from
/// options.sweep_path); a shard file that is missing (nor its .partial) is an InputError naming
/// its index, its file and the command that computes it.
MergeReport merge_sweep_shards(const std::string& out, const Sweep& sweep, std::size_t count,
                               const MergeOptions& options);

}  // namespace slipsweep
