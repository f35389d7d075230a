/// @file sweep_json.cpp
/// The JSON sweep format: parsing, validation (every error names source and JSON path; all
/// errors of a file are reported at once), grid expansion, the normalized form and sweep
/// comparison. The checks over the whole grid are in sweep_checks.cpp, reading the file in
/// sweep_file.cpp.

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <iterator>
#include <limits>
#include <numbers>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include "json_reader.hpp"
#include "slipsweep/sweep.hpp"
#include "sweep_checks.hpp"

namespace slipsweep {
namespace {

using namespace detail;  // the JSON reader and the grid checks

constexpr std::uint64_t kMaxAxisValues = std::uint64_t{1} << 27;  // one axis' coordinates in memory
constexpr std::size_t kMaxNameBytes = 200;                          // a sweep's name: a file name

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

/// Read "axes[i]": its parameter and its coordinates (values now; linspace/logspace bounds only).
PendingAxis read_axis(Reader& rd, const json& a, const std::string& path) {
  rd.object(a, path);
  const bool keys_ok = rd.known_keys(a, path, {"param", "values", "linspace", "logspace"});
  if (!a.contains("param")) rd.fail(path, "missing key 'param'");
  PendingAxis pa;
  pa.path = path;
  const std::string name = rd.string(a["param"], child(path, "param"));
  const ParamForm* form = find_param_form(name);
  if (!form) rd.fail(child(path, "param"), unknown("parameter", name, "a sweep", param_names(), param_aliases()));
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
  if (kinds.empty() && !keys_ok) throw Reported{};  // an unknown key (reported) was likely the attempt
  if (kinds.empty()) rd.fail(path, "give one of values, linspace, logspace");
  if (kinds.size() > 1) rd.fail(path, "give only one of values, linspace, logspace (found " + kinds[0] + " and " + kinds[1] + ")");
  pa.kind = kinds[0];
  const std::string kp = child(path, pa.kind);
  const json& spec = rd.array(a[pa.kind], kp);

  if (pa.kind == "values") {
    if (spec.empty()) rd.fail(kp, "must not be empty");
    if (spec.size() > kMaxAxisValues) rd.fail(kp, std::to_string(spec.size()) + " values: more than 2^27 on one axis");
    for (std::size_t j = 0; j < spec.size(); ++j) pa.axis.values.push_back(rd.number(spec[j], item(kp, j)));
    pa.count = pa.axis.values.size();
  } else {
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
  }
  if (!keys_ok) throw Reported{};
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
/// and the normalized `norm`, each option checked by its table rule; unset options keep
/// their defaults. Returns whether every option was valid.
template <class Block>
bool read_block(Reader& rd, const json& root, Block& block, json& norm) {
  const std::string name(block_name(&block));
  const auto table = option_table(&block);
  bool ok = true;
  if (root.contains(name)) {
    if (!rd.attempt([&] { rd.object(root[name], name); })) return false;
    const json& j = root[name];
    std::vector<std::string_view> keys;
    for (const OptionInfo<Block>& opt : table) keys.push_back(opt.key);
    ok = rd.known_keys(j, name, keys);
    for (const OptionInfo<Block>& opt : table) {
      const std::string key(opt.key);
      if (!j.contains(key)) continue;
      const std::string path = child(name, key);
      ok &= rd.attempt([&] {
        if (opt.real) {
          block.*opt.real = rd.number(j[key], path);
        } else {
          // unsigned 32-bit counts: out-of-range values get the table rule
          const double v = rd.integer(j[key], path);
          if (v < 0 || v > std::numeric_limits<std::uint32_t>::max())
            rd.fail(path, key + " = " + fmt(v) + ": " + std::string(opt.rule.text));
          block.*opt.count = static_cast<std::uint32_t>(v);
        }
        if (const std::string bad = rule_violation(opt.key, opt.rule, opt.get(block)); !bad.empty()) rd.fail(path, bad);
      });
    }
  }
  json out = json::object();
  for (const OptionInfo<Block>& opt : table)
    out[std::string(opt.key)] = opt.real ? json(block.*opt.real) : json(block.*opt.count);
  norm[name] = std::move(out);
  return ok;
}

/// Read "integrator" and "classify" into `o` and the normalized `norm`. Returns whether
/// every option satisfied its table rule.
bool read_options(Reader& rd, const json& root, RunOptions& o, json& norm) {
  const bool integrator_ok = read_block(rd, root, o.integrator, norm);
  const bool classify_ok = read_block(rd, root, o.classify, norm);
  return integrator_ok && classify_ok;
}

/// The cross rules of validate(RunOptions) (event_tol against dt).
void check_option_pairs(Reader& rd, const RunOptions& o) {
  rd.attempt([&] {
    try {
      validate(o);
    } catch (const OptionError& e) {
      rd.fail(child(std::string(e.block), e.key), e.what());
    }
  });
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

/// Read "fixed_points" (the table kFixedPointOptions) like the other option blocks, each
/// option checked by its rule. The block goes into the normalized sweep only when given, so
/// that the normalized form of a sweep without it (stored in basin files) does not change.
void read_fixed_point_options(Reader& rd, const json& root, FixedPointOptions& f, json& norm) {
  if (root.contains("fixed_points")) read_block(rd, root, f, norm);
}

/// "" when `name` can name a file in results/; else what is wrong with it.
std::string name_problem(const std::string& name) {
  const std::string rule = "must be a plain file name (no '/' or '\\', not '.' or '..', no control characters): "
                           "it names the output results/NAME.h5";
  if (name == "." || name == "..") return quoted(name, 60) + ": " + rule;
  for (const unsigned char c : name)
    if (c == '/' || c == '\\' || c < 0x20 || c == 0x7f) return quoted(name, 60) + ": " + rule;
  if (name.size() > kMaxNameBytes)
    return std::to_string(name.size()) + " bytes: at most " + std::to_string(kMaxNameBytes) + " (it names the output file)";
  return "";
}

/// The file stem, or "sweep" when it is not a plain file name.
std::string default_name(const std::string& source) {
  const std::string stem = std::filesystem::path(source).stem().string();
  return stem.empty() || !name_problem(stem).empty() ? "sweep" : stem;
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

}  // namespace

// ---- public API ---------------------------------------------------------------------------

Sweep parse_sweep(const std::string& json_text, const std::string& source) {
  Reader rd{source, {}, 0};
  const json root = parse_text(json_text, rd);  // a syntax error ends here, alone
  rd.object(root, "");
  rd.known_keys(root, "", {"name", "description", "model", "axes", "integrator", "classify", "fixed_points", "output"});

  Sweep s;
  json norm = json::object();
  s.name = default_name(source);
  if (root.contains("name"))
    rd.attempt([&] {
      s.name = rd.string(root["name"], "name");
      if (const std::string bad = name_problem(s.name); !bad.empty()) rd.fail("name", bad);
    });
  norm["name"] = s.name;
  if (root.contains("description"))
    rd.attempt([&] { norm["description"] = rd.string(root["description"], "description"); });

  // model: fixed parameters, as written, each checked by the model rules
  bool model_ok = false;
  std::vector<Fixed> fixed;
  std::vector<Param> given;  // every parameter the sweep gives, valid or not
  const json no_model = json::object();
  const json* model = &no_model;
  if (!root.contains("model"))
    rd.add("", "missing key 'model'");
  else if (rd.attempt([&] { rd.object(root["model"], "model"); }))
    model = &root["model"], model_ok = true;
  model_ok &= rd.known_keys(*model, "model", param_names(), param_aliases());
  for (const auto& [key, value] : model->items()) {
    const std::string path = child("model", key);
    const ParamForm* form = find_param_form(key);
    if (!form) continue;  // reported by known_keys
    given.push_back(form->param);
    model_ok &= rd.attempt([&] {
      for (const Fixed& f : fixed)
        if (f.param == form->param)
          rd.fail(path, "'" + key + "' and '" + f.key + "' are the same parameter; give only one");
      const double v = rd.number(value, path);
      const double si = rd.param(path, *form, v);
      fixed.push_back({key, form->param, form->conversion, v, form->conversion == Conversion::affine ? si : std::nan("")});
    });
  }
  auto fixed_of = [&](Param which) -> const Fixed* {
    for (const Fixed& f : fixed)
      if (f.param == which) return &f;
    return nullptr;
  };

  // axes: parameter, no overlap with model or each other
  bool axes_ok = true;
  std::vector<PendingAxis> pending;
  if (root.contains("axes") && (axes_ok = rd.attempt([&] { rd.array(root["axes"], "axes"); }))) {
    const json& axes = root["axes"];
    for (std::size_t i = 0; i < axes.size(); ++i) {
      const std::string path = item("axes", i);
      if (const json& a = axes[i]; a.is_object() && a.contains("param") && a["param"].is_string())
        if (const ParamForm* f = find_param_form(a["param"].get<std::string>())) given.push_back(f->param);
      axes_ok &= rd.attempt([&] {
        PendingAxis pa = read_axis(rd, axes[i], path);
        const std::string ppath = child(path, "param");
        if (const Fixed* f = fixed_of(pa.axis.param))
          rd.fail(ppath, "'" + pa.axis.name + "' is both swept and fixed (model." + f->key + "); remove one");
        for (std::size_t j = 0; j < pending.size(); ++j)
          if (pending[j].axis.param == pa.axis.param)
            rd.fail(ppath, "'" + pa.axis.name + "' is already swept by " + pending[j].path + " ('" +
                               pending[j].axis.name + "'); sweep each parameter once");
        pending.push_back(std::move(pa));
      });
    }
  }
  auto swept = [&](Param which) {
    return std::any_of(pending.begin(), pending.end(), [&](const PendingAxis& pa) { return pa.axis.param == which; });
  };

  // every parameter but the optional ones is required, in one of its forms
  if (model != &no_model)
    for (const ParamInfo& info : kParams) {
      if (info.optional || std::find(given.begin(), given.end(), info.param) != given.end()) continue;
      std::string what = "missing parameter '" + std::string(info.name) + "'";
      std::string others;
      for (const ParamForm& f : kParamForms)
        if (f.param == info.param) others += (others.empty() ? "" : " or ") + std::string(f.name);
      if (!others.empty()) what += " (or " + others + ")";
      rd.add("model", what + ": fix it in model or sweep it in axes");
      model_ok = false;
    }

  // grid size (of the axes read) before any expansion, then every coordinate
  std::vector<std::uint64_t> counts;
  for (const PendingAxis& pa : pending) counts.push_back(pa.count);
  std::uint64_t cells = 0;
  if (const auto too_large = grid_too_large(counts, cells)) {
    rd.add("axes", *too_large), axes_ok = false;
  } else {
    for (PendingAxis& pa : pending) axes_ok &= rd.attempt([&] { expand_axis(rd, pa); });
  }
  const bool options_ok = read_options(rd, root, s.options, norm);
  read_fixed_point_options(rd, root, s.fixed_points, norm);
  if (root.contains("output")) rd.attempt([&] { s.output = rd.string(root["output"], "output"); });
  if (!options_ok) rd.report();  // the cross rules need valid options
  if (!model_ok || !axes_ok) {    // and the grid checks a valid grid
    check_option_pairs(rd, s.options);
    rd.report();
  }

  for (const Fixed& f : fixed)
    if (const std::string w = detail::angle_warning(f.key, {f.value}); !w.empty())
      s.warnings.push_back(source + ": " + child("model", f.key) + ": " + w);
  for (const PendingAxis& pa : pending)
    if (const std::string w = detail::angle_warning(pa.axis.name, pa.axis.values); !w.empty())
      s.warnings.push_back(source + ": " + pa.path + ": " + w);

  if (!root.contains("output")) s.output = "results/" + s.name + ".h5";

  // base: fixed values, c/tau defaults, axis first values (SI)
  json norm_model = json::object();
  for (const Fixed& f : fixed) {
    if (f.conversion == Conversion::affine)
      param_ref(s.base, f.param) = f.si;
    else
      s.cell_dependent.push_back({f.param, f.conversion, f.value});
    norm_model[f.key] = (*model)[f.key];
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

  // the step against the grid's time scales: a stance timeout in steps representable for
  // every cell, and steps small against the shortest stance
  rd.attempt([&] {
    try {
      validate_timeout(s.options.integrator, max_half_period(s.base, s.axes));
    } catch (const OptionError& e) {
      rd.fail(child(std::string(e.block), e.key), e.what());
    }
  });
  if (const std::string bad = detail::step_size_error(s); !bad.empty()) rd.add("integrator.dt", bad);
  check_option_pairs(rd, s.options);  // after the step's own checks: a bad dt explains a bad event_tol
  rd.report();
  if (const std::string w = detail::step_size_warning(s); !w.empty()) s.warnings.push_back(source + ": integrator.dt: " + w);
  for (const std::string& w : detail::start_warnings(s)) s.warnings.push_back(source + ": " + (s.axes.empty() ? "model" : "axes") + ": " + w);
  if (const std::string n = detail::speed_energy_note(s); !n.empty()) s.notes.push_back(n);

  norm["model"] = std::move(norm_model);
  norm["axes"] = root.contains("axes") ? root["axes"] : json::array();
  norm["output"] = s.output;
  s.normalized_json = norm.dump();
  return s;
}

std::string describe_difference(const std::string& file_json, const std::string& sweep_json) {
  auto parse = [](const std::string& text, const char* which) {
    // errors: "the file's sweep JSON: (root): invalid JSON at byte ..."
    json j = parse_text(text, Reader{std::string("the ") + which + "'s sweep JSON", {}, 0});
    if (j.is_object()) j.erase("output"), j.erase("description");
    return j;
  };
  return first_difference(parse(file_json, "file"), parse(sweep_json, "sweep"), "");
}

}  // namespace slipsweep
