// run_atlas (runner.hpp): the library call behind `slipsweep fixedpoints` streams an atlas file
// whose cells are the scalar finder's, byte for byte the same at 1 and 2 threads.
#include <hdf5.h>

#include <catch2/catch.hpp>

#include <cstring>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "slipsweep/atlas.hpp"
#include "slipsweep/fixedpoints.hpp"
#include "slipsweep/output.hpp"
#include "slipsweep/runner.hpp"
#include "slipsweep/sweep.hpp"
#include "support/read_back.hpp"
#include "support/temp_dir.hpp"

using namespace slipsweep;
using slipsweep::test::TempDir;

using slipsweep::test::bytes_of;
using slipsweep::test::read_dataset;

TEST_CASE("run_atlas streams the scalar finder's fixed points, the same bytes at any thread count", "[atlas]") {
  TempDir tmp;
  const Sweep sweep = parse_sweep(R"({"name": "atlas_run", "model": {"m": 80, "l0": 1, "g": 9.81, "speed": 5,
      "apex_height": 1}, "axes": [{"param": "k", "linspace": [10000, 40000, 5]},
      {"param": "gamma_td_deg", "linspace": [18, 26, 5]}]})",
                                  "atlas_run.json");
  const AtlasSetup atlas = atlas_setup(sweep);
  const Sweep& grid = atlas.grid;
  const std::size_t cells = grid.cell_count(), kept = grid.fixed_points.max_fixed_points;
  std::vector<std::string> files;
  for (int threads : {1, 2}) {
    const std::string path = tmp.file("atlas" + std::to_string(threads) + ".h5");
    ResultFile file = ResultFile::create(path, grid, false, 0, {}, atlas.schema);
    RunnerOptions options;
    options.threads = threads;
    options.quiet = true;
    AtlasSummary session;
    const SweepSummary run = run_atlas(grid, file, options, session);
    CHECK(run.cells == cells);
    CHECK(session.cells == cells);
    CHECK_FALSE(run.interrupted);
    file.finish_records();
    files.push_back(path);
  }
  CHECK(bytes_of(files[0]) == bytes_of(files[1]));

  // Every cell as the scalar finder of one cell gives it.
  const auto count = read_dataset<std::uint8_t>(files[0], "fixed_point_count", H5T_NATIVE_UINT8, cells);
  const auto height = read_dataset<double>(files[0], "fixed_point_apex_height", H5T_NATIVE_DOUBLE, cells * kept);
  const auto stable = read_dataset<std::uint8_t>(files[0], "fixed_point_stable", H5T_NATIVE_UINT8, cells * kept);
  std::size_t points = 0, stable_points = 0;
  for (std::size_t c = 0; c < cells; ++c) {
    INFO("cell " << c);
    const FixedPointResult r = find_fixed_points(grid.cell_params(c), grid.options, grid.fixed_points);
    REQUIRE(count[c] == r.found);
    for (std::size_t i = 0; i < r.points.size() && i < kept; ++i) {
      CHECK(std::memcmp(&height[c * kept + i], &r.points[i].apex_height, sizeof(double)) == 0);
      CHECK(stable[c * kept + i] == (r.points[i].stable ? 1 : 0));
      ++points;
      stable_points += r.points[i].stable;
    }
  }
  CHECK(points > 0);
  CHECK(stable_points > 0);  // the plane crosses the self-stable band
}
