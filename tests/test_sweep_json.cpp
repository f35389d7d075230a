// The JSON sweep format: validation messages, grid expansion, normalized round trip,
// sweep comparison, output size, chunk layout, nearest cell and the shipped sweep files.

#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <fstream>
#include <numbers>
#include <string>
#include <utility>
#include <vector>

#include "slipsweep/atlas.hpp"
#include "slipsweep/fields.hpp"
#include "slipsweep/sweep.hpp"
#include "support/sweep_text.hpp"

using namespace slipsweep;
using slipsweep::test::doc;
using slipsweep::test::error_of;
using Catch::Matchers::Contains;
using Catch::Matchers::StartsWith;

namespace {

constexpr double kPi = std::numbers::pi;

/// The model object: a complete valid parameter set with `changes` applied ("DROP" removes a key).
std::string model(std::vector<std::pair<std::string, std::string>> changes = {}) {
  std::vector<std::pair<std::string, std::string>> p = {{"m", "80"},      {"l0", "1"},        {"g", "9.81"},
                                                        {"k", "20000"},   {"gamma_td_deg", "22"},
                                                        {"energy", "1860"}, {"apex_height", "1"}};
  for (const auto& [key, value] : changes) {
    auto it = std::find_if(p.begin(), p.end(), [&](const auto& kv) { return kv.first == key; });
    if (value == "DROP") {
      if (it != p.end()) p.erase(it);
    } else if (it != p.end()) {
      it->second = value;
    } else {
      p.emplace_back(key, value);
    }
  }
  std::string s = "{";
  for (const auto& [key, value] : p) s += (s.size() > 1 ? ", \"" : "\"") + key + "\": " + value;
  return s + "}";
}

/// The message starts with "t.json: <path>: " and contains every part.
void require_error(const std::string& text, const std::string& path, std::vector<std::string> parts) {
  const std::string msg = error_of(text);
  INFO("message: " << msg);
  CHECK_THAT(msg, StartsWith("t.json: " + path + ": "));
  for (const std::string& part : parts) CHECK_THAT(msg, Contains(part));
}

void require_same(const Sweep& a, const Sweep& b) {
  CHECK(a.name == b.name);
  CHECK(a.output == b.output);
  CHECK(a.normalized_json == b.normalized_json);
  for (const ParamInfo& info : kParams) {
    INFO(info.name);
    CHECK(param_value(a.base, info.param) == param_value(b.base, info.param));
  }
  REQUIRE(a.axes.size() == b.axes.size());
  for (std::size_t i = 0; i < a.axes.size(); ++i) {
    CHECK(a.axes[i].name == b.axes[i].name);
    CHECK(a.axes[i].param == b.axes[i].param);
    CHECK(a.axes[i].to_si == b.axes[i].to_si);
    CHECK(a.axes[i].offset == b.axes[i].offset);
    CHECK(a.axes[i].conversion == b.axes[i].conversion);
    CHECK(a.axes[i].units == b.axes[i].units);
    CHECK(a.axes[i].values == b.axes[i].values);
  }
  for (const auto& opt : kIntegratorOptions) {
    INFO(opt.key);
    CHECK(opt.get(a.options.integrator) == opt.get(b.options.integrator));
  }
  for (const auto& opt : kClassifyOptions) {
    INFO(opt.key);
    CHECK(opt.get(a.options.classify) == opt.get(b.options.classify));
  }
}

std::filesystem::path sweeps_dir() { return std::filesystem::path(__FILE__).parent_path().parent_path() / "sweeps"; }

Axis values_axis(const std::string& name, Param p, std::vector<double> v) { return Axis{name, p, 1.0, "", std::move(v)}; }

}  // namespace

// ---- validation messages ------------------------------------------------------------------

TEST_CASE("sweep json: syntax errors name the byte", "[sweep_json]") {
  // `{"name" "x"}`: the unexpected string token "x" ends at the 11th byte
  require_error(R"({"name" "x"})", "(root)", {"invalid JSON", "byte 11", "line 1, column 11"});
  // a trailing comma: the '}' after it is the 20th byte
  require_error(R"({"model": {"m": 80,}})", "(root)", {"invalid JSON", "byte 20"});
  require_error("", "(root)", {"invalid JSON", "byte 1"});
}

TEST_CASE("sweep json: duplicate keys", "[sweep_json]") {
  require_error(R"({"model": {"m": 80, "m": 90}})", "model", {"duplicate key 'm'"});
  // the index of the array element is tracked through nested arrays
  require_error(doc(model({{"k", "DROP"}, {"energy", "DROP"}}),
                    R"("axes": [{"param": "k", "linspace": [1, 2, 3]}, {"param": "energy", "values": [[1]], "param": "x"}])"),
                "axes[1]", {"duplicate key 'param'"});
}

TEST_CASE("sweep json: unknown keys suggest the closest name", "[sweep_json]") {
  SECTION("root") { require_error(doc(model(), R"("axis": [])"), "(root)", {"unknown key 'axis'; did you mean 'axes'?"}); }
  SECTION("model, by synonym") {
    require_error(doc(model({{"stifness", "3"}})), "model", {"unknown key 'stifness'; did you mean 'k'?"});
    require_error(doc(model({{"mass", "3"}})), "model", {"unknown key 'mass'; did you mean 'm'?"});
  }
  SECTION("model, by spelling") {
    require_error(doc(model({{"gamma_td_degree", "3"}})), "model", {"unknown key 'gamma_td_degree'; did you mean 'gamma_td_deg'?"});
    require_error(doc(model({{"apex_hieght", "3"}})), "model", {"'apex_hieght'; did you mean 'apex_height'?"});
  }
  SECTION("axis") {
    require_error(doc(model({{"k", "DROP"}}), R"("axes": [{"param": "k", "linspac": [1, 2, 3]}])"), "axes[0]",
                  {"unknown key 'linspac'; did you mean 'linspace'?"});
  }
  SECTION("axis parameter") {
    require_error(doc(model({{"k", "DROP"}}), R"("axes": [{"param": "stiffnes", "values": [1]}])"), "axes[0].param",
                  {"unknown parameter 'stiffnes'; did you mean 'k'?"});
  }
  SECTION("integrator") {
    require_error(doc(model(), R"("integrator": {"dtt": 1e-4})"), "integrator", {"unknown key 'dtt'; did you mean 'dt'?"});
  }
  SECTION("classify") {
    require_error(doc(model(), R"("classify": {"max_stride": 5})"), "classify",
                  {"unknown key 'max_stride'; did you mean 'max_strides'?"});
  }
}

TEST_CASE("sweep json: wrong types", "[sweep_json]") {
  SECTION("root") { require_error("[1]", "(root)", {"expected an object, got array [1]"}); }
  SECTION("number") {
    require_error(doc(model({{"k", "\"abc\""}})), "model.k", {"expected a number, got string \"abc\""});
    require_error(doc(model({{"m", "true"}})), "model.m", {"expected a number, got boolean true"});
    require_error(doc(model({{"m", "null"}})), "model.m", {"expected a number, got null"});
  }
  SECTION("string") {
    require_error(doc(model(), R"("name": 5)"), "name", {"expected a string, got number 5"});
    require_error(doc(model(), R"("output": ["a"])"), "output", {"expected a string, got array [\"a\"]"});
    require_error(doc(model(), R"("name": "")"), "name", {"must not be empty"});
  }
  SECTION("object") {
    require_error(R"({"model": [80]})", "model", {"expected an object, got array [80]"});
    require_error(doc(model(), R"("integrator": 3)"), "integrator", {"expected an object, got number 3"});
    require_error(doc(model({{"k", "DROP"}}), R"("axes": ["k"])"), "axes[0]", {"expected an object, got string \"k\""});
  }
  SECTION("array") {
    require_error(doc(model(), R"("axes": {"param": "k"})"), "axes", {"expected an array, got object"});
    require_error(doc(model({{"k", "DROP"}}), R"("axes": [{"param": "k", "values": 7}])"), "axes[0].values",
                  {"expected an array, got number 7"});
  }
  SECTION("integer") {
    require_error(doc(model({{"k", "DROP"}}), R"("axes": [{"param": "k", "linspace": [1, 2, 2.5]}])"),
                  "axes[0].linspace[2]", {"expected an integer, got 2.5"});
    require_error(doc(model(), R"("classify": {"max_strides": "10"})"), "classify.max_strides",
                  {"expected an integer, got string \"10\""});
    require_error(doc(model(), R"("classify": {"max_period": 1.5})"), "classify.max_period", {"expected an integer, got 1.5"});
  }
  SECTION("axis value") {
    require_error(doc(model({{"k", "DROP"}}), R"("axes": [{"param": "k", "values": [1000, "x"]}])"), "axes[0].values[1]",
                  {"expected a number, got string \"x\""});
  }
  SECTION("an integral float is an integer") {
    const Sweep s = parse_sweep(doc(model({{"k", "DROP"}}), R"("axes": [{"param": "k", "linspace": [1, 2, 3.0]}], "classify": {"max_strides": 2e1})"), "t.json");
    CHECK(s.axes[0].values.size() == 3);
    CHECK(s.options.classify.max_strides == 20);
  }
}

TEST_CASE("sweep json: missing parameters and keys", "[sweep_json]") {
  require_error(doc(model({{"k", "DROP"}})), "model", {"missing parameter 'k'"});
  require_error(doc(model({{"energy", "DROP"}})), "model", {"missing parameter 'energy'"});
  require_error(doc(model({{"gamma_td_deg", "DROP"}})), "model", {"missing parameter 'gamma_td' (or gamma_td_deg or alpha0 or alpha0_deg)"});
  require_error(R"({"name": "x"})", "(root)", {"missing key 'model'"});
  require_error(doc(model({{"k", "DROP"}}), R"("axes": [{"values": [1]}])"), "axes[0]", {"missing key 'param'"});
}

TEST_CASE("sweep json: model rules on fixed parameters", "[sweep_json]") {
  require_error(doc(model({{"m", "0"}})), "model.m", {"m = 0", "must be > 0"});
  require_error(doc(model({{"l0", "-1"}})), "model.l0", {"l0 = -1", "must be > 0"});
  require_error(doc(model({{"g", "0"}})), "model.g", {"g = 0", "must be > 0"});
  require_error(doc(model({{"k", "-3"}})), "model.k", {"k = -3", "must be > 0"});
  require_error(doc(model({{"c", "-0.5"}})), "model.c", {"c = -0.5", "must be >= 0"});
  require_error(doc(model({{"apex_height", "0"}})), "model.apex_height", {"apex_height = 0", "must be > 0"});
}

TEST_CASE("sweep json: integrator and classify rules", "[sweep_json]") {
  require_error(doc(model(), R"("integrator": {"dt": 0})"), "integrator.dt", {"dt = 0", "must be > 0"});
  require_error(doc(model(), R"("integrator": {"dt": -0.5})"), "integrator.dt", {"dt = -0.5", "must be > 0"});
  require_error(doc(model(), R"("integrator": {"event_tol": -2})"), "integrator.event_tol", {"event_tol = -2", "must be > 0"});
  require_error(doc(model(), R"("integrator": {"dt": 0.001, "event_tol": 0.002})"), "integrator.event_tol",
                {"event_tol = 0.002", "must be < dt"});
  require_error(doc(model(), R"("integrator": {"dt": 0.005, "event_tol": 0.005})"), "integrator.event_tol",
                {"event_tol = 0.005", "must be < dt"});
  require_error(doc(model(), R"("integrator": {"stance_timeout_periods": 0})"), "integrator.stance_timeout_periods",
                {"stance_timeout_periods = 0"});
  require_error(doc(model(), R"("classify": {"max_strides": 0})"), "classify.max_strides", {"max_strides = 0", "must be >= 1"});
  require_error(doc(model(), R"("classify": {"max_strides": -4})"), "classify.max_strides", {"max_strides = -4", "must be >= 1"});
  require_error(doc(model(), R"("classify": {"max_period": 0})"), "classify.max_period", {"max_period = 0", "1..64"});
  require_error(doc(model(), R"("classify": {"max_period": 65})"), "classify.max_period", {"max_period = 65", "1..64"});
  require_error(doc(model(), R"("classify": {"max_period": 5000000000})"), "classify.max_period",
                {"max_period = 5000000000", "1..64"});
  require_error(doc(model(), R"("classify": {"periodic_tol": -1})"), "classify.periodic_tol", {"periodic_tol = -1"});
  require_error(doc(model(), R"("classify": {"max_apex_height": 0})"), "classify.max_apex_height", {"max_apex_height = 0"});
  // the limits themselves are valid
  const Sweep s = parse_sweep(doc(model(), R"("classify": {"max_period": 64, "max_strides": 1})"), "t.json");
  CHECK(s.options.classify.max_period == 64);
  CHECK(s.options.classify.max_strides == 1);
}

TEST_CASE("sweep json: axis counts and forms", "[sweep_json]") {
  const std::string m = model({{"k", "DROP"}});
  require_error(doc(m, R"("axes": [{"param": "k", "linspace": [1, 2, 0]}])"), "axes[0].linspace[2]",
                {"count = 0", "must be an integer >= 1"});
  require_error(doc(m, R"("axes": [{"param": "k", "logspace": [1, 2, -3]}])"), "axes[0].logspace[2]",
                {"count = -3", "must be an integer >= 1"});
  require_error(doc(m, R"("axes": [{"param": "k", "linspace": [1, 2, 134217729]}])"), "axes[0].linspace[2]",
                {"count = 134217729", "2^27"});
  require_error(doc(m, R"("axes": [{"param": "k", "linspace": [1, 2]}])"), "axes[0].linspace",
                {"expected [start, stop, count], got [1,2]"});
  require_error(doc(m, R"("axes": [{"param": "k", "values": []}])"), "axes[0].values", {"must not be empty"});
  require_error(doc(m, R"("axes": [{"param": "k"}])"), "axes[0]", {"give one of values, linspace, logspace"});
  require_error(doc(m, R"("axes": [{"param": "k", "values": [1], "linspace": [1, 2, 2]}])"), "axes[0]",
                {"give only one of", "values", "linspace"});
  require_error(doc(m, R"("axes": [{"param": "k", "logspace": [-1, 10, 3]}])"), "axes[0].logspace[0]",
                {"start = -1", "must be > 0 for logspace"});
  require_error(doc(m, R"("axes": [{"param": "k", "logspace": [1, 0, 3]}])"), "axes[0].logspace[1]",
                {"stop = 0", "must be > 0 for logspace"});
}

TEST_CASE("sweep json: touchdown angle limit in the units written", "[sweep_json]") {
  require_error(doc(model({{"gamma_td_deg", "90"}})), "model.gamma_td_deg", {"gamma_td_deg = 90:", "< 90"});
  require_error(doc(model({{"gamma_td_deg", "-91.5"}})), "model.gamma_td_deg", {"gamma_td_deg = -91.5", "< 90"});
  require_error(doc(model({{"gamma_td_deg", "DROP"}, {"gamma_td", "1.6"}})), "model.gamma_td", {"gamma_td = 1.6", "pi/2"});
  const std::string m = model({{"gamma_td_deg", "DROP"}});
  require_error(doc(m, R"("axes": [{"param": "gamma_td_deg", "values": [10, 95]}])"), "axes[0].values[1]",
                {"gamma_td_deg = 95:"});
  require_error(doc(m, R"("axes": [{"param": "gamma_td_deg", "linspace": [10, 90, 5]}])"), "axes[0].linspace[1]",
                {"gamma_td_deg = 90:"});
  require_error(doc(m, R"("axes": [{"param": "gamma_td", "values": [0.1, -2]}])"), "axes[0].values[1]", {"gamma_td = -2"});
  // 89.9 deg is allowed
  CHECK(parse_sweep(doc(model({{"gamma_td_deg", "89.9"}})), "t.json").base.gamma_td == Approx(89.9 * kPi / 180));
}

TEST_CASE("sweep json: a parameter is fixed or swept once", "[sweep_json]") {
  SECTION("both fixed and swept") {
    require_error(doc(model(), R"("axes": [{"param": "k", "values": [1]}])"), "axes[0].param",
                  {"'k' is both swept and fixed (model.k)"});
    require_error(doc(model(), R"("axes": [{"param": "gamma_td", "values": [0.1]}])"), "axes[0].param",
                  {"'gamma_td'", "fixed (model.gamma_td_deg)"});
  }
  SECTION("gamma_td and gamma_td_deg both fixed") {
    require_error(doc(model({{"gamma_td", "0.3"}})), "model.gamma_td_deg",
                  {"'gamma_td_deg' and 'gamma_td' are the same parameter"});
  }
  SECTION("duplicated axes") {
    const std::string m = model({{"k", "DROP"}, {"gamma_td_deg", "DROP"}});
    require_error(doc(m, R"("axes": [{"param": "k", "values": [1]}, {"param": "gamma_td", "values": [0.1]}, {"param": "k", "values": [2]}])"),
                  "axes[2].param", {"'k' is already swept by axes[0]"});
    require_error(doc(model({{"gamma_td_deg", "DROP"}}),
                      R"("axes": [{"param": "gamma_td", "values": [0.1]}, {"param": "gamma_td_deg", "values": [5]}])"),
                  "axes[1].param", {"'gamma_td_deg' is already swept by axes[0] ('gamma_td')"});
  }
}

TEST_CASE("sweep json: non-finite numbers", "[sweep_json]") {
  require_error(doc(model({{"k", "1e999"}})), "model.k", {"number overflow parsing '1e999'", "must be a finite number"});
  require_error(doc(model({{"k", "DROP"}}), R"("axes": [{"param": "k", "values": [1, -1e400]}])"), "axes[0].values[1]",
                {"'-1e400'", "finite"});
  require_error(doc(model(), R"("integrator": {"dt": 1e999})"), "integrator.dt", {"'1e999'", "finite"});
}

TEST_CASE("sweep json: model rules on every axis value", "[sweep_json]") {
  require_error(doc(model({{"k", "DROP"}}), R"("axes": [{"param": "k", "values": [1000, 2000, 3000, -5]}])"),
                "axes[0].values[3]", {"k = -5", "must be > 0"});
  require_error(doc(model(), R"("axes": [{"param": "c", "linspace": [-10, 10, 3]}])"), "axes[0].linspace[0]",
                {"c = -10", "must be >= 0"});
  require_error(doc(model({{"m", "DROP"}}), R"("axes": [{"param": "m", "linspace": [80, 0, 3]}])"), "axes[0].linspace[1]",
                {"m = 0", "must be > 0"});
  require_error(doc(model({{"l0", "DROP"}, {"g", "DROP"}}),
                    R"("axes": [{"param": "l0", "logspace": [1, 2, 3]}, {"param": "g", "values": [9.81, 0]}])"),
                "axes[1].values[1]", {"g = 0", "must be > 0"});
  // energy below m g y0 is allowed (those cells are invalid runs, not bad input)
  CHECK_NOTHROW(parse_sweep(doc(model({{"energy", "10"}})), "t.json"));
  CHECK_NOTHROW(parse_sweep(doc(model({{"energy", "DROP"}}), R"("axes": [{"param": "energy", "values": [-5, 100]}])"), "t.json"));
}

TEST_CASE("sweep json: grid size limits", "[sweep_json]") {
  const std::string m = model({{"k", "DROP"}, {"energy", "DROP"}, {"apex_height", "DROP"}});
  // 2^22 cubed = 2^66 cells overflows 64 bits
  require_error(doc(m, R"("axes": [{"param": "k", "linspace": [1, 2, 4194304]}, {"param": "energy", "linspace": [1, 2, 4194304]},
                          {"param": "apex_height", "linspace": [1, 2, 4194304]}])"),
                "axes", {"4194304 x 4194304 x 4194304", "64-bit"});
  // 2^21 x 2^20 = 2^41 cells exceeds the 2^40 limit
  require_error(doc(model({{"k", "DROP"}, {"energy", "DROP"}}),
                    R"("axes": [{"param": "k", "linspace": [1, 2, 2097152]}, {"param": "energy", "linspace": [1, 2, 1048576]}])"),
                "axes", {"2199023255552 cells", "2^40"});
}

TEST_CASE("sweep json: load_sweep reads files", "[sweep_json]") {
  namespace fs = std::filesystem;
  SECTION("missing file") {
    try {
      load_sweep("/nonexistent-dir/x.json");
      FAIL("no error");
    } catch (const InputError& e) {
      CHECK(std::string(e.what()) == "/nonexistent-dir/x.json: cannot read: No such file or directory");
    }
  }
  SECTION("a directory") {
    const std::string dir = fs::temp_directory_path().string();
    CHECK_THROWS_WITH(load_sweep(dir), Contains(dir + ": cannot read: Is a directory"));
  }
  SECTION("a file: the name defaults to its stem, errors name its path") {
    const fs::path p = fs::temp_directory_path() / "slipsweep_test_load_sweep.json";
    std::ofstream(p) << doc(model());
    const Sweep s = load_sweep(p.string());
    CHECK(s.name == "slipsweep_test_load_sweep");
    CHECK(s.output == "results/slipsweep_test_load_sweep.h5");
    std::ofstream(p) << doc(model({{"k", "-1"}}));
    CHECK_THROWS_WITH(load_sweep(p.string()), StartsWith(p.string() + ": model.k: k = -1"));
    fs::remove(p);
  }
}

// ---- grid expansion -----------------------------------------------------------------------

TEST_CASE("sweep json: linspace and logspace values", "[sweep_json]") {
  const std::string m = model({{"k", "DROP"}, {"m", "DROP"}, {"energy", "DROP"}});
  const Sweep s = parse_sweep(doc(m, R"("axes": [{"param": "k", "linspace": [5000, 50000, 10]},
                                                 {"param": "m", "linspace": [0.5, 1.5, 11]},
                                                 {"param": "energy", "logspace": [1, 1000, 4]}])"),
                              "t.json");
  REQUIRE(s.shape() == std::vector<std::size_t>{10, 11, 4});
  // 5000 + 5000 i, exactly representable
  for (std::size_t i = 0; i < 10; ++i) CHECK(s.axes[0].values[i] == 5000.0 + 5000.0 * double(i));
  // 0.5 + i/10, endpoints exact
  for (std::size_t i = 0; i < 11; ++i) CHECK(s.axes[1].values[i] == Approx(0.5 + 0.1 * double(i)).epsilon(1e-15));
  CHECK(s.axes[1].values.front() == 0.5);
  CHECK(s.axes[1].values.back() == 1.5);
  // 10^i
  const std::vector<double> decades = {1, 10, 100, 1000};
  for (std::size_t i = 0; i < 4; ++i) CHECK(s.axes[2].values[i] == Approx(decades[i]).epsilon(1e-14));
  CHECK(s.axes[2].values.back() == 1000.0);
  // base holds each axis' first value
  CHECK(s.base.k == 5000.0);
  CHECK(s.base.m == 0.5);
  CHECK(s.base.energy == 1.0);

  SECTION("count 1 gives [start]") {
    const Sweep one = parse_sweep(doc(model({{"k", "DROP"}}), R"("axes": [{"param": "k", "linspace": [3, 7, 1]}])"), "t.json");
    CHECK(one.axes[0].values == std::vector<double>{3.0});
    const Sweep lone = parse_sweep(doc(model({{"k", "DROP"}}), R"("axes": [{"param": "k", "logspace": [3, 7, 1]}])"), "t.json");
    CHECK(lone.axes[0].values == std::vector<double>{3.0});
  }
  SECTION("logspace doubling") {
    const Sweep d = parse_sweep(doc(model({{"k", "DROP"}}), R"("axes": [{"param": "k", "logspace": [2, 32, 5]}])"), "t.json");
    const std::vector<double> powers = {2, 4, 8, 16, 32};
    for (std::size_t i = 0; i < 5; ++i) CHECK(d.axes[0].values[i] == Approx(powers[i]).epsilon(1e-14));
  }
  SECTION("descending linspace") {
    const Sweep d = parse_sweep(doc(model({{"k", "DROP"}}), R"("axes": [{"param": "k", "linspace": [400, 100, 4]}])"), "t.json");
    CHECK(d.axes[0].values == std::vector<double>{400, 300, 200, 100});
  }
}

TEST_CASE("sweep json: axis metadata and the degree conversion", "[sweep_json]") {
  const Sweep s = parse_sweep(doc(model({{"k", "DROP"}, {"gamma_td_deg", "DROP"}}),
                                  R"("axes": [{"param": "k", "values": [1000]}, {"param": "gamma_td_deg", "values": [30, 45]}])"),
                              "t.json");
  CHECK(s.axes[0].name == "k");
  CHECK(s.axes[0].param == Param::k);
  CHECK(s.axes[0].to_si == 1.0);
  CHECK(s.axes[0].units == "N m-1");
  CHECK(s.axes[1].name == "gamma_td_deg");
  CHECK(s.axes[1].param == Param::gamma_td);
  CHECK(s.axes[1].to_si == Approx(kPi / 180));
  CHECK(s.axes[1].units == "degree");
  CHECK(s.axes[1].values == std::vector<double>{30, 45});
  CHECK(s.base.gamma_td == Approx(kPi / 6));
  CHECK(s.cell_params(1).gamma_td == Approx(kPi / 4));

  const Sweep rad = parse_sweep(doc(model({{"gamma_td_deg", "DROP"}}), R"("axes": [{"param": "gamma_td", "values": [0.25]}])"), "t.json");
  CHECK(rad.axes[0].units == "rad");
  CHECK(rad.axes[0].to_si == 1.0);
  CHECK(rad.base.gamma_td == 0.25);

  const Sweep fixed = parse_sweep(doc(model({{"gamma_td_deg", "22"}})), "t.json");
  CHECK(fixed.base.gamma_td == Approx(22 * kPi / 180));
  CHECK(fixed.base.c == 0.0);
  CHECK(fixed.base.tau == 0.0);
  CHECK(fixed.axes.empty());
  CHECK(fixed.cell_count() == 1);
  CHECK(fixed.cell_params(0).k == 20000.0);
}

TEST_CASE("sweep json: C-order cells", "[sweep_json]") {
  const Sweep s = parse_sweep(doc(model({{"k", "DROP"}, {"gamma_td_deg", "DROP"}, {"energy", "DROP"}}),
                                  R"("axes": [{"param": "k", "values": [1000, 2000, 3000]},
                                              {"param": "gamma_td_deg", "values": [10, 20]},
                                              {"param": "energy", "values": [1000, 1100, 1200, 1300]}])"),
                              "t.json");
  REQUIRE(s.shape() == std::vector<std::size_t>{3, 2, 4});
  REQUIRE(s.cell_count() == 24);
  // flat = (ik * 2 + ig) * 4 + ie
  struct Case { std::size_t flat; double k, gamma_deg, energy; };
  for (const Case& c : {Case{0, 1000, 10, 1000}, Case{5, 1000, 20, 1100}, Case{8, 2000, 10, 1000},
                        Case{13, 2000, 20, 1100}, Case{18, 3000, 10, 1200}, Case{23, 3000, 20, 1300}}) {
    INFO("flat " << c.flat);
    const ModelParams p = s.cell_params(c.flat);
    CHECK(p.k == c.k);
    CHECK(p.gamma_td == Approx(c.gamma_deg * kPi / 180));
    CHECK(p.energy == c.energy);
    CHECK(p.m == 80.0);
  }

  SECTION("nearest_cell") {
    // k 2200 -> 2000 (1), gamma 19 -> 20 (1), energy 1290 -> 1300 (3): (1*2+1)*4+3
    CHECK(s.nearest_cell({{"k", 2200}, {"gamma_td_deg", 19}, {"energy", 1290}}) == 15);
    CHECK(s.nearest_cell({{"energy", 0}, {"k", 1e9}, {"gamma_td_deg", 10}}) == 16);  // (2*2+0)*4+0
    CHECK_THROWS_AS(s.nearest_cell({{"k", 2000}, {"gamma_td_deg", 20}}), InputError);  // energy has 4 values
    CHECK_THROWS_WITH(s.nearest_cell({{"k", 1}, {"gamma_td_deg", 1}, {"energy", 1}, {"tau", 0}}), Contains("tau"));
    const Sweep one = parse_sweep(doc(model({{"k", "DROP"}}), R"("axes": [{"param": "k", "values": [5]}])"), "t.json");
    CHECK(one.nearest_cell({}) == 0);
  }
}

// ---- normalized JSON and comparison -------------------------------------------------------

TEST_CASE("sweep json: normalized JSON fills defaults and round-trips", "[sweep_json]") {
  const std::string text = doc(model({{"k", "DROP"}, {"gamma_td_deg", "DROP"}}),
                               R"("description": "test sweep",
                                  "axes": [{"param": "k", "logspace": [5000, 50000, 7]},
                                           {"param": "gamma_td_deg", "linspace": [10, 40, 5]},
                                           {"param": "tau", "values": [-3.5, 0.1, 2]}],
                                  "integrator": {"dt": 2e-4},
                                  "classify": {"max_period": 4, "periodic_tol": 1e-7})");
  const Sweep s = parse_sweep(text, "some/dir/my_sweep.json");
  CHECK(s.name == "my_sweep");
  CHECK(s.output == "results/my_sweep.h5");
  CHECK(s.options.integrator.dt == 2e-4);
  CHECK(s.options.integrator.event_tol == 1e-12);
  CHECK(s.options.classify.max_period == 4);
  CHECK(s.options.classify.max_strides == 100);
  const std::string& n = s.normalized_json;
  INFO(n);
  // defaults present; keys sorted at the top level
  CHECK_THAT(n, Contains("\"c\":0"));
  CHECK_THAT(n, !Contains("\"tau\":0"));  // tau is swept, so not fixed
  CHECK_THAT(n, Contains("\"description\":\"test sweep\""));
  CHECK_THAT(n, Contains("\"stance_timeout_periods\":10.0"));
  CHECK_THAT(n, Contains("\"max_strides\":100"));
  CHECK_THAT(n, Contains("\"max_apex_height\":10.0"));
  CHECK_THAT(n, Contains("\"output\":\"results/my_sweep.h5\""));
  const std::vector<std::string> order = {"\"axes\"", "\"classify\"", "\"description\"", "\"integrator\"",
                                          "\"model\"", "\"name\"", "\"output\""};
  for (std::size_t i = 1; i < order.size(); ++i) CHECK(n.find(order[i - 1]) < n.find(order[i]));

  // round trip: same sweep from any source, and the normalized text is a fixed point
  const Sweep again = parse_sweep(n, "elsewhere.json");
  require_same(s, again);

  SECTION("a sweep with every field given") {
    const Sweep full = parse_sweep(R"({"name": "full", "model": {"m": 70, "l0": 0.9, "g": 9.8, "k": 15000, "c": 12.5,
                                         "tau": -1, "gamma_td": 0.3, "energy": 1500, "apex_height": 0.95},
                                       "axes": [], "integrator": {"dt": 5e-5, "event_tol": 1e-11, "stance_timeout_periods": 3},
                                       "classify": {"max_strides": 7, "max_period": 3, "periodic_tol": 0, "max_apex_height": 4},
                                       "output": "out/full.h5"})",
                                   "x.json");
    CHECK(full.base.c == 12.5);
    CHECK(full.base.gamma_td == 0.3);
    CHECK(full.options.integrator.stance_timeout_periods == 3.0);
    require_same(full, parse_sweep(full.normalized_json, "y.json"));
  }
}

TEST_CASE("sweep json: describe_difference", "[sweep_json]") {
  const std::string m = model({{"k", "DROP"}});
  const std::string axes = R"("axes": [{"param": "k", "linspace": [5000, 50000, 64]}])";
  const Sweep a = parse_sweep(doc(m, axes), "a.json");
  CHECK(describe_difference(a.normalized_json, a.normalized_json).empty());

  SECTION("output and description are ignored") {
    const Sweep b = parse_sweep(doc(m, axes + R"(, "name": "a", "output": "x/y.h5", "description": "other")"), "b.json");
    CHECK(describe_difference(a.normalized_json, b.normalized_json).empty());
  }
  SECTION("a model value") {
    const Sweep f = parse_sweep(doc(model({{"k", "20000"}})), "s.json");
    const Sweep g = parse_sweep(doc(model({{"k", "25000"}})), "s.json");
    CHECK(describe_difference(f.normalized_json, g.normalized_json) == "model.k: 20000 in the file, 25000 in the sweep");
  }
  SECTION("an axis count") {
    const Sweep b = parse_sweep(doc(m, R"("name": "a", "axes": [{"param": "k", "linspace": [5000, 50000, 32]}])"), "b.json");
    CHECK(describe_difference(a.normalized_json, b.normalized_json) == "axes[0].linspace[2]: 64 in the file, 32 in the sweep");
  }
  SECTION("an extra axis") {
    const Sweep b = parse_sweep(doc(model({{"k", "DROP"}, {"energy", "DROP"}}),
                                    R"("name": "a", "axes": [{"param": "k", "linspace": [5000, 50000, 64]}, {"param": "energy", "values": [1800]}])"),
                                "b.json");
    // top-level keys are compared in sorted order: "axes" before "model" (where energy also differs)
    CHECK(describe_difference(a.normalized_json, b.normalized_json) == "axes[1]: absent in the file, {\"param\":\"energy\",\"values\":[1800]} in the sweep");
  }
  SECTION("an option and the name") {
    const Sweep b = parse_sweep(doc(m, axes + R"(, "name": "a", "integrator": {"dt": 0.0002})"), "b.json");
    CHECK(describe_difference(a.normalized_json, b.normalized_json) == "integrator.dt: 0.0001 in the file, 0.0002 in the sweep");
    const Sweep c = parse_sweep(doc(m, axes), "c.json");
    CHECK(describe_difference(a.normalized_json, c.normalized_json) == "name: \"a\" in the file, \"c\" in the sweep");
  }
  SECTION("integers and floats of equal value are equal") {
    CHECK(describe_difference(R"({"model": {"k": 20000}})", R"({"model": {"k": 20000.0}})").empty());
    CHECK(describe_difference(R"({"model": {"k": 1}})", R"({"model": {}})") == "model.k: 1 in the file, absent in the sweep");
    CHECK(describe_difference("[1]", "{}") == "(root): [1] in the file, {} in the sweep");
  }
}

// ---- output size --------------------------------------------------------------------------

TEST_CASE("sweep json: output size estimate and free space check", "[sweep_json]") {
  // The stored bytes of one cell, summed over the fields of fields.hpp.
  std::uint64_t per_cell = 0;
  for (const FieldInfo& f : kFields) per_cell += field_bytes(f.type);
  CHECK(output_bytes_per_cell() == per_cell);
  const Sweep s = parse_sweep(doc(model({{"k", "DROP"}, {"gamma_td_deg", "DROP"}}),
                                  R"("axes": [{"param": "k", "linspace": [5000, 50000, 64]}, {"param": "gamma_td_deg", "linspace": [10, 40, 64]}])"),
                              "t.json");
  CHECK(estimated_output_bytes(s) == 64u * 64u * per_cell);
  const std::string deep = (std::filesystem::temp_directory_path() / "slipsweep-no-such-dir/a/b/out.h5").string();
  CHECK_NOTHROW(check_output_fits(s, deep));

  // 2^40 cells x per_cell B, in GB rounded to the nearest
  Sweep huge;
  huge.axes = {values_axis("k", Param::k, std::vector<double>(std::size_t{1} << 20, 1.0)),
               values_axis("energy", Param::energy, std::vector<double>(std::size_t{1} << 20, 1.0))};
  CHECK(estimated_output_bytes(huge) == (std::uint64_t{1} << 40) * per_cell);
  const std::string huge_gb = std::to_string(std::llround(double(std::uint64_t{1} << 40) * double(per_cell) / 1e9));
  CHECK_THROWS_WITH(check_output_fits(huge, deep),
                    StartsWith(deep + ": the output needs about " + huge_gb + " GB but only ") &&
                        Contains("GB are free"));
  // The atlas's bytes per cell (its schema keeping 3 fixed points): 2^40 x those bytes; a grid
  // of 2^20 cells x 2^44 B per cell saturates instead of wrapping round.
  Sweep atlas_grid;
  atlas_grid.fixed_points.max_fixed_points = 3;
  const std::uint64_t atlas_per_cell = atlas_schema(atlas_grid, false).bytes_per_cell();
  const std::string atlas_gb = std::to_string(std::llround(double(std::uint64_t{1} << 40) * double(atlas_per_cell) / 1e9));
  CHECK_THROWS_WITH(check_output_fits(huge, deep, atlas_per_cell),
                    StartsWith(deep + ": the output needs about " + atlas_gb + " GB"));
  Sweep wide;
  wide.axes = {values_axis("k", Param::k, std::vector<double>(std::size_t{1} << 20, 1.0))};
  CHECK_NOTHROW(check_output_fits(wide, deep, 1));
  CHECK_THROWS_WITH(check_output_fits(wide, deep, std::uint64_t{1} << 44), Contains("GB are free"));
  CHECK_THROWS_WITH(check_output_fits(wide, deep, ~std::uint64_t{0} >> 2), Contains("GB are free"));
  huge.axes[1].values.push_back(1.0);  // 2^20 x (2^20 + 1) cells: over the limit
  CHECK_THROWS_WITH(check_output_fits(huge, deep), Contains("2^40"));
}

// ---- chunk layout -------------------------------------------------------------------------

namespace {
/// Units are non-empty, contiguous, in order and cover [0, cells) exactly once; none exceeds a chunk.
void check_cover(const ChunkLayout& l, std::size_t cells) {
  std::size_t chunk = 1;
  for (std::size_t d : l.chunk_dims) chunk *= d;
  std::size_t next = 0;
  for (const WorkUnit& u : l.units) {
    CHECK(u.begin == next);
    CHECK(u.end > u.begin);
    CHECK(u.end - u.begin <= chunk);
    next = u.end;
  }
  CHECK(next == cells);
}
std::vector<std::pair<std::size_t, std::size_t>> ranges(const ChunkLayout& l) {
  std::vector<std::pair<std::size_t, std::size_t>> r;
  for (const WorkUnit& u : l.units) r.emplace_back(u.begin, u.end);
  return r;
}
using Ranges = std::vector<std::pair<std::size_t, std::size_t>>;
}  // namespace

TEST_CASE("sweep json: chunk_layout", "[sweep_json]") {
  SECTION("{3,5} target 4: the last axis exceeds the target, chunks (1,4), rows of 5 cut 4+1") {
    const ChunkLayout l = chunk_layout({3, 5}, 4);
    CHECK(l.chunk_dims == std::vector<std::size_t>{1, 4});
    check_cover(l, 15);
    CHECK(ranges(l) == Ranges{{0, 4}, {4, 5}, {5, 9}, {9, 10}, {10, 14}, {14, 15}});
  }
  SECTION("{1000} target 64: chunks of 64, the last 1000 - 15*64 = 40") {
    const ChunkLayout l = chunk_layout({1000}, 64);
    CHECK(l.chunk_dims == std::vector<std::size_t>{64});
    check_cover(l, 1000);
    REQUIRE(l.units.size() == 16);
    for (std::size_t i = 0; i < 15; ++i) CHECK(l.units[i].end - l.units[i].begin == 64);
    CHECK(l.units[15].begin == 960);
    CHECK(l.units[15].end == 1000);
  }
  SECTION("{2,3,4} target 8: chunks (1, 8/4 = 2, 4); each 12-cell block cut 8+4") {
    const ChunkLayout l = chunk_layout({2, 3, 4}, 8);
    CHECK(l.chunk_dims == std::vector<std::size_t>{1, 2, 4});
    check_cover(l, 24);
    CHECK(ranges(l) == Ranges{{0, 8}, {8, 12}, {12, 20}, {20, 24}});
  }
  SECTION("{}: a single run, one unit") {
    const ChunkLayout l = chunk_layout({}, 4096);
    CHECK(l.chunk_dims.empty());
    CHECK(ranges(l) == Ranges{{0, 1}});
  }
  SECTION("{10,100} default target: a = min(10, 4096/100 = 40) = 10, one chunk") {
    const ChunkLayout l = chunk_layout({10, 100});
    CHECK(l.chunk_dims == std::vector<std::size_t>{10, 100});
    CHECK(ranges(l) == Ranges{{0, 1000}});
  }
  SECTION("{256,256} default target: chunks (16, 256)") {
    const ChunkLayout l = chunk_layout({256, 256});
    CHECK(l.chunk_dims == std::vector<std::size_t>{16, 256});
    check_cover(l, 65536);
    CHECK(l.units.size() == 16);
  }
}

// ---- shipped sweep files ------------------------------------------------------------------

TEST_CASE("sweep json: every shipped sweep parses", "[sweep_json]") {
  namespace fs = std::filesystem;
  std::size_t files = 0;
  for (const auto& entry : fs::directory_iterator(sweeps_dir())) {
    if (entry.path().extension() != ".json") continue;
    INFO(entry.path().string());
    CHECK_NOTHROW(load_sweep(entry.path().string()));
    const Sweep s = load_sweep(entry.path().string());
    CHECK(s.name == entry.path().stem().string());
    CHECK(s.output == "results/" + s.name + ".h5");
    ++files;
  }
  CHECK(files >= 5);
  const auto load = [&](const char* name) { return load_sweep((sweeps_dir() / name).string()); };

  const Sweep quick = load("quickstart.json");
  CHECK(quick.shape() == std::vector<std::size_t>{64, 64});
  CHECK(quick.axes[0].values.front() == 5000.0);
  CHECK(quick.axes[0].values.back() == 50000.0);
  CHECK(quick.axes[1].name == "gamma_td_deg");
  CHECK(quick.base.energy == 1860.0);

  const Sweep sey = load("seyfarth2002.json");
  CHECK(sey.shape() == std::vector<std::size_t>{256, 256});
  CHECK(sey.base.energy == Approx(80 * 9.81 * 1.0 + 0.5 * 80 * 5.0 * 5.0));  // 1 m apex at 5 m/s
  CHECK(start_speed(sey.base) == Approx(5.0));
  CHECK(sey.axes[1].values.front() == 10.0);  // alpha0 = 80 deg
  CHECK(sey.axes[1].values.back() == 40.0);   // alpha0 = 50 deg
  CHECK_THAT(sey.normalized_json, Contains("Seyfarth") && Contains("35:649-655"));

  const Sweep scan = load("energy_scan.json");
  CHECK(scan.shape() == std::vector<std::size_t>{32, 32, 8});
  CHECK(scan.axes[2].param == Param::energy);

  const Sweep dt = load("damped_torque.json");
  REQUIRE(dt.axes.size() == 3);
  CHECK(dt.axes[0].param == Param::c);
  CHECK(dt.axes[0].values.front() == 0.0);
  CHECK(dt.axes[0].values.back() == 40.0);
  CHECK(dt.axes[1].param == Param::tau);
  CHECK(dt.axes[1].values.front() == 0.0);
  CHECK(dt.axes[1].values.back() == 20.0);
  CHECK(dt.base.k == 20000.0);

  const Sweep bench = load("bench.json");
  // The benchmark workload: k 5-50 kN/m x angle of attack 50-80 deg (gamma_td 10-40 deg).
  CHECK(bench.shape() == std::vector<std::size_t>{128, 128});
  CHECK(bench.axes[0].param == Param::k);
  CHECK(bench.axes[0].values.front() == 5000.0);
  CHECK(bench.axes[0].values.back() == 50000.0);
  CHECK(bench.cell_params(0).gamma_td == Approx(10.0 * std::numbers::pi / 180.0));
  CHECK(bench.cell_params(bench.cell_count() - 1).gamma_td == Approx(40.0 * std::numbers::pi / 180.0));
  CHECK(bench.options.integrator.dt == 1e-4);
  CHECK(bench.output == "results/bench.h5");
}

// ---- the tables: options, forms, timeout bound, unravel ------------------------------------

TEST_CASE("sweep json: every option of the tables is read, normalized and defaulted", "[sweep_json]") {
  // Set every option to a valid non-default value (through its table row) and read it back.
  auto text = [](double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.17g", v);
    return std::string(buf);
  };
  auto key_of = [](std::string_view key) {  // "key":
    std::string q(1, '"');
    q.append(key);
    q.append("\":");
    return q;
  };
  std::string integ, classify;
  RunOptions want;
  for (const auto& opt : kIntegratorOptions) {
    const double v = opt.key == "event_tol" ? 3e-13 : 2.0 * opt.get(want.integrator);
    want.integrator.*opt.real = v;
    integ += (integ.empty() ? "" : ", ") + key_of(opt.key) + " " + text(v);
  }
  for (const auto& opt : kClassifyOptions) {
    const double v = opt.real ? 0.5 * opt.get(want.classify) : opt.get(want.classify) - 1;
    if (opt.real) want.classify.*opt.real = v; else want.classify.*opt.count = static_cast<std::uint32_t>(v);
    classify += (classify.empty() ? "" : ", ") + key_of(opt.key) + " " + text(v);
  }
  const Sweep s = parse_sweep(doc(model(), "\"integrator\": {" + integ + "}, \"classify\": {" + classify + "}"), "t.json");
  for (const auto& opt : kIntegratorOptions) {
    INFO(opt.key);
    CHECK(opt.get(s.options.integrator) == opt.get(want.integrator));
    CHECK_THAT(s.normalized_json, Contains(key_of(opt.key)));
  }
  for (const auto& opt : kClassifyOptions) {
    INFO(opt.key);
    CHECK(opt.get(s.options.classify) == opt.get(want.classify));
    CHECK_THAT(s.normalized_json, Contains(key_of(opt.key)));
  }
  // absent options take the struct defaults, which the table rules accept
  const Sweep d = parse_sweep(doc(model()), "t.json");
  const RunOptions defaults;
  for (const auto& opt : kIntegratorOptions) CHECK(opt.get(d.options.integrator) == opt.get(defaults.integrator));
  for (const auto& opt : kClassifyOptions) CHECK(opt.get(d.options.classify) == opt.get(defaults.classify));
  for (const auto& opt : kIntegratorOptions) CHECK(satisfies(opt.rule, opt.get(defaults.integrator)));
  for (const auto& opt : kClassifyOptions) CHECK(satisfies(opt.rule, opt.get(defaults.classify)));
}

TEST_CASE("validate(RunOptions) names the option by block and key", "[sweep_json]") {
  RunOptions o;
  o.classify.periodic_tol = -1;
  try {
    validate(o);
    FAIL("no error");
  } catch (const OptionError& e) {
    CHECK(e.block == "classify");
    CHECK(e.key == "periodic_tol");
    CHECK_THAT(std::string(e.what()), StartsWith("periodic_tol = -1: must be >= 0"));
  }
  o = RunOptions{};
  o.integrator.event_tol = o.integrator.dt;
  try {
    validate(o);
    FAIL("no error");
  } catch (const OptionError& e) {
    CHECK(e.block == "integrator");
    CHECK(e.key == "event_tol");
  }
}

TEST_CASE("sweep json: a stance timeout beyond 2^53 steps is refused at integrator.dt", "[sweep_json]") {
  // dt = 1e-300 at m = 80 kg, k = 20 kN/m: 10 * pi sqrt(80/20000) / 1e-300 = 1.99e+300 steps
  require_error(doc(model(), R"("integrator": {"dt": 1e-300, "event_tol": 1e-301})"), "integrator.dt",
                {"dt = 1e-300", "stance timeout of 1.99e+300 steps", "dt must be >= 2.21e-16"});
  // The worst cell decides: dt = 1e-15 gives 1.99e15 steps at the base point, but the largest
  // m over the smallest k of the grid gives more than 2^53 = 9.007e15 steps.
  const std::string fine = R"("integrator": {"dt": 1e-15, "event_tol": 1e-16})";
  const std::string m = model({{"m", "DROP"}});
  CHECK_NOTHROW(parse_sweep(doc(m, fine + R"(, "axes": [{"param": "m", "values": [80, 800]}])"), "t.json"));
  // m = 2000: 10 pi sqrt(2000/20000) / 1e-15 = 9.93e15 steps; dt >= 10 pi sqrt(0.1) / 2^53 = 1.103e-15
  require_error(doc(m, fine + R"(, "axes": [{"param": "m", "values": [80, 2000, 800]}])"), "integrator.dt",
                {"9.93e+15 steps", "dt must be >= 1.1e-15"});
  // k = 500: 10 pi sqrt(80/500) / 1e-15 = 1.26e16 steps
  require_error(doc(model({{"k", "DROP"}}), fine + R"(, "axes": [{"param": "k", "values": [20000, 500]}])"),
                "integrator.dt", {"1.26e+16 steps"});
}

TEST_CASE("timeout_steps saturates instead of overflowing", "[sweep_json]") {
  IntegratorOptions o;  // dt = 1e-4, 10 periods
  const double hp = half_period(80, 20000);
  CHECK(hp == Approx(std::numbers::pi * 0.063245553203367586));
  CHECK(timeout_steps(o, hp) == static_cast<std::uint64_t>(std::ceil(10 * hp / 1e-4)));  // 19870
  CHECK(timeout_steps(o, hp) == 19870);
  o.dt = 1e-300;
  CHECK(timeout_steps(o, hp) == std::numeric_limits<std::uint64_t>::max());
  CHECK(timeout_steps(o, std::numeric_limits<double>::quiet_NaN()) == std::numeric_limits<std::uint64_t>::max());
  o.dt = 1.0;
  CHECK(timeout_steps(o, 0.0) == 0);
  // 2^64 itself does not fit; the largest double below it does
  o.stance_timeout_periods = 1.0;
  CHECK(timeout_steps(o, 18446744073709551616.0) == std::numeric_limits<std::uint64_t>::max());
  CHECK(timeout_steps(o, 18446744073709549568.0) == 18446744073709549568ull);
}

TEST_CASE("parameter table: members, names and forms", "[sweep_json]") {
  // every row refers to its own member, in enum order
  ModelParams p;
  for (std::size_t i = 0; i < kParams.size(); ++i) {
    INFO(kParams[i].name);
    CHECK(static_cast<std::size_t>(kParams[i].param) == i);
    CHECK(p.*kParams[i].member == kParams[i].default_value);
    param_ref(p, kParams[i].param) = 1000.0 + static_cast<double>(i);
  }
  for (std::size_t i = 0; i < kParams.size(); ++i) CHECK(param_value(p, kParams[i].param) == 1000.0 + static_cast<double>(i));
  CHECK(p.m == 1000.0);
  CHECK(p.apex_height == 1008.0);
  // every name is accepted, in model and as an axis; forms convert to SI
  for (const ParamForm& f : param_forms()) {
    INFO(f.name);
    REQUIRE(find_param_form(f.name) == &f);
  }
  CHECK(find_param_form("gamma_td_degree") == nullptr);
  const ParamForm& deg = *find_param_form("gamma_td_deg");
  CHECK(deg.param == Param::gamma_td);
  CHECK(form_to_si(deg, 22) == 22 * kPi / 180);
  CHECK(form_violation(deg, 95) == "gamma_td_deg = 95: must satisfy |gamma_td_deg| < 90");
  CHECK(form_violation(deg, 45).empty());
  CHECK(form_violation(*find_param_form("k"), -3) == "k = -3: must be > 0");
  CHECK(form_violation(*find_param_form("tau"), -3).empty());
}

TEST_CASE("Sweep::unravel is the C-order inverse of the flat index", "[sweep_json]") {
  const Sweep s = parse_sweep(doc(model({{"k", "DROP"}, {"gamma_td_deg", "DROP"}, {"energy", "DROP"}}),
                                  R"("axes": [{"param": "k", "values": [1000, 2000, 3000]},
                                              {"param": "gamma_td_deg", "values": [10, 20]},
                                              {"param": "energy", "values": [1000, 1100, 1200, 1300]}])"),
                              "t.json");
  REQUIRE(s.cell_count() == 24);
  for (std::size_t flat = 0; flat < s.cell_count(); ++flat) {
    const std::vector<std::size_t> ix = s.unravel(flat);
    REQUIRE(ix.size() == 3);
    CHECK((ix[0] * 2 + ix[1]) * 4 + ix[2] == flat);  // flat = (i_k n_g + i_g) n_E + i_E
    CHECK(ix[0] < 3);
    CHECK(ix[1] < 2);
    CHECK(ix[2] < 4);
    const ModelParams p = s.cell_params(flat);
    CHECK(p.k == s.axes[0].values[ix[0]]);
    CHECK(p.gamma_td == s.axes[1].values[ix[1]] * (kPi / 180));
    CHECK(p.energy == s.axes[2].values[ix[2]]);
    CHECK(s.nearest_cell({{"k", p.k}, {"gamma_td_deg", s.axes[1].values[ix[1]]}, {"energy", p.energy}}) == flat);
  }
  const Sweep single = parse_sweep(doc(model()), "t.json");
  CHECK(single.unravel(0).empty());
}

TEST_CASE("sweep json: the angle of attack alpha0 / alpha0_deg, fixed and as an axis", "[sweep_json]") {
  const std::string no_gamma = model({{"gamma_td_deg", "DROP"}});
  // fixed: gamma_td = pi/2 - alpha0
  const Sweep deg = parse_sweep(doc(model({{"gamma_td_deg", "DROP"}, {"alpha0_deg", "68"}})), "t.json");
  CHECK(deg.base.gamma_td == Approx(22 * kPi / 180).epsilon(1e-15));
  CHECK(deg.base.gamma_td == kPi / 2 + 68 * -kPi / 180);
  CHECK_THAT(deg.normalized_json, Contains(R"("alpha0_deg":68)"));
  const Sweep rad = parse_sweep(doc(model({{"gamma_td_deg", "DROP"}, {"alpha0", "1.2"}})), "t.json");
  CHECK(rad.base.gamma_td == kPi / 2 - 1.2);
  // axis: coordinates as written, named as written, cells in SI
  const Sweep ax = parse_sweep(doc(no_gamma, R"("axes": [{"param": "alpha0_deg", "linspace": [50, 80, 4]}])"), "t.json");
  REQUIRE(ax.axes.size() == 1);
  CHECK(ax.axes[0].name == "alpha0_deg");
  CHECK(ax.axes[0].units == "degree");
  CHECK(ax.axes[0].param == Param::gamma_td);
  CHECK(ax.axes[0].values == std::vector<double>{50, 60, 70, 80});
  for (std::size_t i = 0; i < 4; ++i) CHECK(ax.cell_params(i).gamma_td == Approx((40.0 - 10.0 * double(i)) * kPi / 180).epsilon(1e-14));
  CHECK(ax.base.gamma_td == ax.cell_params(0).gamma_td);
  CHECK(ax.nearest_cell({{"alpha0_deg", 71}}) == 2);
  const Sweep axr = parse_sweep(doc(no_gamma, R"("axes": [{"param": "alpha0", "values": [1.0, 1.3]}])"), "t.json");
  CHECK(axr.axes[0].units == "rad");
  CHECK(axr.cell_params(1).gamma_td == kPi / 2 - 1.3);
  // rules on the written value
  require_error(doc(model({{"gamma_td_deg", "DROP"}, {"alpha0_deg", "0"}})), "model.alpha0_deg",
                {"alpha0_deg = 0: must satisfy 0 < alpha0_deg < 180"});
  require_error(doc(model({{"gamma_td_deg", "DROP"}, {"alpha0_deg", "180"}})), "model.alpha0_deg", {"alpha0_deg = 180"});
  require_error(doc(model({{"gamma_td_deg", "DROP"}, {"alpha0", "3.2"}})), "model.alpha0", {"alpha0 = 3.2", "0 < alpha0 < pi"});
  require_error(doc(no_gamma, R"("axes": [{"param": "alpha0_deg", "values": [60, 190]}])"), "axes[0].values[1]",
                {"alpha0_deg = 190"});
  // exactly one form of each parameter; errors name both
  require_error(doc(model({{"alpha0_deg", "68"}})), "model.gamma_td_deg",
                {"'gamma_td_deg' and 'alpha0_deg' are the same parameter; give only one"});
  require_error(doc(model({{"gamma_td_deg", "DROP"}, {"alpha0", "1"}, {"gamma_td", "0.3"}})), "model.gamma_td",
                {"'gamma_td' and 'alpha0' are the same parameter"});
  require_error(doc(model(), R"("axes": [{"param": "alpha0", "values": [1]}])"), "axes[0].param",
                {"'alpha0' is both swept and fixed (model.gamma_td_deg)"});
  require_error(doc(no_gamma, R"("axes": [{"param": "alpha0_deg", "values": [60]}, {"param": "gamma_td", "values": [0.3]}])"),
                "axes[1].param", {"'gamma_td' is already swept by axes[0] ('alpha0_deg')"});
  require_error(doc(no_gamma), "model", {"missing parameter 'gamma_td' (or gamma_td_deg or alpha0 or alpha0_deg)"});
  // suggestions
  require_error(doc(model({{"angle_of_attack", "68"}})), "model", {"did you mean 'alpha0_deg'?"});
  require_error(doc(model({{"alpha0_degs", "68"}})), "model", {"did you mean 'alpha0_deg'?"});
}

TEST_CASE("sweep json: the start speed instead of the energy, fixed and as an axis", "[sweep_json]") {
  const std::string no_energy = model({{"energy", "DROP"}});
  // fixed: E = m g y0 + m v^2/2 = 80 * 9.81 * 1 + 80 * 25 / 2 = 1784.8 J
  const Sweep f = parse_sweep(doc(model({{"energy", "DROP"}, {"speed", "5"}})), "t.json");
  CHECK(f.base.energy == Approx(1784.8).epsilon(1e-15));
  CHECK(f.cell_params(0).energy == f.base.energy);
  CHECK(start_speed(f.cell_params(0)) == Approx(5.0).epsilon(1e-14));
  CHECK_THAT(f.normalized_json, Contains(R"("speed":5)"));
  // fixed speed with swept mass and apex height: the energy follows each cell
  const Sweep fm = parse_sweep(doc(model({{"energy", "DROP"}, {"speed", "4"}, {"m", "DROP"}, {"apex_height", "DROP"}}),
                                   R"("axes": [{"param": "m", "values": [60, 90]}, {"param": "apex_height", "values": [0.95, 1.2]}])"),
                               "t.json");
  for (std::size_t i = 0; i < fm.cell_count(); ++i) {
    const ModelParams p = fm.cell_params(i);
    INFO("cell " << i);
    CHECK(p.energy == Approx(p.m * 9.81 * p.apex_height + 0.5 * p.m * 16.0).epsilon(1e-15));
    CHECK(start_speed(p) == Approx(4.0).epsilon(1e-13));
  }
  CHECK(fm.base.energy == fm.cell_params(0).energy);
  // axis: named speed, in m s-1; the energy of every cell gives back the speed
  const Sweep ax = parse_sweep(doc(model({{"energy", "DROP"}, {"apex_height", "DROP"}}),
                                   R"("axes": [{"param": "speed", "linspace": [3, 6, 4]}, {"param": "apex_height", "values": [0.9, 1.1]}])"),
                               "t.json");
  CHECK(ax.axes[0].name == "speed");
  CHECK(ax.axes[0].units == "m s-1");
  CHECK(ax.axes[0].param == Param::energy);
  for (std::size_t i = 0; i < ax.cell_count(); ++i) {
    const ModelParams p = ax.cell_params(i);
    const std::vector<std::size_t> ix = ax.unravel(i);
    INFO("cell " << i);
    CHECK(p.apex_height == ax.axes[1].values[ix[1]]);
    CHECK(start_speed(p) == Approx(3.0 + double(ix[0])).epsilon(1e-13));
  }
  CHECK(ax.base.energy == ax.cell_params(0).energy);
  CHECK(ax.nearest_cell({{"speed", 5.2}, {"apex_height", 1.0}}) == 4);  // speed 5 (index 2), y0 0.9
  // rules, pairs, missing
  require_error(doc(model({{"energy", "DROP"}, {"speed", "-1"}})), "model.speed", {"speed = -1: must be >= 0"});
  require_error(doc(model({{"speed", "5"}})), "model.speed", {"'speed' and 'energy' are the same parameter; give only one"});
  require_error(doc(model(), R"("axes": [{"param": "speed", "values": [3]}])"), "axes[0].param",
                {"'speed' is both swept and fixed (model.energy)"});
  require_error(doc(no_energy), "model", {"missing parameter 'energy' (or speed or froude)"});
  require_error(doc(model({{"velocity", "5"}})), "model", {"did you mean 'speed'?"});
}
