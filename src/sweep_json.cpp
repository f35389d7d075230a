/// @file sweep_json.cpp
/// The JSON sweep format: parsing, validation (every error names source and JSON path),
/// grid expansion, the normalized form, output size estimates and sweep comparison.
/// The only file that includes nlohmann/json.

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <numbers>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "slipsweep/fields.hpp"
#include "slipsweep/sweep.hpp"

namespace slipsweep {
namespace {

using json = nlohmann::json;

constexpr std::uint64_t kMaxCells = std::uint64_t{1} << 40;       // grid limit
constexpr std::uint64_t kMaxAxisValues = std::uint64_t{1} << 27;  // one axis' coordinates in memory

// ---- formatting ---------------------------------------------------------------------------

/// Shortest round-trip text of a double ("0.1", "-3", "95", "inf").
std::string fmt(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  std::string s = json(v).dump();
  if (s.size() > 2 && s.ends_with(".0")) s.resize(s.size() - 2);
  return s;
}

/// A JSON value for a one-line message, truncated.
std::string show(const json& j) {
  std::string s = j.dump();
  if (s.size() > 60) s = s.substr(0, 57) + "...";
  return s;
}

/// "string \"abc\"", "array [1,2]": what was found instead.
std::string found(const json& j) { return j.is_null() ? "null" : std::string(j.type_name()) + " " + show(j); }

std::string child(const std::string& path, std::string_view key) {
  return path.empty() ? std::string(key) : path + "." + std::string(key);
}
std::string item(const std::string& path, std::size_t i) { return path + "[" + std::to_string(i) + "]"; }

// ---- key suggestions ----------------------------------------------------------------------

/// Case-insensitive Levenshtein distance.
std::size_t edit_distance(std::string_view a, std::string_view b) {
  auto lower = [](char c) { return static_cast<char>(std::tolower(static_cast<unsigned char>(c))); };
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diag = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (lower(a[i - 1]) == lower(b[j - 1]) ? 0 : 1)});
      diag = up;
    }
  }
  return row[b.size()];
}

/// A word a user may write for a valid name (the name itself, or a synonym), for suggestions
/// only (the accepted input forms are kParamForms).
struct Alias {
  std::string_view word;
  std::string_view name;
};

/// Parameter synonyms (symbols of docs/model.md and plain words), so 'stifness' suggests 'k'.
constexpr Alias kParamAliases[] = {
    {"mass", "m"},           {"body_mass", "m"},       {"length", "l0"},         {"leg_length", "l0"},
    {"rest_length", "l0"},   {"gravity", "g"},         {"stiffness", "k"},       {"spring", "k"},
    {"damping", "c"},        {"damper", "c"},          {"torque", "tau"},        {"hip_torque", "tau"},
    {"gamma", "gamma_td"},   {"angle", "gamma_td_deg"}, {"angle_deg", "gamma_td_deg"},
    {"alpha", "alpha0"},     {"angle_of_attack", "alpha0_deg"}, {"attack", "alpha0_deg"},
    {"E", "energy"},         {"v0", "speed"},          {"velocity", "speed"},         {"y0", "apex_height"},    {"height", "apex_height"}, {"apex", "apex_height"},
};

/// The valid name closest to `key` by edit distance (aliases count for their name).
std::string_view closest(std::string_view key, const std::vector<std::string_view>& names,
                         const std::vector<Alias>& aliases) {
  std::string_view best = names.front();
  std::size_t best_d = std::numeric_limits<std::size_t>::max();
  auto consider = [&](std::string_view word, std::string_view name) {
    const std::size_t d = edit_distance(key, word);
    if (d < best_d) best_d = d, best = name;
  };
  for (std::string_view n : names) consider(n, n);
  for (const Alias& a : aliases)
    if (std::find(names.begin(), names.end(), a.name) != names.end()) consider(a.word, a.name);
  return best;
}

/// Every accepted parameter input name (the parameters and their forms).
std::vector<std::string_view> param_names() {
  std::vector<std::string_view> n;
  for (const ParamForm& f : param_forms()) n.push_back(f.name);
  return n;
}

std::vector<Alias> param_aliases() { return {std::begin(kParamAliases), std::end(kParamAliases)}; }

// ---- the reader: typed access with errors "<source>: <path>: <what>" ----------------------

struct Reader {
  std::string source;

  [[noreturn]] void fail(const std::string& path, const std::string& what) const {
    throw InputError(source + ": " + (path.empty() ? "(root)" : path) + ": " + what);
  }

  const json& object(const json& j, const std::string& path) const {
    if (!j.is_object()) fail(path, "expected an object, got " + found(j));
    return j;
  }
  const json& array(const json& j, const std::string& path) const {
    if (!j.is_array()) fail(path, "expected an array, got " + found(j));
    return j;
  }
  std::string string(const json& j, const std::string& path) const {
    if (!j.is_string()) fail(path, "expected a string, got " + found(j));
    std::string s = j.get<std::string>();
    if (s.empty()) fail(path, "must not be empty");
    return s;
  }
  double number(const json& j, const std::string& path) const {
    if (!j.is_number()) fail(path, "expected a number, got " + found(j));
    const double v = j.get<double>();
    if (!std::isfinite(v)) fail(path, fmt(v) + ": must be a finite number");
    return v;
  }
  /// An integral number (3 or 3.0), returned as double for range checks by the caller.
  double integer(const json& j, const std::string& path) const {
    if (!j.is_number()) fail(path, "expected an integer, got " + found(j));
    const double v = number(j, path);
    if (v != std::floor(v)) fail(path, "expected an integer, got " + fmt(v));
    return v;
  }

  /// Every key of `obj` must be in `names`; else the closest one is suggested.
  void known_keys(const json& obj, const std::string& path, const std::vector<std::string_view>& names,
                  const std::vector<Alias>& aliases = {}) const {
    for (const auto& [key, value] : obj.items())
      if (std::find(names.begin(), names.end(), key) == names.end())
        fail(path, "unknown key '" + key + "'; did you mean '" + std::string(closest(key, names, aliases)) + "'?");
  }

  /// A parameter value as written in `form`, checked by the form's and the parameter's
  /// rules; returns SI.
  double param(const std::string& path, const ParamForm& form, double v) const {
    if (const std::string bad = form_violation(form, v); !bad.empty()) fail(path, bad);
    return form_to_si(form, v);
  }
};

/// Parse JSON text, rejecting duplicate keys (nlohmann would keep the last silently).
json parse_text(const std::string& text, const Reader& rd) {
  struct Frame {
    bool array;
    std::size_t index = 0;  // current element of an array
    std::string key;        // current key of an object
    std::set<std::string> keys;
  };
  std::vector<Frame> stack;
  auto path_of = [&](std::size_t frames) {
    std::string p;
    for (std::size_t i = 0; i < frames; ++i) p = stack[i].array ? item(p, stack[i].index) : child(p, stack[i].key);
    return p;
  };
  auto element_done = [&] {
    if (!stack.empty() && stack.back().array) ++stack.back().index;
  };
  const json::parser_callback_t cb = [&](int, json::parse_event_t ev, json& parsed) {
    switch (ev) {
      case json::parse_event_t::object_start: stack.push_back(Frame{false, 0, {}, {}}); break;
      case json::parse_event_t::array_start: stack.push_back(Frame{true, 0, {}, {}}); break;
      case json::parse_event_t::key: {
        Frame& f = stack.back();
        f.key = parsed.get<std::string>();
        if (!f.keys.insert(f.key).second) rd.fail(path_of(stack.size() - 1), "duplicate key '" + f.key + "'");
        break;
      }
      case json::parse_event_t::object_end:
      case json::parse_event_t::array_end:
        stack.pop_back();
        element_done();
        break;
      case json::parse_event_t::value: element_done(); break;
    }
    return true;
  };
  try {
    return json::parse(text, cb);
  } catch (const json::parse_error& e) {
    std::string what = e.what();
    if (const auto p = what.find("] "); what.rfind("[json.exception", 0) == 0 && p != std::string::npos)
      what = what.substr(p + 2);
    rd.fail("", "invalid JSON at byte " + std::to_string(e.byte) + ": " + what);
  } catch (const json::out_of_range& e) {
    // a number beyond the double range (1e999): the path is where the parser stopped
    std::string what = e.what();
    if (const auto p = what.find("] "); p != std::string::npos) what = what.substr(p + 2);
    rd.fail(path_of(stack.size()), what + ": must be a finite number");
  }
}

// ---- the sweep ----------------------------------------------------------------------------

/// A parameter set in "model".
struct Fixed {
  std::string key;  // as written (a form name)
  Param param;
  Conversion conversion;
  double value;     // as written
  double si;
};

/// An axis before expansion.
struct PendingAxis {
  Axis axis;
  const ParamForm* form = nullptr;
  std::string path;   // "axes[i]"
  std::string kind;   // "values", "linspace" or "logspace"
  double start = 0, stop = 0;
  std::uint64_t count = 0;
};

/// Product of the axis lengths, or a message when it overflows 64 bits or exceeds kMaxCells.
std::optional<std::string> grid_too_large(const std::vector<std::uint64_t>& counts, std::uint64_t& cells) {
  cells = 1;
  std::string dims;
  for (std::uint64_t n : counts) dims += (dims.empty() ? "" : " x ") + std::to_string(n);
  for (std::uint64_t n : counts) {
    if (n != 0 && cells > std::numeric_limits<std::uint64_t>::max() / n)
      return "the grid " + dims + " has more cells than a 64-bit count can hold";
    cells *= n;
  }
  if (cells > kMaxCells)
    return "the grid " + dims + " has " + std::to_string(cells) + " cells, more than the limit 2^40 = " +
           std::to_string(kMaxCells);
  return std::nullopt;
}

/// Read "axes[i]": its parameter and its coordinates (values now; linspace/logspace bounds only).
PendingAxis read_axis(const Reader& rd, const json& a, const std::string& path) {
  rd.object(a, path);
  rd.known_keys(a, path, {"param", "values", "linspace", "logspace"});
  if (!a.contains("param")) rd.fail(path, "missing key 'param'");
  PendingAxis pa;
  pa.path = path;
  const std::string name = rd.string(a["param"], child(path, "param"));
  const ParamForm* form = find_param_form(name);
  if (!form)
    rd.fail(child(path, "param"), "unknown parameter '" + name + "'; did you mean '" +
                                      std::string(closest(name, param_names(), param_aliases())) + "'?");
  pa.form = form;
  pa.axis.name = name;
  pa.axis.param = form->param;
  pa.axis.to_si = form->num / form->den;
  pa.axis.offset = form->offset;
  pa.axis.conversion = form->conversion;
  pa.axis.units = std::string(form->units);

  // exactly one of values / linspace / logspace
  std::vector<std::string> kinds;
  for (const char* k : {"values", "linspace", "logspace"})
    if (a.contains(k)) kinds.push_back(k);
  if (kinds.empty()) rd.fail(path, "give one of values, linspace, logspace");
  if (kinds.size() > 1) rd.fail(path, "give only one of values, linspace, logspace (found " + kinds[0] + " and " + kinds[1] + ")");
  pa.kind = kinds[0];
  const std::string kp = child(path, pa.kind);
  const json& spec = rd.array(a[pa.kind], kp);

  if (pa.kind == "values") {
    if (spec.empty()) rd.fail(kp, "must not be empty");
    for (std::size_t j = 0; j < spec.size(); ++j) pa.axis.values.push_back(rd.number(spec[j], item(kp, j)));
    pa.count = pa.axis.values.size();
    return pa;
  }
  if (spec.size() != 3) rd.fail(kp, "expected [start, stop, count], got " + show(spec));
  pa.start = rd.number(spec[0], item(kp, 0));
  pa.stop = rd.number(spec[1], item(kp, 1));
  const double count = rd.integer(spec[2], item(kp, 2));
  if (count < 1) rd.fail(item(kp, 2), "count = " + fmt(count) + ": must be an integer >= 1");
  if (count > static_cast<double>(kMaxAxisValues))
    rd.fail(item(kp, 2), "count = " + fmt(count) + ": more than 2^27 values on one axis");
  pa.count = static_cast<std::uint64_t>(count);
  if (pa.kind == "logspace") {
    if (!(pa.start > 0)) rd.fail(item(kp, 0), "start = " + fmt(pa.start) + ": must be > 0 for logspace");
    if (!(pa.stop > 0)) rd.fail(item(kp, 1), "stop = " + fmt(pa.stop) + ": must be > 0 for logspace");
  }
  return pa;
}

/// Expand linspace / logspace and apply the model rules to every coordinate.
void expand_axis(const Reader& rd, PendingAxis& pa) {
  Axis& ax = pa.axis;
  const std::string kp = child(pa.path, pa.kind);
  if (pa.kind == "values") {
    for (std::size_t j = 0; j < ax.values.size(); ++j) rd.param(item(kp, j), *pa.form, ax.values[j]);
    return;
  }
  // the endpoints as written, then every generated value
  rd.param(item(kp, 0), *pa.form, pa.start);
  rd.param(item(kp, 1), *pa.form, pa.stop);
  const std::uint64_t n = pa.count;
  ax.values.resize(n);
  for (std::uint64_t i = 0; i < n; ++i) {
    if (n == 1 || i == 0) {
      ax.values[i] = pa.start;
    } else if (i == n - 1) {
      ax.values[i] = pa.stop;
    } else if (pa.kind == "linspace") {
      ax.values[i] = pa.start + static_cast<double>(i) * (pa.stop - pa.start) / static_cast<double>(n - 1);
    } else {
      ax.values[i] = pa.start * std::pow(pa.stop / pa.start, static_cast<double>(i) / static_cast<double>(n - 1));
    }
    rd.param(kp + " value " + std::to_string(i), *pa.form, ax.values[i]);
  }
}

/// Read one option block (its table: kIntegratorOptions or kClassifyOptions) into `block`
/// and the normalized `norm`; unset options keep their defaults.
template <class Block>
void read_block(const Reader& rd, const json& root, Block& block, json& norm) {
  const std::string name(block_name(&block));
  const auto table = option_table(&block);
  if (root.contains(name)) {
    const json& j = rd.object(root[name], name);
    std::vector<std::string_view> keys;
    for (const OptionInfo<Block>& opt : table) keys.push_back(opt.key);
    rd.known_keys(j, name, keys);
    for (const OptionInfo<Block>& opt : table) {
      const std::string key(opt.key);
      if (!j.contains(key)) continue;
      const std::string path = child(name, key);
      if (opt.real) {
        block.*opt.real = rd.number(j[key], path);
      } else {
        // unsigned 32-bit counts: out-of-range values get the table rule
        const double v = rd.integer(j[key], path);
        if (v < 0 || v > std::numeric_limits<std::uint32_t>::max())
          rd.fail(path, key + " = " + fmt(v) + ": " + std::string(opt.rule.text));
        block.*opt.count = static_cast<std::uint32_t>(v);
      }
    }
  }
  json out = json::object();
  for (const OptionInfo<Block>& opt : table)
    out[std::string(opt.key)] = opt.real ? json(block.*opt.real) : json(block.*opt.count);
  norm[name] = std::move(out);
}

/// Read "integrator" and "classify" into `o` and the normalized `norm`; then validate(RunOptions).
void read_options(const Reader& rd, const json& root, RunOptions& o, json& norm) {
  read_block(rd, root, o.integrator, norm);
  read_block(rd, root, o.classify, norm);
  try {
    validate(o);
  } catch (const OptionError& e) {
    rd.fail(child(std::string(e.block), e.key), e.what());
  }
}

/// The longest spring half-period pi sqrt(m/k) [s] of the grid: largest m over smallest k.
double max_half_period(const ModelParams& base, const std::vector<Axis>& axes) {
  double m = base.m, k = base.k;
  for (const Axis& a : axes)
    for (std::size_t j = 0; j < a.values.size(); ++j) {
      if (a.param == Param::m) m = j == 0 ? a.param_at(j) : std::max(m, a.param_at(j));
      if (a.param == Param::k) k = j == 0 ? a.param_at(j) : std::min(k, a.param_at(j));
    }
  return half_period(m, k);
}

/// Read "fixed_points" (the table kFixedPointOptions) into `f`; then validate(FixedPointOptions).
/// The block goes into the normalized sweep only when given, so that the normalized form of a
/// sweep without it (stored in basin files) does not change.
void read_fixed_point_options(const Reader& rd, const json& root, FixedPointOptions& f, json& norm) {
  if (!root.contains("fixed_points")) return;
  const json& j = rd.object(root["fixed_points"], "fixed_points");
  std::vector<std::string_view> names;
  for (const FixedPointOptionInfo& o : kFixedPointOptions) names.push_back(o.name);
  rd.known_keys(j, "fixed_points", names);
  json out = json::object();
  for (const FixedPointOptionInfo& o : kFixedPointOptions) {
    const std::string key(o.name), path = child("fixed_points", key);
    if (o.count != nullptr) {
      if (j.contains(key)) {
        const double v = rd.integer(j[key], path);
        if (v < 0 || v > std::numeric_limits<std::uint32_t>::max()) rd.fail(path, key + " = " + fmt(v) + ": out of range");
        f.*o.count = static_cast<std::uint32_t>(v);
      }
      out[key] = f.*o.count;
    } else {
      if (j.contains(key)) f.*o.number = rd.number(j[key], path);
      out[key] = f.*o.number;
    }
  }
  try {
    validate(f);
  } catch (const InputError& e) {
    const std::string msg = e.what();
    rd.fail(child("fixed_points", msg.substr(0, msg.find(" = "))), msg);
  }
  norm["fixed_points"] = out;
}

std::string default_name(const std::string& source) {
  const std::string stem = std::filesystem::path(source).stem().string();
  return stem.empty() ? "sweep" : stem;
}

// ---- describe_difference ------------------------------------------------------------------

/// First difference between a (the file) and b (the sweep) at or below `path`, or "".
std::string first_difference(const json& a, const json& b, const std::string& path) {
  const std::string at = path.empty() ? "(root)" : path;
  if (a.is_object() && b.is_object()) {
    std::set<std::string> keys;
    for (const auto& [k, v] : a.items()) keys.insert(k);
    for (const auto& [k, v] : b.items()) keys.insert(k);
    for (const std::string& k : keys) {
      const std::string p = child(path, k);
      if (!a.contains(k)) return p + ": absent in the file, " + show(b[k]) + " in the sweep";
      if (!b.contains(k)) return p + ": " + show(a[k]) + " in the file, absent in the sweep";
      if (std::string d = first_difference(a[k], b[k], p); !d.empty()) return d;
    }
    return "";
  }
  if (a.is_array() && b.is_array()) {
    const std::size_t n = std::min(a.size(), b.size());
    for (std::size_t i = 0; i < n; ++i)
      if (std::string d = first_difference(a[i], b[i], item(path, i)); !d.empty()) return d;
    if (a.size() > n) return item(path, n) + ": " + show(a[n]) + " in the file, absent in the sweep";
    if (b.size() > n) return item(path, n) + ": absent in the file, " + show(b[n]) + " in the sweep";
    return "";
  }
  if (a == b) return "";  // numbers compare by value (20000 == 20000.0)
  return at + ": " + show(a) + " in the file, " + show(b) + " in the sweep";
}

std::string gigabytes(std::uint64_t bytes) {
  const double gb = static_cast<double>(bytes) / 1e9;
  char buf[32];
  std::snprintf(buf, sizeof buf, gb < 1000 ? "%.3g" : "%.0f", gb);
  return buf;
}

}  // namespace

// ---- public API ---------------------------------------------------------------------------

/// A note for touchdown angles in degrees that look like another quantity: every value below
/// 1.6 (radians typed as degrees: 1.6 rad is 92 deg) or a value above 45 (an angle of attack,
/// measured from the ground, typed as the angle from vertical). "" when neither applies.
std::string angle_warning(std::string_view name, const std::vector<double>& values) {
  if (name != "gamma_td_deg" || values.empty()) return "";
  const auto hi = std::max_element(values.begin(), values.end(), [](double a, double b) { return std::abs(a) < std::abs(b); });
  if (std::abs(*hi) < 1.6)
    return "warning: every value is below 1.6 degrees; if these are radians, write gamma_td instead";
  if (std::abs(*hi) > 45.0)
    return "warning: values up to " + fmt(*hi) + " degrees from vertical; if these are angles of attack "
           "(from the ground), write alpha0_deg instead (alpha0_deg = 90 - gamma_td_deg)";
  return "";
}

Sweep parse_sweep(const std::string& json_text, const std::string& source) {
  const Reader rd{source};
  const json root = parse_text(json_text, rd);
  rd.object(root, "");
  rd.known_keys(root, "", {"name", "description", "model", "axes", "integrator", "classify", "fixed_points", "output"});

  Sweep s;
  json norm = json::object();
  s.name = root.contains("name") ? rd.string(root["name"], "name") : default_name(source);
  norm["name"] = s.name;
  if (root.contains("description")) norm["description"] = rd.string(root["description"], "description");

  // model: fixed parameters, as written, each checked by the model rules
  if (!root.contains("model")) rd.fail("", "missing key 'model'");
  const json& model = rd.object(root["model"], "model");
  rd.known_keys(model, "model", param_names(), param_aliases());
  std::vector<Fixed> fixed;
  for (const auto& [key, value] : model.items()) {
    const std::string path = child("model", key);
    const ParamForm& form = *find_param_form(key);
    for (const Fixed& f : fixed)
      if (f.param == form.param)
        rd.fail(path, "'" + key + "' and '" + f.key + "' are the same parameter; give only one");
    const double v = rd.number(value, path);
    const double si = rd.param(path, form, v);
    fixed.push_back({key, form.param, form.conversion, v, form.conversion == Conversion::affine ? si : std::nan("")});
  }
  auto fixed_of = [&](Param which) -> const Fixed* {
    for (const Fixed& f : fixed)
      if (f.param == which) return &f;
    return nullptr;
  };

  // axes: parameter, no overlap with model or each other
  std::vector<PendingAxis> pending;
  if (root.contains("axes")) {
    const json& axes = rd.array(root["axes"], "axes");
    for (std::size_t i = 0; i < axes.size(); ++i) {
      const std::string path = item("axes", i);
      PendingAxis pa = read_axis(rd, axes[i], path);
      const std::string ppath = child(path, "param");
      if (const Fixed* f = fixed_of(pa.axis.param))
        rd.fail(ppath, "'" + pa.axis.name + "' is both swept and fixed (model." + f->key + "); remove one");
      for (std::size_t j = 0; j < pending.size(); ++j)
        if (pending[j].axis.param == pa.axis.param)
          rd.fail(ppath, "'" + pa.axis.name + "' is already swept by " + item("axes", j) + " ('" +
                             pending[j].axis.name + "'); sweep each parameter once");
      pending.push_back(std::move(pa));
    }
  }
  auto swept = [&](Param which) {
    return std::any_of(pending.begin(), pending.end(), [&](const PendingAxis& pa) { return pa.axis.param == which; });
  };

  // every parameter but the optional ones is required, in one of its forms
  for (const ParamInfo& info : kParams) {
    if (info.optional || fixed_of(info.param) || swept(info.param)) continue;
    std::string what = "missing parameter '" + std::string(info.name) + "'";
    std::string others;
    for (const ParamForm& f : kParamForms)
      if (f.param == info.param) others += (others.empty() ? "" : " or ") + std::string(f.name);
    if (!others.empty()) what += " (or " + others + ")";
    rd.fail("model", what + ": fix it in model or sweep it in axes");
  }

  // grid size before any expansion
  std::vector<std::uint64_t> counts;
  for (const PendingAxis& pa : pending) counts.push_back(pa.count);
  std::uint64_t cells = 0;
  if (const auto too_large = grid_too_large(counts, cells)) rd.fail("axes", *too_large);

  for (PendingAxis& pa : pending) expand_axis(rd, pa);
  read_options(rd, root, s.options, norm);
  read_fixed_point_options(rd, root, s.fixed_points, norm);
  for (const Fixed& f : fixed)
    if (const std::string w = angle_warning(f.key, {f.value}); !w.empty()) s.warnings.push_back(source + ": " + child("model", f.key) + ": " + w);
  for (const PendingAxis& pa : pending)
    if (const std::string w = angle_warning(pa.axis.name, pa.axis.values); !w.empty())
      s.warnings.push_back(source + ": " + pa.path + ": " + w);

  s.output = root.contains("output") ? rd.string(root["output"], "output") : "results/" + s.name + ".h5";

  // base: fixed values, c/tau defaults, axis first values (SI)
  json norm_model = json::object();
  for (const Fixed& f : fixed) {
    if (f.conversion == Conversion::affine)
      param_ref(s.base, f.param) = f.si;
    else
      s.cell_dependent.push_back({f.param, f.conversion, f.value});
    norm_model[f.key] = model[f.key];
  }
  for (const ParamInfo& info : kParams)
    if (info.optional && !fixed_of(info.param) && !swept(info.param)) {
      s.base.*info.member = info.default_value;
      const double d = info.default_value;  // integral defaults are written as integers ("c": 0)
      norm_model[std::string(info.name)] =
          d == std::trunc(d) && std::abs(d) < 1e15 ? json(static_cast<std::int64_t>(d)) : json(d);
    }
  for (PendingAxis& pa : pending) {
    param_ref(s.base, pa.axis.param) = pa.axis.param_at(0);
    s.axes.push_back(std::move(pa.axis));
  }
  // forms that depend on the cell: the base holds the first cell's value
  const bool dependent_axis = std::any_of(s.axes.begin(), s.axes.end(), [](const Axis& a) { return a.conversion != Conversion::affine; });
  if (!s.cell_dependent.empty() || dependent_axis) s.base = s.cell_params(0);
  // the stance timeout in steps must be representable for every cell
  try {
    validate_timeout(s.options.integrator, max_half_period(s.base, s.axes));
  } catch (const OptionError& e) {
    rd.fail(child(std::string(e.block), e.key), e.what());
  }

  norm["model"] = std::move(norm_model);
  norm["axes"] = root.contains("axes") ? root["axes"] : json::array();
  norm["output"] = s.output;
  s.normalized_json = norm.dump();
  return s;
}

Sweep load_sweep(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw InputError(path + ": cannot read: " + std::strerror(EISDIR));
  errno = 0;
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot read: " + std::strerror(errno ? errno : ENOENT));
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) throw InputError(path + ": cannot read: " + std::strerror(errno ? errno : EIO));
  return parse_sweep(text, path);
}

std::uint64_t output_bytes_per_cell() { return kResultBytesPerCell; }

std::uint64_t estimated_output_bytes(const Sweep& sweep) {
  return static_cast<std::uint64_t>(sweep.cell_count()) * output_bytes_per_cell();
}

void check_output_fits(const Sweep& sweep, const std::string& output_path, std::uint64_t bytes_per_cell) {
  namespace fs = std::filesystem;
  std::vector<std::uint64_t> counts;
  for (const Axis& a : sweep.axes) counts.push_back(a.values.size());
  std::uint64_t cells = 0;
  if (const auto too_large = grid_too_large(counts, cells)) throw InputError(output_path + ": " + *too_large);
  const std::uint64_t per_cell = bytes_per_cell > 0 ? bytes_per_cell : output_bytes_per_cell();
  const std::uint64_t need = cells > 0 && per_cell > std::numeric_limits<std::uint64_t>::max() / cells
                                    ? std::numeric_limits<std::uint64_t>::max()
                                    : cells * per_cell;

  // nearest existing parent directory of the output
  std::error_code ec;
  fs::path dir = fs::absolute(output_path, ec).parent_path();
  while (!fs::exists(dir, ec) && dir.has_parent_path() && dir.parent_path() != dir) dir = dir.parent_path();
  const fs::space_info space = fs::space(dir, ec);
  if (ec) throw InputError(output_path + ": cannot check the free space of " + dir.string() + ": " + ec.message());
  // finish() writes the canonical copy while the partial file still exists: room for both.
  if (need > space.available / 2)
    throw InputError(output_path + ": the output needs about " + gigabytes(need) + " GB but only " +
                     gigabytes(space.available) + " GB are free (room for it twice: the partial file and the final copy)");
}

std::string describe_difference(const std::string& file_json, const std::string& sweep_json) {
  auto parse = [](const std::string& text, const char* which) {
    try {
      json j = json::parse(text);
      if (j.is_object()) j.erase("output"), j.erase("description");
      return j;
    } catch (const json::parse_error& e) {
      throw InputError(std::string("the ") + which + "'s sweep JSON is not valid JSON: " + e.what());
    }
  };
  return first_difference(parse(file_json, "file"), parse(sweep_json, "sweep"), "");
}

}  // namespace slipsweep
