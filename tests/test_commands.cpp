// The library calls under the commands (commands.hpp, trace.hpp, choose_cell): what they write
// is checked against the scalar engine and finder cell by cell, their refusals and stops
// against the file protocol's promises.
#include <hdf5.h>

#include <catch2/catch.hpp>

#include <atomic>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "slipsweep/commands.hpp"
#include "slipsweep/fixedpoints.hpp"
#include "slipsweep/trace.hpp"
#include "support/read_back.hpp"
#include "support/temp_dir.hpp"

using namespace slipsweep;
using slipsweep::test::bytes_of;
using slipsweep::test::TempDir;

namespace {

const char* kPlane = R"({"name": "commands", "model": {"m": 80, "l0": 1, "g": 9.81, "speed": 5, "apex_height": 1},
    "axes": [{"param": "k", "linspace": [10000, 40000, 4]}, {"param": "gamma_td_deg", "linspace": [18, 26, 6]}]})";

StreamRequest quiet_request(const std::string& sweep_path, const std::string& out) {
  StreamRequest r;
  r.sweep_path = sweep_path;
  r.output = out;
  r.runner.quiet = true;
  r.runner.threads = 2;
  return r;
}

}  // namespace

TEST_CASE("run_sweep_file writes the scalar engine's result of every cell, refuses what it must", "[commands]") {
  TempDir tmp;
  const Sweep sweep = parse_sweep(kPlane, "commands.json");
  const std::string out = tmp.file("plane.h5");
  std::string target, resume;
  StreamRequest request = quiet_request(tmp.file("commands.json"), out);
  request.on_target = [&](const std::string& path, const std::string& command) { target = path, resume = command; };
  const StreamReport r = run_sweep_file(sweep, request);
  REQUIRE(r.end == StreamEnd::complete);
  CHECK(r.path == out);
  CHECK(target == out);
  CHECK(resume == "slipsweep run " + request.sweep_path + " -o " + out + " --resume");
  CHECK(r.run.cells == sweep.cell_count());
  // Every cell as simulate() gives it; the file's totals count the same outcomes.
  const std::vector<double> apex = slipsweep::test::read_dataset<double>(out, "apex_height", H5T_NATIVE_DOUBLE, sweep.cell_count());
  std::array<std::uint64_t, kOutcomeCount> counts{};
  for (std::size_t c = 0; c < sweep.cell_count(); ++c) {
    const RunResult expected = simulate(sweep.cell_params(c), sweep.options);
    ++counts[std::size_t(expected.outcome)];
    if (std::isnan(expected.apex_height)) CHECK(std::isnan(apex[c]));
    else CHECK(apex[c] == expected.apex_height);
  }
  const auto* totals = dynamic_cast<const BasinSummary*>(r.totals.get());
  REQUIRE(totals != nullptr);
  for (std::size_t o = 0; o < kOutcomeCount; ++o) CHECK(totals->totals.outcome_counts[o] == counts[o]);
  // An existing output without force, and an output that is the sweep file, are refused.
  CHECK_THROWS_AS(run_sweep_file(sweep, quiet_request(request.sweep_path, out)), InputError);
  std::ofstream(tmp.file("self.json")) << kPlane;
  CHECK_THROWS_AS(run_sweep_file(sweep, quiet_request(tmp.file("self.json"), tmp.file("self.json"))), InputError);
  CHECK(bytes_of(tmp.file("self.json")) == kPlane);
}

TEST_CASE("a stopped run_sweep_file says how to resume, and the resumed file is the uninterrupted one",
          "[commands]") {
  TempDir tmp;
  const Sweep sweep = parse_sweep(kPlane, "commands.json");
  const std::string whole = tmp.file("whole.h5"), cut = tmp.file("cut.h5");
  REQUIRE(run_sweep_file(sweep, quiet_request("commands.json", whole)).end == StreamEnd::complete);
  std::atomic<int> stop{15};  // as a SIGTERM before the first unit
  StreamRequest request = quiet_request("commands.json", cut);
  request.runner.stop = &stop;
  const StreamReport stopped = run_sweep_file(sweep, request);
  REQUIRE(stopped.end == StreamEnd::interrupted);
  CHECK(stopped.signal == 15);
  CHECK(stopped.partial.cells_done < sweep.cell_count());
  CHECK(std::filesystem::exists(cut + ".partial"));
  CHECK_FALSE(std::filesystem::exists(cut));
  CHECK(stopped.stop_message().find("resume with: slipsweep run commands.json -o " + cut + " --resume") !=
        std::string::npos);
  StreamRequest again = quiet_request("commands.json", cut);
  again.resume = true;
  REQUIRE(run_sweep_file(sweep, again).end == StreamEnd::complete);
  CHECK(bytes_of(cut) == bytes_of(whole));
}

TEST_CASE("run_atlas_file writes the scalar finder's fixed points at the atlas's default path", "[commands]") {
  TempDir tmp;
  Sweep sweep = parse_sweep(kPlane, "commands.json");
  sweep.output = tmp.file("plane.h5");
  AtlasSummary session;
  const StreamReport r = run_atlas_file(sweep, quiet_request("commands.json", ""), session);
  REQUIRE(r.end == StreamEnd::complete);
  CHECK(r.path == tmp.file("plane_fixedpoints.h5"));
  CHECK(atlas_output_path("a/b.h5") == "a/b_fixedpoints.h5");
  CHECK(atlas_output_path("b.out") == "b.out_fixedpoints.h5");
  std::uint64_t stable = 0, none = 0;
  for (std::size_t c = 0; c < sweep.cell_count(); ++c) {
    const FixedPointResult fp = find_fixed_points(sweep.cell_params(c), sweep.options, sweep.fixed_points);
    bool any = false;
    for (const FixedPoint& p : fp.points) any = any || p.stable;
    stable += any, none += fp.points.empty();
  }
  CHECK(session.cells == sweep.cell_count());
  CHECK(session.stable == stable);
  CHECK(session.none == none);
  CHECK(stable > 0);  // the plane crosses the self-stable band
}

TEST_CASE("choose_cell takes the nearest grid point, in any affine input form, and refuses outside", "[commands]") {
  const Sweep sweep = parse_sweep(kPlane, "commands.json");
  // alpha0_deg = 90 - gamma_td_deg: alpha0 = 68.3 is gamma 21.7, nearest grid value 21.2 (18 + 2 * 1.6).
  const CellChoice c = choose_cell(sweep, {{"k", 20000}, {"alpha0_deg", 68.3}});
  const std::vector<std::size_t> index = sweep.unravel(c.cell);
  CHECK(sweep.axes[0].values[index[0]] == 20000);
  CHECK(sweep.axes[1].values[index[1]] == Approx(21.2).epsilon(1e-12));
  REQUIRE(c.notes.size() == 2);
  CHECK(c.notes[0].find("is gamma_td_deg=21.7") != std::string::npos);
  CHECK(describe_cell(sweep, c.cell) == "k=20000,gamma_td_deg=21.2");
  CHECK_THROWS_WITH(choose_cell(sweep, {{"k", 50000}, {"gamma_td_deg", 20}}), Catch::Contains("outside the axis k"));
  CHECK_THROWS_WITH(choose_cell(sweep, {{"k", 20000}, {"k", 20000}}), Catch::Contains("given twice"));
  CHECK_THROWS_WITH(choose_cell(sweep, {{"k", 20000}}, "at"), Catch::Contains("gamma_td_deg"));
}

TEST_CASE("sample_return_map's curve crosses the diagonal at each fixed point the finder reports", "[commands]") {
  const Sweep sweep = parse_sweep(kPlane, "commands.json");
  const CellChoice c = choose_cell(sweep, {{"k", 20000}, {"gamma_td_deg", 22.8}});
  const ModelParams p = sweep.cell_params(c.cell);
  const ReturnMap map = sample_return_map(p, sweep.options, sweep.fixed_points, 2000);
  REQUIRE(map.apex_height_in.size() == 2000);
  CHECK(map.y_touchdown == Approx(p.l0 * std::cos(p.gamma_td)).epsilon(1e-14));
  CHECK(map.y_max == Approx(p.energy / (p.m * p.g)).epsilon(1e-14));
  REQUIRE_FALSE(map.fixed_points.points.empty());
  for (const FixedPoint& fp : map.fixed_points.points) {
    // The two samples around y*: g = P_E(y) - y changes sign between them.
    std::size_t i = 0;
    while (i + 1 < map.apex_height_in.size() && map.apex_height_in[i + 1] < fp.apex_height) ++i;
    const double g0 = map.apex_height_out[i] - map.apex_height_in[i];
    const double g1 = map.apex_height_out[i + 1] - map.apex_height_in[i + 1];
    CHECK(g0 * g1 <= 0);
  }
  CHECK(return_map_columns(map).size() == 3);
  CHECK_THROWS_AS(sample_return_map(p, sweep.options, sweep.fixed_points, 1), InputError);
}
