// Sharded sweeps (shard.hpp): --shard parsing and the Slurm variables, shard files, and the
// merge, whose output must be byte for byte the file a single run writes; each refusal names
// its problem and leaves nothing at the output.

#include <hdf5.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <catch2/catch.hpp>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <map>
#include <string>
#include <vector>

#include "slipsweep/output.hpp"
#include "slipsweep/runner.hpp"
#include "slipsweep/shard.hpp"
#include "slipsweep/sweep.hpp"
#include "support/message_of.hpp"
#include "support/synthetic.hpp"
#include "support/read_back.hpp"
#include "support/temp_dir.hpp"

namespace fs = std::filesystem;
using namespace slipsweep;
using slipsweep::test::bytes_of;
using TempDir = slipsweep::test::TempDir;

namespace {


/// A 10 x 37 plane; with 16-cell chunks (1 x 16) each row is 3 chunks (16, 16, 5): 30 chunks,
/// not a multiple of 4 or 7.
std::string plane_json(double k_last = 50000) {
  return R"({"name": "shard_plane", "model": {"m": 80, "l0": 1, "g": 9.81, "energy": 1860, "apex_height": 1},
    "axes": [{"param": "k", "linspace": [5000, )" +
         std::to_string(k_last) + R"(, 10]}, {"param": "gamma_td_deg", "linspace": [10, 40, 37]}],
    "output": "results/shard_plane.h5"})";
}
constexpr std::size_t kChunk = 16;
constexpr std::size_t kUnits = 30;

using slipsweep::test::write_unit;  // the synthetic results of support/synthetic.hpp

/// The whole sweep in one file (what `slipsweep run` writes), the reference of every merge.
void write_single(const std::string& path, const Sweep& sweep) {
  ResultFile file = ResultFile::create(path, sweep, false, kChunk);
  for (std::size_t u = 0; u < file.layout().units.size(); ++u) write_unit(file, u);
  file.finish();
}

/// Shard i of n, complete; returns its path.
std::string write_shard(const std::string& out, const Sweep& sweep, std::size_t i, std::size_t n) {
  const std::string path = shard_path(out, {i, n});
  ResultFile file = ResultFile::create(path, sweep, false, kChunk, {i, n});
  for (std::size_t u = 0; u < file.layout().units.size(); ++u)
    if (u % n == i) write_unit(file, u);
  file.finish();
  return path;
}

std::vector<std::string> write_shards(const std::string& out, const Sweep& sweep, std::size_t n) {
  std::vector<std::string> paths;
  for (std::size_t i = 0; i < n; ++i) paths.push_back(write_shard(out, sweep, i, n));
  return paths;
}


using slipsweep::test::message_of;

/// Nothing at the output after a refusal: no file, no temporary file.
void require_nothing_written(const std::string& out) {
  CHECK_FALSE(fs::exists(out));
  CHECK_FALSE(fs::exists(out + ".tmp"));
}

std::function<const char*(const char*)> env_of(std::map<std::string, std::string> vars) {
  return [vars = std::move(vars)](const char* name) {
    const auto it = vars.find(name);
    return it == vars.end() ? nullptr : it->second.c_str();
  };
}
const auto no_env = [](const char*) -> const char* { return nullptr; };

}  // namespace

TEST_CASE("shard: --shard I/N is parsed strictly", "[shard]") {
  const ShardSpec s = parse_shard("2/5", no_env);
  CHECK(s.index == 2);
  CHECK(s.count == 5);
  CHECK(s.text() == "2/5");
  CHECK(parse_shard("0/1", no_env).count == 1);
  CHECK_THAT(message_of<InputError>([] { parse_shard("3/2", no_env); }),
             Catch::Contains("'3/2'") && Catch::Contains("index 3 must be below the shard count 2"));
  CHECK_THAT(message_of<InputError>([] { parse_shard("2/2", no_env); }), Catch::Contains("shards 0 .. 1"));
  CHECK_THAT(message_of<InputError>([] { parse_shard("1/0", no_env); }),
             Catch::Contains("'1/0'") && Catch::Contains("at least 1"));
  for (const char* bad : {"x", "", "1", "/4", "1/", "-1/4", "+1/4", " 1/4", "1/4 ", "1/2/3", "1.0/4", "0x1/4",
                          "1234567890/2000000000"})
    CHECK_THAT(message_of<InputError>([&] { parse_shard(bad, no_env); }),
               Catch::Contains("--shard '" + std::string(bad) + "': expected I/N"));
}

TEST_CASE("shard: --shard slurm takes I and N from the job array", "[shard]") {
  const auto slurm = [](std::string id, std::string lo, std::string hi, std::string count) {
    return env_of({{"SLURM_ARRAY_TASK_ID", id},
                   {"SLURM_ARRAY_TASK_MIN", lo},
                   {"SLURM_ARRAY_TASK_MAX", hi},
                   {"SLURM_ARRAY_TASK_COUNT", count}});
  };
  ShardSpec s = parse_shard("slurm", slurm("3", "0", "7", "8"));
  CHECK((s.index == 3 && s.count == 8));
  s = parse_shard("slurm", slurm("12", "10", "13", "4"));  // --array=10-13: I = ID - MIN
  CHECK((s.index == 2 && s.count == 4));
  CHECK_THAT(message_of<InputError>([] { parse_shard("slurm", no_env); }),
             Catch::Contains("SLURM_ARRAY_TASK_ID is not set: not a Slurm job array task"));
  // --array=1,3 (a list, not a range): MAX - MIN + 1 = 3 != COUNT = 2.
  CHECK_THAT(message_of<InputError>([&] { parse_shard("slurm", slurm("3", "1", "3", "2")); }),
             Catch::Contains("not one contiguous range"));
  CHECK_THAT(message_of<InputError>([&] { parse_shard("slurm", slurm("x", "0", "3", "4")); }),
             Catch::Contains("SLURM_ARRAY_TASK_ID='x'"));
  CHECK_THAT(message_of<InputError>([&] {
               parse_shard("slurm", env_of({{"SLURM_ARRAY_TASK_ID", "1"}, {"SLURM_ARRAY_TASK_MIN", "0"}}));
             }),
             Catch::Contains("SLURM_ARRAY_TASK_MAX is not set"));
}

TEST_CASE("shard: file names and the interleaved assignment", "[shard]") {
  CHECK(shard_path("results/q.h5", {2, 16}) == "results/q.shard-2-of-16.h5");
  CHECK(shard_path("q", {0, 1}) == "q.shard-0-of-1.h5");
  // Every chunk belongs to exactly one shard; shard sizes differ by at most one chunk.
  for (std::size_t n : {1, 3, 4, 7, 30}) {
    std::vector<int> owners(kUnits, 0);
    std::size_t smallest = kUnits, largest = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const auto mine = shard_units({i, n}, kUnits);
      for (std::size_t u : mine) ++owners[u];
      smallest = std::min(smallest, mine.size());
      largest = std::max(largest, mine.size());
    }
    CHECK(std::all_of(owners.begin(), owners.end(), [](int c) { return c == 1; }));
    CHECK(largest - smallest <= 1);
  }
  CHECK_NOTHROW(check_shard_count({29, 30}, 30));
  CHECK_THAT(message_of<InputError>([] { check_shard_count({0, 31}, 30); }),
             Catch::Contains("only 30 chunks, so at most 30 shards"));
}

TEST_CASE("shard: merged shards are byte-identical to the single run, N = 1, 3, 4, 7", "[shard]") {
  TempDir tmp;
  const Sweep sweep = parse_sweep(plane_json(), "plane.json");
  const std::string single = tmp.file("single.h5");
  write_single(single, sweep);
  const std::string reference = bytes_of(single);
  for (std::size_t n : {1, 3, 4, 7}) {  // 30 chunks: 7 and 4 do not divide it
    INFO("N = " << n);
    const std::string out = tmp.file("m") + std::to_string(n) + ".h5";
    const std::vector<std::string> paths = write_shards(out, sweep, n);
    // A shard file holds its own chunks only, flagged done, and is complete.
    const FileStatus st = read_status(paths.back());
    CHECK(st.shard.index == n - 1);
    CHECK(st.shard.count == n);
    CHECK(st.shard_units == shard_units({n - 1, n}, kUnits).size());
    CHECK(st.units_done == st.shard_units);
    CHECK(st.shard_units_done == st.shard_units);
    CHECK(st.complete);

    // The list form, shards in any order.
    std::vector<std::string> reversed(paths.rbegin(), paths.rend());
    const MergeReport r = merge_shards(out, reversed, nullptr, {});
    CHECK(r.shards == n);
    CHECK(r.units == kUnits);
    CHECK(r.cells == 370);
    CHECK(bytes_of(out) == reference);
    // The --sweep form.
    const std::string out2 = tmp.file("s") + std::to_string(n) + ".h5";
    for (std::size_t i = 0; i < n; ++i) fs::copy_file(paths[i], shard_path(out2, {i, n}));
    merge_sweep_shards(out2, sweep, n, {false, "plane.json"});
    CHECK(bytes_of(out2) == reference);
    CHECK_FALSE(fs::exists(out + ".tmp"));
  }
  // A sweep file that differs only in "output" still merges, to the bytes its own run writes.
  const std::string moved_json = plane_json();
  const Sweep moved = parse_sweep(
      moved_json.substr(0, moved_json.find("results/")) + "elsewhere/x.h5\"}", "moved.json");
  const std::string out = tmp.file("m3.h5");
  fs::remove(out);
  merge_sweep_shards(out, moved, 3, {false, "moved.json"});
  const std::string single_moved = tmp.file("single_moved.h5");
  write_single(single_moved, moved);
  CHECK(bytes_of(out) == bytes_of(single_moved));
}

TEST_CASE("shard: run_sweep computes only the shard's chunks; resume keeps to the shard", "[shard]") {
  TempDir tmp;
  const Sweep sweep = parse_sweep(
      R"({"name": "tiny", "model": {"m": 80, "l0": 1, "g": 9.81, "energy": 1860, "apex_height": 1},
          "axes": [{"param": "k", "linspace": [5000, 50000, 8]}, {"param": "gamma_td_deg", "linspace": [10, 40, 32]}],
          "classify": {"max_strides": 3}})",
      "tiny.json");
  const std::string out = tmp.file("tiny.h5");
  const std::string single = tmp.file("single.h5");
  RunnerOptions opt;
  opt.quiet = true;
  opt.threads = 2;
  {
    ResultFile file = ResultFile::create(single, sweep, false);
    run_sweep(sweep, file, opt);
    file.finish();
  }
  const std::size_t units = chunk_layout(sweep.shape(), default_chunk_target(sweep.cell_count())).units.size();
  REQUIRE(units == 4);  // 256 cells in chunks of 64
  std::vector<std::string> paths;
  for (std::size_t i = 0; i < 3; ++i) {
    const ShardSpec spec{i, 3};
    paths.push_back(shard_path(out, spec));
    ResultFile file = ResultFile::create(paths.back(), sweep, false, 0, spec);
    const SweepSummary s = run_sweep(sweep, file, opt);
    std::size_t cells = 0;
    for (std::size_t u = 0; u < units; ++u) {
      CHECK(file.done()[u] == (u % 3 == i));
      if (u % 3 == i) cells += 64;
    }
    CHECK(s.cells == cells);
    CHECK(s.cells_total == cells);
    CHECK_FALSE(s.interrupted);
    file.finish();
    CHECK(fs::exists(paths.back()));
    CHECK_FALSE(fs::exists(paths.back() + ".partial"));
  }
  merge_shards(out, paths, nullptr, {});
  CHECK(bytes_of(out) == bytes_of(single));

  // A partial shard resumes as that shard only.
  const std::string again = tmp.file("again.h5");
  const std::string p1 = shard_path(again, {1, 3});
  { ResultFile file = ResultFile::create(p1, sweep, false, 0, {1, 3}); }  // nothing done yet
  CHECK_THAT(message_of<InputError>([&] { ResultFile::resume(p1, sweep, {2, 3}); }),
             Catch::Contains("holds shard 1/3, not shard 2/3") && Catch::Contains("--shard 1/3"));
  CHECK_THAT(message_of<InputError>([&] { ResultFile::resume(p1, sweep); }),
             Catch::Contains("holds shard 1/3, not the whole sweep"));
  const FileStatus st = read_status(p1);
  CHECK((st.partial && !st.complete && st.shard_units == 1 && st.shard_units_done == 0));
  ResultFile file = ResultFile::resume(p1, sweep, {1, 3});
  CHECK_THAT(message_of<RuntimeError>([&] { file.finish(); }), Catch::Contains("1 of its chunks are not done"));
  // Too many shards for the grid's 4 chunks.
  CHECK_THAT(message_of<InputError>([&] { ResultFile::create(shard_path(out, {0, 5}), sweep, false, 0, {0, 5}); }),
             Catch::Contains("only 4 chunks"));
}

TEST_CASE("shard: merge refuses what does not make one complete sweep, writing nothing", "[shard]") {
  TempDir tmp;
  const Sweep sweep = parse_sweep(plane_json(), "plane.json");
  const std::string out = tmp.file("plane.h5");
  const std::vector<std::string> paths = write_shards(out, sweep, 4);
  const MergeOptions opts{false, "plane.json"};

  SECTION("a missing shard, by index") {
    CHECK_THAT(message_of<InputError>([&] { merge_shards(out, {paths[0], paths[1], paths[3]}, nullptr, opts); }),
               Catch::Contains("shard 2 of 4 is missing") && Catch::Contains("plane.shard-2-of-4.h5"));
    fs::remove(paths[2]);
    CHECK_THAT(message_of<InputError>([&] { merge_sweep_shards(out, sweep, 4, opts); }),
               Catch::Contains("shard 2 of 4 is missing") &&
                   Catch::Contains("slipsweep run plane.json --shard 2/4 -o " + out));
  }
  SECTION("an incomplete shard: how many chunks are missing, and the resume command") {
    // Shard 1 of 4 owns chunks 1, 5, .., 29 (8 chunks); 3 of them written, then interrupted.
    fs::remove(paths[1]);
    {
      ResultFile file = ResultFile::create(paths[1], sweep, false, kChunk, {1, 4});
      for (std::size_t u : {1, 5, 9}) write_unit(file, u);
      file.flush();
    }
    const std::string expect = "shard 1/4 is incomplete: " + paths[1] + ".partial has 5 of its 8 chunks missing; " +
                               "resume it with: slipsweep run plane.json --shard 1/4 -o " + out + " --resume";
    CHECK(message_of<InputError>([&] { merge_sweep_shards(out, sweep, 4, opts); }) == expect);
    CHECK(message_of<InputError>([&] { merge_shards(out, paths, nullptr, opts); }) == expect);
    // All chunks done but still a .partial (stopped before its rename): also incomplete.
    {
      ResultFile file = ResultFile::resume(paths[1], sweep, {1, 4});
      for (std::size_t u = 13; u < kUnits; u += 4) write_unit(file, u);
      file.flush();
    }
    CHECK_THAT(message_of<InputError>([&] { merge_sweep_shards(out, sweep, 4, opts); }),
               Catch::Contains("has 0 of its 8 chunks missing") && Catch::Contains("--resume"));
  }
  SECTION("shards of different sweeps: the first difference") {
    const Sweep other = parse_sweep(plane_json(60000), "other.json");
    const std::string other_out = tmp.file("other.h5");
    const std::string o2 = write_shard(other_out, other, 2, 4);
    CHECK_THAT(message_of<InputError>([&] { merge_shards(out, {paths[0], paths[1], o2, paths[3]}, nullptr, opts); }),
               Catch::Contains("are shards of different sweeps") && Catch::Contains("axes") &&
                   Catch::Contains("60000"));
    CHECK_THAT(message_of<InputError>([&] { merge_sweep_shards(out, other, 4, {false, "other.json"}); }),
               Catch::Contains("written for a different sweep than other.json") && Catch::Contains("60000"));
  }
  SECTION("different shard counts") {
    const std::string three = write_shard(tmp.file("three.h5"), sweep, 1, 3);
    CHECK_THAT(message_of<InputError>([&] { merge_shards(out, {paths[0], three, paths[2], paths[3]}, nullptr, opts); }),
               Catch::Contains("is shard 0/4") && Catch::Contains("is shard 1/3") &&
                   Catch::Contains("different shard counts"));
  }
  SECTION("a shard given twice") {
    CHECK_THAT(message_of<InputError>(
                   [&] { merge_shards(out, {paths[0], paths[1], paths[1], paths[3]}, nullptr, opts); }),
               Catch::Contains("are both shard 1/4"));
  }
  SECTION("a chunk whose bytes no longer match their checksum") {
    // Chunk 6 (shard 2) rewritten behind the file's back: cell 77 gets another apex height.
    {
      const hid_t f = H5Fopen(paths[2].c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
      REQUIRE(f >= 0);
      const hid_t ds = H5Dopen2(f, "apex_height", H5P_DEFAULT);
      const hid_t space = H5Dget_space(ds);
      const hsize_t start[2] = {77 / 37, 77 % 37}, count[2] = {1, 1};
      H5Sselect_hyperslab(space, H5S_SELECT_SET, start, nullptr, count, nullptr);
      const hid_t mem = H5Screate_simple(2, count, nullptr);
      const double v = 123.0;
      REQUIRE(H5Dwrite(ds, H5T_NATIVE_DOUBLE, mem, space, H5P_DEFAULT, &v) >= 0);
      H5Sclose(mem);
      H5Sclose(space);
      H5Dclose(ds);
      H5Fclose(f);
    }
    REQUIRE((77 / 37) * 3 + (77 % 37) / 16 == 6);
    CHECK_THAT(message_of<InputError>([&] { merge_sweep_shards(out, sweep, 4, opts); }),
               Catch::Contains(paths[2] + ": chunk 6 does not match its checksum") &&
                   Catch::Contains("slipsweep run plane.json --shard 2/4 -o " + out + " --force"));
  }
  SECTION("an existing output without --force; with it, replaced") {
    { std::ofstream(out) << "old"; }
    CHECK_THAT(message_of<InputError>([&] { merge_shards(out, paths, nullptr, opts); }),
               Catch::Contains(out + ": exists; use --force"));
    CHECK(bytes_of(out) == "old");
    merge_shards(out, paths, nullptr, {true, ""});
    const std::string single = tmp.file("single.h5");
    write_single(single, sweep);
    CHECK(bytes_of(out) == bytes_of(single));
    return;
  }
  SECTION("a file that is not a shard") {
    const std::string single = tmp.file("single.h5");
    write_single(single, sweep);
    CHECK_THAT(message_of<InputError>([&] { merge_shards(out, {single}, nullptr, opts); }),
               Catch::Contains(single + ": not a shard file"));
    CHECK_THAT(message_of<InputError>([&] { merge_shards(out, {tmp.file("nope.h5")}, nullptr, opts); }),
               Catch::Contains("nope.h5: no such shard file"));
  }
  require_nothing_written(out);
}

TEST_CASE("shard: atlas shards merge to the single atlas's bytes; basin and atlas shards do not mix", "[shard]") {
  TempDir tmp;
  // The plane with an apex_height axis: the atlas drops it (3 values: the stored sweep keeps it).
  const std::string json = R"({"name": "atlas_plane", "model": {"m": 80, "l0": 1, "g": 9.81, "energy": 1860},
    "axes": [{"param": "k", "linspace": [5000, 50000, 10]}, {"param": "gamma_td_deg", "linspace": [10, 40, 37]},
             {"param": "apex_height", "values": [1.0, 1.1, 1.2]}],
    "fixed_points": {"max_fixed_points": 3}, "output": "results/atlas_plane.h5"})";
  const Sweep sweep = parse_sweep(json, "atlas.json");
  const AtlasSetup atlas = atlas_setup(sweep);
  REQUIRE(atlas.dropped);
  REQUIRE(atlas.grid.cell_count() == 370);
  const auto write = [&](const std::string& path, const ShardSpec& spec) {
    ResultFile file = ResultFile::create(path, atlas.grid, false, kChunk, spec, atlas.schema);
    REQUIRE(file.layout().units.size() == kUnits);
    for (std::size_t u = 0; u < kUnits; ++u)
      if (spec.owns(u)) slipsweep::test::write_atlas_unit(file, u, 3);
    file.finish_records();
  };
  const std::string single = tmp.file("single.h5");
  write(single, {});
  const std::string reference = bytes_of(single);
  for (std::size_t n : {2, 7}) {
    const std::string out = tmp.file("a") + std::to_string(n) + ".h5";
    std::vector<std::string> paths;
    for (std::size_t i = 0; i < n; ++i) {
      paths.push_back(shard_path(out, {i, n}));
      write(paths.back(), {i, n});
    }
    const FileStatus st = read_status(paths[1]);
    CHECK(st.command == "fixedpoints");
    CHECK(st.sweep_name == "atlas_plane");
    CHECK(st.complete);
    merge_shards(out, {paths.rbegin(), paths.rend()}, nullptr, {});
    CHECK(bytes_of(out) == reference);
    // --sweep form, with the original sweep (its apex_height axis included).
    fs::remove(out);
    MergeOptions options{false, "atlas.json", "fixedpoints"};
    const MergeReport r = merge_sweep_shards(out, sweep, n, options);
    CHECK(r.cells == 370);
    CHECK(bytes_of(out) == reference);
  }
  // Basin shards of the same sweep's grid do not join atlas shards, nor satisfy --fixedpoints.
  const std::string basin = tmp.file("basin.h5");
  const std::string basin1 = shard_path(basin, {1, 2});
  {
    ResultFile file = ResultFile::create(basin1, atlas.grid, false, kChunk, {1, 2});
    for (std::size_t u = 1; u < kUnits; u += 2) write_unit(file, u);
    file.finish();
  }
  const std::string atlas0 = shard_path(tmp.file("a2.h5"), {0, 2});
  const std::string out = tmp.file("mixed.h5");
  CHECK(message_of<InputError>([&] { merge_shards(out, {atlas0, basin1}, nullptr, {}); }) ==
        atlas0 + " is a shard of a stability atlas (slipsweep fixedpoints), " + basin1 +
            " is a shard of basin results (slipsweep run): shards of different computations");
  MergeOptions atlas_only;
  atlas_only.command = "fixedpoints";
  CHECK(message_of<InputError>([&] { merge_shards(out, {basin1}, nullptr, atlas_only); }) ==
        basin1 + ": is a shard of basin results (slipsweep run), not a shard of slipsweep fixedpoints");
  CHECK_FALSE(fs::exists(out));
  CHECK_FALSE(fs::exists(out + ".tmp"));
}
