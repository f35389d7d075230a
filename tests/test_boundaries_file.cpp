// The boundaries result file (a registered result kind): the codec of a row's slots, the
// streamed rows against the in-memory ones, and shards merged to the single run's bytes.
#include <catch2/catch.hpp>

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
