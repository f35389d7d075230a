// The boundaries result file (a registered result kind): the codec of a row's slots, the
// streamed rows against the in-memory ones, and shards merged to the single run's bytes.
#include <catch2/catch.hpp>
#include <hdf5.h>

#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iterator>
#include <string>

#include "slipsweep/boundaries.hpp"
#include "slipsweep/output.hpp"
#include "slipsweep/result_kinds.hpp"
#include "slipsweep/shard.hpp"
#include "support/temp_dir.hpp"

using namespace slipsweep;

namespace {

std::string bytes_of(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

// Three rows of the Seyfarth plane at 5 m/s on a coarse axis (flip .. fold each).
const char* kJson = R"({"name": "bnd_file", "model": {"m": 80, "l0": 1, "g": 9.81, "energy": 1784.8, "apex_height": 1},
  "axes": [{"param": "k", "values": [15000, 20000, 30000]}, {"param": "gamma_td_deg", "linspace": [10, 40, 16]}],
  "output": "results/bnd_file.h5"})";

}  // namespace

TEST_CASE("boundaries file: the codec keeps a row's records and subsamples long branches with their ends",
          "[boundaries][boundaries-file]") {
  RowBoundaries r;
  r.boundaries = {{21.5, BoundaryKind::flip, 0.95, 5.1, -1.0, 0.0, true},
                  {23.5, BoundaryKind::fold, 0.97, 5.0, 1.0, 0.0, false}};
  r.stable = {{21.5, 23.5, BoundaryKind::flip, BoundaryKind::fold}};
  r.branches.resize(2);
  for (int i = 0; i < 1500; ++i) r.branches[i < 700 ? 0 : 1].push_back({double(i), 1.0 + i, 5.0, 0.5, i % 2 == 0, 0.0});
  r.strides = 123, r.steps = 4567, r.two_dimensional = true;
  const std::vector<RowBoundaries> back = boundary_rows(boundary_columns({&r, 1}));
  REQUIRE(back.size() == 1);
  const RowBoundaries& b = back[0];
  REQUIRE(b.boundaries.size() == 2);
  CHECK(b.boundaries[1].value == 23.5);
  CHECK(b.boundaries[1].kind == BoundaryKind::fold);
  CHECK(b.boundaries[0].stable_above);
  CHECK(!b.boundaries[1].stable_above);
  REQUIRE(b.stable.size() == 1);
  CHECK(b.stable[0].hi_kind == BoundaryKind::fold);
  CHECK((b.strides == 123 && b.steps == 4567 && b.two_dimensional));
  REQUIRE(b.branches.size() == 2);
  CHECK(b.branches[0].size() + b.branches[1].size() == kMaxRowBranchPoints);
  CHECK(b.branches[0].front().param == 0.0);    // both ends kept
  CHECK(b.branches[1].back().param == 1499.0);
}

TEST_CASE("boundaries file: streamed rows equal find_boundaries', shards merge to the single run's bytes",
          "[boundaries][boundaries-file]") {
  test::TempDir tmp("bnd_file");
  const Sweep sweep = parse_sweep(kJson, "bnd_file.json");
  const BoundarySetup setup = boundaries_setup(sweep);
  REQUIRE(setup.rows.cell_count() == 3);
  REQUIRE(result_kind(kBoundariesKind).command == "boundaries");
  const BoundaryResult mem = find_boundaries(sweep, {2, true});
  RunnerOptions options;
  options.quiet = true;
  const auto run = [&](const std::string& path, const ShardSpec& spec, int threads) {
    ResultFile file = ResultFile::create(path, setup.rows, false, 1, spec, setup.schema);
    options.threads = threads;
    std::vector<std::pair<std::size_t, RowBoundaries>> session;
    run_boundaries(setup, file, options, session);
    file.finish_records();
    return session;
  };
  const std::string single = tmp.file("single.h5");
  const BoundaryResult streamed = boundary_report(setup, run(single, {}, 2));
  REQUIRE(streamed.rows.size() == 3);
  for (std::size_t i = 0; i < 3; ++i) {
    REQUIRE(streamed.rows[i].boundaries.size() == mem.rows[i].boundaries.size());
    for (std::size_t j = 0; j < mem.rows[i].boundaries.size(); ++j)
      CHECK(streamed.rows[i].boundaries[j].value == mem.rows[i].boundaries[j].value);
    CHECK(describe_row(streamed, i) == describe_row(mem, i));
  }
  for (std::size_t n : {2u, 3u}) {
    const std::string out = tmp.file("merged" + std::to_string(n) + ".h5");
    std::vector<std::string> shards;
    for (std::size_t i = 0; i < n; ++i) {
      const ShardSpec spec{i, n};
      shards.push_back(shard_path(out, spec));
      const auto rows = run(shards.back(), spec, int(1 + i % 2));
      CHECK(rows.size() == (3 - i + n - 1) / n);  // the rows u with u mod n == i
    }
    MergeOptions merge;
    merge.command = "boundaries";
    merge_shards(out, shards, &sweep, merge);
    CHECK(bytes_of(out) == bytes_of(single));
  }
  const FileStatus st = read_status(single);
  CHECK(st.command == "boundaries");
  CHECK((st.cells_total == 3 && st.cells_done == 3 && st.complete));
}

namespace {

// At 5 m/s the band leaves gamma_td_deg [36, 40] between k = 6300 and 6600 (test_boundaries.cpp
// checks the limit against the reference's flip).
const char* kExistJson = R"({"name": "bnd_exist", "model": {"m": 80, "l0": 1, "g": 9.81, "energy": 1784.8, "apex_height": 1},
  "axes": [{"param": "k", "values": [6000, 6300, 6600, 7000]}, {"param": "gamma_td_deg", "linspace": [36, 40, 17]}],
  "output": "results/bnd_exist.h5"})";

/// The root attribute `summary` of a result file (a fixed-length string; "" when it has none).
std::string summary_of(const std::string& path) {
  const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  REQUIRE(f >= 0);
  if (H5Aexists(f, "summary") <= 0) {  // a shard: no summary
    H5Fclose(f);
    return {};
  }
  const hid_t a = H5Aopen(f, "summary", H5P_DEFAULT);
  REQUIRE(a >= 0);
  const hid_t t = H5Aget_type(a);
  std::string s(H5Tget_size(t), '\0');
  REQUIRE(H5Aread(a, t, s.data()) >= 0);
  H5Tclose(t), H5Aclose(a), H5Fclose(f);
  s.resize(std::strlen(s.c_str()));
  return s;
}

/// The number after `"key": ` at or after `from` in `s`.
double number_after(const std::string& s, const std::string& key, std::size_t from = 0) {
  const std::size_t at = s.find("\"" + key + "\": ", from);
  REQUIRE(at != std::string::npos);
  return std::strtod(s.c_str() + at + key.size() + 4, nullptr);
}

}  // namespace

TEST_CASE("boundaries file: a complete file's summary holds the report's existence limits",
          "[boundaries][boundaries-file]") {
  test::TempDir tmp("bnd_exist");
  const Sweep sweep = parse_sweep(kExistJson, "bnd_exist.json");
  const BoundarySetup setup = boundaries_setup(sweep);
  const BoundaryResult mem = find_boundaries(sweep, {2, true});
  REQUIRE(mem.existence.size() == 1);
  RunnerOptions options;
  options.quiet = true, options.threads = 2;
  const auto run = [&](const std::string& path, const ShardSpec& spec) {
    ResultFile file = ResultFile::create(path, setup.rows, false, 1, spec, setup.schema);
    std::vector<std::pair<std::size_t, RowBoundaries>> session;
    run_boundaries(setup, file, options, session);
    file.finish_records();
    return session;
  };
  const std::string single = tmp.file("single.h5");
  const BoundaryResult report = boundary_report(setup, run(single, {}), 2);
  REQUIRE(report.existence.size() == 1);
  const std::string summary = summary_of(single);
  INFO(summary);
  CHECK(summary.find("\"existence_limits\": " + existence_json(report.existence) + "}") != std::string::npos);
  // the stored limit reads back to the report's bits (and the in-memory run's)
  const std::size_t at = summary.find("\"existence_limits\"");
  REQUIRE(at != std::string::npos);
  const double value = number_after(summary, "value", at);
  CHECK(value == report.existence[0].value);
  CHECK(value == mem.existence[0].value);
  CHECK(number_after(summary, "row_lo", at) == 6300.0);
  CHECK(number_after(summary, "row_hi", at) == 6600.0);
  CHECK(summary.find("\"stable_above\": true", at) != std::string::npos);
  // between the last row without a stable interval and the first with one
  REQUIRE(mem.rows[1].stable.empty());
  REQUIRE_FALSE(mem.rows[2].stable.empty());
  CHECK((value > 6300.0 && value < 6600.0));
  // and a limit to 1e-6 relative: a row just below it has no stable interval, one just above has
  for (const double k : {value * (1 - 3e-6), value * (1 + 3e-6)}) {
    Sweep one = sweep;
    one.axes.front().values = {k};
    const BoundaryResult r = find_boundaries(one, {2, true});
    REQUIRE(r.rows.size() == 1);
    CHECK(r.rows[0].stable.empty() == (k < value));
  }
  // shards lack rows: no limits (nor summaries); merged, the single run's bytes, limits included
  const std::string out = tmp.file("merged.h5");
  std::vector<std::string> shards;
  for (std::size_t i = 0; i < 2; ++i) {
    shards.push_back(shard_path(out, {i, 2}));
    run(shards.back(), {i, 2});
    CHECK(summary_of(shards.back()).find("existence_limits") == std::string::npos);
  }
  MergeOptions merge;
  merge.command = "boundaries";
  merge_shards(out, shards, &sweep, merge);
  CHECK(bytes_of(out) == bytes_of(single));
}
