/// @file shard.cpp
/// Shard specifications (shard.hpp): --shard parsing, the Slurm array variables, the chunk
/// assignment and the shard file names. The HDF5 side (shard files, the merge) is in
/// h5_output.cpp and h5_merge.cpp.

#include "slipsweep/shard.hpp"

#include <string>

#include "slipsweep/model.hpp"

namespace slipsweep {

namespace {

/// A decimal count without sign or spaces, below 10^9; false otherwise.
bool parse_count(const std::string& s, std::size_t& v) {
  if (s.empty() || s.size() > 9) return false;
  v = 0;
  for (char c : s) {
    if (c < '0' || c > '9') return false;
    v = v * 10 + static_cast<std::size_t>(c - '0');
  }
  return true;
}

}  // namespace

std::string ShardSpec::text() const { return std::to_string(index) + "/" + std::to_string(count); }

ShardSpec parse_shard(const std::string& text, const std::function<const char*(const char*)>& env) {
  if (text == "slurm") return shard_from_slurm(env);
  const auto slash = text.find('/');
  ShardSpec spec;
  if (slash == std::string::npos || !parse_count(text.substr(0, slash), spec.index) ||
      !parse_count(text.substr(slash + 1), spec.count))
    throw InputError("--shard '" + text + "': expected I/N with 0 <= I < N (e.g. 0/4), or slurm");
  if (spec.count == 0) throw InputError("--shard '" + text + "': the shard count N must be at least 1");
  if (spec.count > kMaxShards)
    throw InputError("--shard '" + text + "': the shard count N must be at most " + std::to_string(kMaxShards));
  if (spec.index >= spec.count)
    throw InputError("--shard '" + text + "': the shard index " + std::to_string(spec.index) +
                     " must be below the shard count " + std::to_string(spec.count) + " (shards 0 .. " +
                     std::to_string(spec.count - 1) + ")");
  return spec;
}

ShardSpec shard_from_slurm(const std::function<const char*(const char*)>& env) {
  const char* id = env("SLURM_ARRAY_TASK_ID");
  if (id == nullptr || *id == '\0')
    throw InputError("--shard slurm: SLURM_ARRAY_TASK_ID is not set: not a Slurm job array task "
                     "(submit with sbatch --array=0-(N-1), or give --shard I/N)");
  const char* names[] = {"SLURM_ARRAY_TASK_ID", "SLURM_ARRAY_TASK_MIN", "SLURM_ARRAY_TASK_MAX",
                         "SLURM_ARRAY_TASK_COUNT"};
  std::size_t v[4];
  for (int i = 0; i < 4; ++i) {
    const char* s = env(names[i]);
    if (s == nullptr)
      throw InputError(std::string("--shard slurm: ") + names[i] + " is not set (an array task has it)");
    if (!parse_count(s, v[i]))
      throw InputError(std::string("--shard slurm: ") + names[i] + "='" + s + "' is not a task number");
  }
  const std::size_t task = v[0], lo = v[1], hi = v[2], count = v[3];
  if (hi < lo || hi - lo + 1 != count || task < lo || task > hi)
    throw InputError("--shard slurm: the array's tasks " + std::to_string(lo) + "-" + std::to_string(hi) + " (" +
                     std::to_string(count) + " tasks, task " + std::to_string(task) +
                     ") are not one contiguous range: submit --array=0-(N-1), or give --shard I/N");
  return {task - lo, count};
}

void check_shard_count(const ShardSpec& spec, std::size_t units) {
  if (spec.sharded() && spec.count > units)
    throw InputError("--shard " + spec.text() + ": the sweep has only " + std::to_string(units) +
                     " chunks, so at most " + std::to_string(units) + " shards");
}

std::string shard_path(const std::string& out, const ShardSpec& spec) {
  std::string stem = out;
  if (stem.size() >= 3 && stem.compare(stem.size() - 3, 3, ".h5") == 0) stem.resize(stem.size() - 3);
  return stem + ".shard-" + std::to_string(spec.index) + "-of-" + std::to_string(spec.count) + ".h5";
}

std::vector<std::size_t> shard_units(const ShardSpec& spec, std::size_t units) {
  std::vector<std::size_t> mine;
  for (std::size_t u = 0; u < units; ++u)
    if (spec.owns(u)) mine.push_back(u);
  return mine;
}

}  // namespace slipsweep
