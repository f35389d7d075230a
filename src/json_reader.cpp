/// @file json_reader.cpp
/// Reading JSON input: bounded value text, key suggestions, the Reader's error list and the
/// parser with its duplicate-key and depth checks (see json_reader.hpp).

#include "json_reader.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <iterator>
#include <set>

#include "slipsweep/sweep.hpp"
#include "sweep_checks.hpp"

namespace slipsweep::detail {

// ---- formatting ---------------------------------------------------------------------------

/// Shortest round-trip text of a double ("0.1", "-3", "95", "inf").
std::string fmt(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  std::string s = json(v).dump();
  if (s.size() > 2 && s.ends_with(".0")) s.resize(s.size() - 2);
  return s;
}

/// A string as JSON text, its first `limit` bytes only (invalid UTF-8 from the cut replaced).
std::string quoted(const std::string& s, std::size_t limit) {
  return json(s.size() > limit ? s.substr(0, limit) : s).dump(-1, ' ', false, json::error_handler_t::replace);
}

/// 'key' for a message: its first 40 bytes, control characters escaped.
std::string single_quoted(const std::string& key) {
  std::string q = quoted(key, 40);  // "..." with JSON escapes
  q.front() = q.back() = '\'';
  return q;
}

namespace {

/// Compact JSON text of `j`, stopping once `out` holds more than `limit` bytes (never the
/// whole of a large value).
void dump_bounded(const json& j, std::string& out, std::size_t limit) {
  if (out.size() > limit) return;
  if (j.is_array() || j.is_object()) {
    out += j.is_array() ? '[' : '{';
    bool first = true;
    for (auto it = j.begin(); it != j.end() && out.size() <= limit; ++it, first = false) {
      if (!first) out += ',';
      if (j.is_object()) out += quoted(it.key(), limit) + ":";
      dump_bounded(it.value(), out, limit);
    }
    out += j.is_array() ? ']' : '}';
  } else if (j.is_string()) {
    out += quoted(j.get_ref<const std::string&>(), limit);
  } else {
    out += j.dump();
  }
}

}  // namespace

/// A JSON value for a one-line message, truncated.
std::string show(const json& j) {
  std::string s;
  dump_bounded(j, s, 60);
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

namespace {

char lower(char c) { return static_cast<char>(std::tolower(static_cast<unsigned char>(c))); }

/// Case-insensitive Levenshtein distance.
std::size_t edit_distance(std::string_view a, std::string_view b) {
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

/// Whether the shorter of a, b (at least 3 characters) begins the longer, ignoring case.
bool prefix_of_either(std::string_view a, std::string_view b) {
  if (a.size() > b.size()) std::swap(a, b);
  if (a.size() < 3) return false;
  return std::equal(a.begin(), a.end(), b.begin(), [](char x, char y) { return lower(x) == lower(y); });
}

/// Parameter synonyms (symbols of docs/model.md and plain words), so 'stifness' suggests 'k'.
constexpr Alias kParamAliases[] = {
    {"mass", "m"},           {"body_mass", "m"},       {"length", "l0"},         {"leg_length", "l0"},
    {"rest_length", "l0"},   {"gravity", "g"},         {"stiffness", "k"},       {"spring", "k"},
    {"damping", "c"},        {"damper", "c"},          {"torque", "tau"},        {"hip_torque", "tau"},
    {"gamma", "gamma_td"},   {"angle", "gamma_td_deg"}, {"angle_deg", "gamma_td_deg"},
    {"alpha", "alpha0"},     {"angle_of_attack", "alpha0_deg"}, {"attack", "alpha0_deg"},
    {"E", "energy"},         {"v0", "speed"},          {"velocity", "speed"},         {"y0", "apex_height"},    {"height", "apex_height"}, {"apex", "apex_height"},
};

}  // namespace

/// The valid name `key` was probably meant as: the closest by edit distance (aliases count
/// for their name) when within a small distance (none for 1-2 characters, 1 up to 4, else
/// max(2, length/4)), else one that `key` begins or that begins `key`; nullopt when none is near.
std::optional<std::string_view> suggestion(std::string_view key, const std::vector<std::string_view>& names,
                                           const std::vector<Alias>& aliases) {
  std::vector<Alias> words;
  for (std::string_view n : names) words.push_back({n, n});
  for (const Alias& a : aliases)
    if (std::find(names.begin(), names.end(), a.name) != names.end()) words.push_back(a);
  const std::size_t allowed = key.size() <= 2 ? 0 : key.size() <= 4 ? 1 : std::max<std::size_t>(2, key.size() / 4);
  std::optional<std::string_view> best;
  std::size_t best_d = allowed + 1;
  for (const Alias& w : words)
    if (const std::size_t d = edit_distance(key, w.word); d < best_d) best_d = d, best = w.name;
  if (best) return best;
  std::size_t best_len = 0;
  for (const Alias& w : words)
    if (prefix_of_either(key, w.word) && w.word.size() > best_len) best_len = w.word.size(), best = w.name;
  return best;
}

/// "unknown key 'x'; did you mean 'y'?", or with no near name the valid ones of `block`.
std::string unknown(std::string_view what, const std::string& key, const std::string& block,
                    const std::vector<std::string_view>& names, const std::vector<Alias>& aliases) {
  const std::string msg = "unknown " + std::string(what) + " " + single_quoted(key);
  if (const auto near = suggestion(key, names, aliases)) return msg + "; did you mean '" + std::string(*near) + "'?";
  std::string list;
  for (std::string_view n : names) list += (list.empty() ? "" : ", ") + std::string(n);
  return msg + "; the " + std::string(what) + "s of " + block + " are " + list;
}

/// Every accepted parameter input name (the parameters and their forms).
std::vector<std::string_view> param_names() {
  std::vector<std::string_view> n;
  for (const ParamForm& f : param_forms()) n.push_back(f.name);
  return n;
}

std::vector<Alias> param_aliases() { return {std::begin(kParamAliases), std::end(kParamAliases)}; }


/// Records every key of `obj` not in `names` (with a suggestion or the valid keys);
/// returns whether all were known.
bool Reader::known_keys(const json& obj, const std::string& path, const std::vector<std::string_view>& names,
                      const std::vector<Alias>& aliases) {
  bool ok = true;
  for (const auto& [key, value] : obj.items())
    if (std::find(names.begin(), names.end(), key) == names.end())
      add(path, unknown("key", key, path.empty() ? "the sweep" : path, names, aliases)), ok = false;
  return ok;
}


/// Throw every recorded error as one InputError, a line each.
void Reader::report() const {
  if (error_count == 0) return;
  std::string msg;
  for (const std::string& e : errors) msg += (msg.empty() ? "" : "\n") + e;
  if (error_count > errors.size())
    msg += "\n" + source + ": " + std::to_string(error_count - errors.size()) + " more errors not shown";
  throw InputError(msg);
}


/// Parse JSON text, rejecting duplicate keys (nlohmann would keep the last silently) and
/// nesting deeper than kMaxJsonDepth (refused as it is met, before any deep value exists).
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
  auto open = [&](bool array) {
    if (stack.size() >= kMaxJsonDepth) {
      std::string at = path_of(stack.size());
      if (at.size() > 60) at = at.substr(0, 57) + "...";
      rd.fail("", "JSON nested deeper than " + std::to_string(kMaxJsonDepth) + " levels (at " + at +
                      "); a sweep needs 4");
    }
    stack.push_back(Frame{array, 0, {}, {}});
  };
  const json::parser_callback_t cb = [&](int, json::parse_event_t ev, json& parsed) {
    switch (ev) {
      case json::parse_event_t::object_start: open(false); break;
      case json::parse_event_t::array_start: open(true); break;
      case json::parse_event_t::key: {
        Frame& f = stack.back();
        f.key = parsed.get<std::string>();
        if (!f.keys.insert(f.key).second) rd.fail(path_of(stack.size() - 1), "duplicate key " + single_quoted(f.key));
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
    if (what.size() > 200) what = what.substr(0, 197) + "...";
    rd.fail("", "invalid JSON at byte " + std::to_string(e.byte) + ": " + what);
  } catch (const json::out_of_range& e) {
    // a number beyond the double range (1e999): the path is where the parser stopped
    std::string what = e.what();
    if (const auto p = what.find("] "); p != std::string::npos) what = what.substr(p + 2);
    if (what.size() > 200) what = what.substr(0, 197) + "...";
    rd.fail(path_of(stack.size()), what + ": must be a finite number");
  }
}

}  // namespace slipsweep::detail
