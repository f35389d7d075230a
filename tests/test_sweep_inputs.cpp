// Hostile and mistaken sweep input: plain-file names, nesting depth, file size and kind,
// the event tolerance and step size against what doubles and the stance resolve, the
// parameters' physical ranges, every error of a file at once, near-only suggestions, and the
// warnings and notes for valid input whose cells fall at once or whose energy varies.

#include <catch2/catch.hpp>

#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include "slipsweep/sweep.hpp"
#include "support/sweep_text.hpp"

using namespace slipsweep;
using slipsweep::test::error_of;
using Catch::Matchers::Contains;
using Catch::Matchers::StartsWith;

namespace {

const std::string kModel = R"({"m": 80, "l0": 1, "g": 9.81, "k": 20000, "gamma_td_deg": 22, "energy": 1860, "apex_height": 1})";

/// {"model": <model>, <rest>}.
std::string with_model(const std::string& rest = "", const std::string& model = kModel) { return test::doc(model, rest); }

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  return lines;
}

std::string load_error(const std::string& path) {
  try {
    load_sweep(path);
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no error)";
}

/// The number at the start of a warning "...: warning: N of M cells ...", or -1.
long long count_in(const std::vector<std::string>& warnings, const std::string& needle) {
  for (const std::string& w : warnings)
    if (w.find(needle) != std::string::npos) {
      const auto at = w.find("warning: ");
      return std::stoll(w.substr(at + 9));
    }
  return -1;
}

/// The number that follows `prefix` in `text` (NaN when absent).
double number_after(const std::string& text, const std::string& prefix) {
  const auto at = text.find(prefix);
  return at == std::string::npos ? std::nan("") : std::strtod(text.c_str() + at + prefix.size(), nullptr);
}

}  // namespace

TEST_CASE("sweep inputs: a name is a plain file name", "[sweep_inputs]") {
  for (const std::string bad : {R"("../../../escape")", R"("a/b")", R"("..")", R"(".")", R"("x\u0000y")",
                                R"("tab\there")", R"("back\\slash")", R"("/abs")"}) {
    INFO(bad);
    const std::string msg = error_of(with_model(R"("name": )" + bad));
    CHECK_THAT(msg, StartsWith("t.json: name: "));
    CHECK_THAT(msg, Contains("plain file name"));
    CHECK(lines_of(msg).size() == 1);
    CHECK(msg.find('\0') == std::string::npos);
    CHECK(msg.find('\t') == std::string::npos);
  }
  CHECK_THAT(error_of(with_model(R"("name": ")" + std::string(201, 'a') + "\"")), Contains("201 bytes: at most 200"));
  // names that are plain file names, dots inside included
  for (const std::string& good : std::vector<std::string>{"run 1", "..x", "a.b..c", "seyfarth-2002_v2", std::string(200, 'a')}) {
    const Sweep s = parse_sweep(with_model(R"("name": ")" + good + "\""), "t.json");
    CHECK(s.output == "results/" + good + ".h5");
  }
}

TEST_CASE("sweep inputs: nesting deeper than 64 levels is refused in one short line", "[sweep_inputs]") {
  // the root object is level 1: "x" holds 63 more levels (accepted as JSON, then an unknown
  // key), or 64 (refused while parsing)
  auto nested = [](std::size_t levels) { return std::string(levels, '[') + std::string(levels, ']'); };
  CHECK_THAT(error_of(with_model(R"("x": )" + nested(kMaxJsonDepth - 1))), StartsWith("t.json: (root): unknown key 'x'"));
  const std::string deep = error_of(with_model(R"("x": )" + nested(kMaxJsonDepth)));
  CHECK_THAT(deep, StartsWith("t.json: (root): JSON nested deeper than 64 levels"));
  // the 60000-level array (it overflowed the stack while the message was built)
  const std::string huge = error_of(nested(60000));
  CHECK_THAT(huge, Contains("nested deeper than 64 levels"));
  CHECK(lines_of(huge).size() == 1);
  CHECK(huge.size() < 200);
  // a large value where another type belongs is shown by its first characters only
  std::string big = "[";
  for (int i = 0; i < 200000; ++i) big += std::to_string(i) + ",";
  big += "0]";
  const std::string msg = error_of(with_model(R"("name": )" + big));
  CHECK_THAT(msg, StartsWith("t.json: name: expected a string, got array [0,1,2,"));
  CHECK(msg.size() < 150);
}

TEST_CASE("sweep inputs: a sweep file is a regular file or a pipe of at most 16 MiB", "[sweep_inputs]") {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("slipsweep_inputs_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  SECTION("devices") {
    for (const std::string dev : {"/dev/zero", "/dev/urandom", "/dev/null"}) {
      INFO(dev);
      CHECK(load_error(dev) == dev + ": not a regular file or a pipe (a character device); a sweep is a JSON file");
    }
  }
  SECTION("a directory") { CHECK(load_error(dir.string()) == dir.string() + ": cannot read: Is a directory"); }
  SECTION("a FIFO without a writer reads as empty, at once") {
    const std::string fifo = (dir / "fifo.json").string();
    REQUIRE(::mkfifo(fifo.c_str(), 0600) == 0);
    CHECK_THAT(load_error(fifo), StartsWith(fifo + ": (root): invalid JSON at byte 1"));
  }
  SECTION("the size bound, exactly") {
    // a valid sweep padded with spaces to 16 MiB is read; one byte more is refused
    const std::string path = (dir / "padded.json").string();
    const std::string text = with_model();
    std::ofstream(path) << text << std::string(kMaxSweepFileBytes - text.size(), ' ');
    REQUIRE(fs::file_size(path) == 16u * 1024 * 1024);
    CHECK(load_error(path) == "(no error)");
    std::ofstream(path, std::ios::app) << ' ';
    CHECK(load_error(path) == path + ": 16777217 bytes, more than the 16 MiB a sweep file may have (a sweep is a few "
                                     "kilobytes of JSON)");
  }
  fs::remove_all(dir);
}

TEST_CASE("sweep inputs: event_tol is at least 4 ulp of dt", "[sweep_inputs]") {
  for (const double dt : {1e-4, 3e-5, 1.0 / 1024}) {
    // the spacing of doubles in [2^e, 2^(e+1)) holding dt is 2^(e-52)
    int e = 0;
    std::frexp(dt, &e);  // dt = f 2^e with f in [0.5, 1): dt lies in [2^(e-1), 2^e)
    const double floor = 4.0 * std::ldexp(1.0, e - 1 - 52);
    INFO("dt = " << dt << ", floor = " << floor);
    auto with_tol = [&](double tol) {
      char buf[128];
      std::snprintf(buf, sizeof buf, R"("integrator": {"dt": %.17g, "event_tol": %.17g})", dt, tol);
      return with_model(buf);
    };
    const std::string msg = error_of(with_tol(floor * 0.99));
    CHECK_THAT(msg, StartsWith("t.json: integrator.event_tol: event_tol = "));
    CHECK_THAT(msg, Contains("4 ulp of dt"));
    // the bound shown (3 digits) is the floor rounded up: a value it allows is allowed
    const double shown = number_after(msg, "must be >= ");
    CHECK(shown >= floor);
    CHECK(shown <= floor * 1.01);
    CHECK(error_of(with_tol(shown)) == "(no error)");
    CHECK(error_of(with_tol(floor)) == "(no error)");
  }
  // the example that hung the bisection
  // 4 ulp(1e-4) = 4 * 2^-66 = 5.421e-20 s, shown rounded up
  CHECK_THAT(error_of(with_model(R"("integrator": {"event_tol": 1e-21})")), Contains("event_tol = 1e-21: must be >= 5.43e-20 s"));
}

TEST_CASE("sweep inputs: dt small against the shortest stance pi sqrt(m/k)", "[sweep_inputs]") {
  // the lightest (60 kg), stiffest (50 kN/m) cell decides
  const std::string model = R"({"l0": 1, "g": 9.81, "gamma_td_deg": 22, "energy": 1860, "apex_height": 1})";
  const std::string axes = R"("axes": [{"param": "m", "values": [90, 60, 75]}, {"param": "k", "values": [20000, 50000]}])";
  const double T = std::numbers::pi * std::sqrt(60.0 / 50000.0);
  auto sweep_with = [&](double dt) {
    char buf[96];
    std::snprintf(buf, sizeof buf, R"("integrator": {"dt": %.17g})", dt);
    return with_model(axes + ", " + buf, model);
  };
  char t[32];
  std::snprintf(t, sizeof t, "%.3g", T);
  const std::string msg = error_of(sweep_with(T / 20 * 1.001));
  CHECK_THAT(msg, StartsWith("t.json: integrator.dt: dt = "));
  // the bound shown (3 digits) is T/20 rounded down: a dt it allows is allowed
  const double shown = number_after(msg, "more than T/20 = ");
  CHECK(shown <= T / 20);
  CHECK(shown >= T / 20 * 0.99);
  CHECK(error_of(sweep_with(shown)).find("more than T/20") == std::string::npos);
  CHECK_THAT(msg, Contains(std::string("T = pi sqrt(m/k) = ") + t + " s"));
  CHECK_THAT(msg, Contains("(m = 60 kg, k = 50000 N m-1)"));
  for (const double absurd : {2.5, 1e12}) CHECK_THAT(error_of(sweep_with(absurd)), StartsWith("t.json: integrator.dt: dt = "));
  // 1e12 s also makes event_tol = 1e-12 s unresolvable: both, the step first
  CHECK_THAT(lines_of(error_of(sweep_with(1e12))).at(1), StartsWith("t.json: integrator.event_tol: event_tol = 1e-12"));
  // coarse but allowed: a warning with the steps per stance
  const Sweep coarse = parse_sweep(sweep_with(T / 20 * 0.999), "t.json");
  REQUIRE(coarse.warnings.size() == 1);
  CHECK_THAT(coarse.warnings[0], StartsWith("t.json: integrator.dt: warning: dt = "));
  CHECK_THAT(coarse.warnings[0], Contains("is coarse: 20 steps per stance"));
  CHECK(parse_sweep(sweep_with(T / 100 * 0.999), "t.json").warnings.empty());
  CHECK(parse_sweep(sweep_with(T / 100 * 1.001), "t.json").warnings.size() == 1);
}

TEST_CASE("sweep inputs: parameters beyond their physical range are refused", "[sweep_inputs]") {
  const std::string fine = R"("integrator": {"dt": 1e-9, "event_tol": 1e-12})";
  CHECK_THAT(error_of(with_model("", R"({"m": 80, "l0": 1, "g": 9.81, "k": 1e300, "gamma_td_deg": 22, "energy": 1860, "apex_height": 1})")),
             StartsWith("t.json: model.k: k = 1e+300: outside the supported range 1e-4..1e9 N m-1"));
  CHECK_THAT(error_of(with_model(fine, R"({"m": 1e-300, "l0": 1, "g": 9.81, "k": 20000, "gamma_td_deg": 22, "energy": 1860, "apex_height": 1})")),
             StartsWith("t.json: model.m: m = 1e-300: outside the supported range 1e-6..1e6 kg"));
  // an axis value, in another form of the parameter: speed 1e5 m/s
  CHECK_THAT(error_of(with_model(R"("axes": [{"param": "speed", "values": [5, 1e5]}])",
                          R"({"m": 80, "l0": 1, "g": 9.81, "k": 20000, "gamma_td_deg": 22, "apex_height": 1})")),
             StartsWith("t.json: axes[0].values[1]: speed = 100000: must be >= 0 and at most 1e4 m s-1"));
  // every range holds the default parameters, and the rule is still checked first
  for (const ParamInfo& info : kParams) CHECK(param_violation(info, info.default_value).empty());
  CHECK(param_violation(param_info(Param::k), -3) == "k = -3: must be > 0");
}

TEST_CASE("sweep inputs: every error of a file at once", "[sweep_inputs]") {
  const std::string text = R"({"nam": "x", "model": {"m": -80, "l0": 1, "g": 9.81, "k": 20000, "gamma_td_deg": 22,
    "energy": 1860, "apex_height": 1}, "axes": [{"param": "c", "values": [-1]}],
    "integrator": {"dt": 0}, "classify": {"max_strides": 0}, "output": 3})";
  const std::vector<std::string> lines = lines_of(error_of(text));
  REQUIRE(lines.size() == 6);
  CHECK_THAT(lines[0], StartsWith("t.json: (root): unknown key 'nam'; did you mean 'name'?"));
  CHECK_THAT(lines[1], StartsWith("t.json: model.m: m = -80: must be > 0"));
  CHECK_THAT(lines[2], StartsWith("t.json: axes[0].values[0]: c = -1: must be >= 0"));
  CHECK_THAT(lines[3], StartsWith("t.json: integrator.dt: dt = 0: must be > 0"));
  CHECK_THAT(lines[4], StartsWith("t.json: classify.max_strides: max_strides = 0"));
  CHECK_THAT(lines[5], StartsWith("t.json: output: expected a string, got number 3"));
  // more than 20: the first 20 and a count of the rest
  std::string many;
  for (int i = 0; i < 30; ++i) many += ", \"zz" + std::to_string(100 + i) + "\": 1";
  const std::vector<std::string> capped = lines_of(error_of("{\"model\": " + kModel + many + "}"));
  REQUIRE(capped.size() == kMaxReportedErrors + 1);
  CHECK(capped.back() == "t.json: 10 more errors not shown");
  // a valid grid keeps its cross checks even when another part is wrong
  const std::vector<std::string> both =
      lines_of(error_of(with_model(R"("integrator": {"dt": 0.5, "event_tol": 1e-6}, "description": 3)")));
  REQUIRE(both.size() == 2);
  CHECK_THAT(both[0], StartsWith("t.json: description: expected a string"));
  CHECK_THAT(both[1], StartsWith("t.json: integrator.dt: dt = 0.5: more than T/20"));
}

TEST_CASE("sweep inputs: suggestions only for near names, else the valid keys", "[sweep_inputs]") {
  // 'reynolds' is far from every key: no suggestion, the keys of the block instead.
  const std::string reynolds = error_of(with_model("", R"({"m": 80, "l0": 1, "g": 9.81, "k": 20000, "gamma_td_deg": 22, "energy": 1860, "apex_height": 1, "reynolds": 3})"));
  CHECK(reynolds.find("did you mean") == std::string::npos);
  CHECK_THAT(reynolds, StartsWith("t.json: model: unknown key 'reynolds'; the keys of model are m, l0, g, k, c, tau, "
                                  "gamma_td, energy, apex_height, gamma_td_deg, alpha0, alpha0_deg, speed, k_rel, froude"));
  CHECK_THAT(error_of(with_model(R"("integrator": {"x": 1})")),
             StartsWith("t.json: integrator: unknown key 'x'; the keys of integrator are dt, event_tol, stance_timeout_periods"));
  CHECK_THAT(error_of(with_model(R"("classify": {"periodic_tolerance": 1e-9})")), Contains("did you mean 'periodic_tol'?"));
  CHECK_THAT(error_of(with_model(R"("integrator": {"DT": 1e-4})")), Contains("did you mean 'dt'?"));
  CHECK_THAT(error_of(with_model(R"("axes": [{"param": "reynolds", "values": [1]}])")),
             StartsWith("t.json: axes[0].param: unknown parameter 'reynolds'; the parameters of a sweep are m, l0,"));
}

TEST_CASE("sweep inputs: cells that fall in the first stride are counted in a warning", "[sweep_inputs]") {
  const std::string model = R"({"m": 80, "g": 9.81, "k": 20000, "energy": 1860})";
  const std::string axes = R"("axes": [{"param": "alpha0_deg", "linspace": [60, 100, 9]},
    {"param": "apex_height", "linspace": [0.8, 1.2, 9]}, {"param": "l0", "values": [0.9, 1.0, 1.1]},
    {"param": "c", "values": [0, 5]}])";
  const Sweep s = parse_sweep(with_model(axes, model), "t.json");
  // brute force over every cell: gamma_td < 0, and y0 at or below the touchdown height
  long long behind = 0, low = 0;
  for (std::size_t i = 0; i < s.cell_count(); ++i) {
    const ModelParams p = s.cell_params(i);
    behind += p.gamma_td < 0;
    low += p.apex_height <= p.l0 * std::cos(p.gamma_td);
  }
  REQUIRE(behind > 0);
  REQUIRE(low > 0);
  CHECK(count_in(s.warnings, "gamma_td < 0 (alpha0 > 90 deg") == behind);
  CHECK(count_in(s.warnings, "at or below the touchdown height") == low);
  CHECK_THAT(s.warnings[0], Contains(" of " + std::to_string(s.cell_count()) + " cells "));
  // none when every cell starts above touchdown with the foot ahead
  CHECK(parse_sweep(with_model(), "t.json").warnings.empty());
}

TEST_CASE("sweep inputs: a speed sweep over apex_height notes that the energy varies", "[sweep_inputs]") {
  const std::string model = R"({"m": 80, "l0": 1, "g": 9.81, "k": 20000, "gamma_td_deg": 22, "speed": 5})";
  const Sweep s = parse_sweep(with_model(R"("axes": [{"param": "apex_height", "values": [1.1, 0.95, 1.0]}])", model), "t.json");
  REQUIRE(s.notes.size() == 1);
  char range[64];
  std::snprintf(range, sizeof range, "%.4g to %.4g J", 80 * 9.81 * 0.95 + 0.5 * 80 * 25, 80 * 9.81 * 1.1 + 0.5 * 80 * 25);
  CHECK_THAT(s.notes[0], Contains("with apex_height swept the energy"));
  CHECK_THAT(s.notes[0], Contains(range));
  // no note when the energy is given, or nothing it depends on is swept
  CHECK(parse_sweep(with_model(R"("axes": [{"param": "apex_height", "values": [1.1, 0.95]}])",
                        R"({"m": 80, "l0": 1, "g": 9.81, "k": 20000, "gamma_td_deg": 22, "energy": 1860})"),
                    "t.json")
            .notes.empty());
  CHECK(parse_sweep(with_model(R"("axes": [{"param": "k", "values": [1e4, 2e4]}])",
                        R"({"m": 80, "l0": 1, "g": 9.81, "gamma_td_deg": 22, "speed": 5, "apex_height": 1})"),
                    "t.json")
            .notes.empty());
}
