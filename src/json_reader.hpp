#pragma once
/// @file json_reader.hpp
/// Reading JSON input (internal to the library; sweep_json.cpp reads sweeps with it): value
/// text for one-line messages that never holds a whole large value, key suggestions, the
/// Reader whose errors name the source and JSON path and are all recorded, and the parser
/// that refuses duplicate keys and deep nesting.

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "slipsweep/sweep.hpp"

namespace slipsweep::detail {

using json = nlohmann::json;

/// Shortest round-trip text of a double ("0.1", "-3", "95", "inf").
std::string fmt(double v);
/// A string as JSON text, its first `limit` bytes only.
std::string quoted(const std::string& s, std::size_t limit);
/// 'key' for a message: its first 40 bytes, control characters escaped.
std::string single_quoted(const std::string& key);
/// A JSON value for a one-line message, at most 60 characters.
std::string show(const json& j);
/// "string \"abc\"", "array [1,2]": what was found instead.
std::string found(const json& j);
/// "path.key" (or "key" at the root) and "path[i]".
std::string child(const std::string& path, std::string_view key);
std::string item(const std::string& path, std::size_t i);

/// A word a user may write for a valid name (the name itself, or a synonym), for suggestions
/// only (the accepted input forms are kParamForms).
struct Alias {
  std::string_view word;
  std::string_view name;
};
/// Every accepted parameter input name (the parameters and their forms).
std::vector<std::string_view> param_names();
/// Parameter synonyms (symbols of docs/model.md and plain words), so 'stifness' suggests 'k'.
std::vector<Alias> param_aliases();
/// The valid name `key` was probably meant as, or nullopt when none is near.
std::optional<std::string_view> suggestion(std::string_view key, const std::vector<std::string_view>& names,
                                           const std::vector<Alias>& aliases);
/// "unknown key 'x'; did you mean 'y'?", or with no near name the valid ones of `block`.
std::string unknown(std::string_view what, const std::string& key, const std::string& block,
                    const std::vector<std::string_view>& names, const std::vector<Alias>& aliases = {});

/// Thrown after an error was recorded, to abandon the rest of a part of the input.
struct Reported {};

/// Typed access to JSON values with errors "<source>: <path>: <what>"; `attempt` records
/// the errors of a part of the input and goes on, `report` throws all of them.
struct Reader {
  std::string source;
  std::vector<std::string> errors;  ///< the first kMaxReportedErrors error lines
  std::size_t error_count = 0;

  std::string line(const std::string& path, const std::string& what) const {
    return source + ": " + (path.empty() ? "(root)" : path) + ": " + what;
  }
  [[noreturn]] void fail(const std::string& path, const std::string& what) const { throw InputError(line(path, what)); }

  /// Record an error line and go on.
  void add(std::string error_line) {
    ++error_count;
    if (errors.size() < kMaxReportedErrors) errors.push_back(std::move(error_line));
  }
  void add(const std::string& path, const std::string& what) { add(line(path, what)); }
  /// Run `f`; an InputError it throws is recorded. Returns whether f succeeded.
  template <class F>
  bool attempt(F&& f) {
    try {
      f();
      return true;
    } catch (const InputError& e) {
      add(e.what());
      return false;
    } catch (const Reported&) {
      return false;
    }
  }
  /// Throw every recorded error as one InputError, a line each (nothing when there is none).
  void report() const;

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

  /// Records every key of `obj` not in `names` (with a suggestion or the valid keys);
  /// returns whether all were known.
  bool known_keys(const json& obj, const std::string& path, const std::vector<std::string_view>& names,
                  const std::vector<Alias>& aliases = {});

  /// A parameter value as written in `form`, checked by the form's and the parameter's
  /// rules; returns SI.
  double param(const std::string& path, const ParamForm& form, double v) const {
    if (const std::string bad = form_violation(form, v); !bad.empty()) fail(path, bad);
    return form_to_si(form, v);
  }
};

/// Parse JSON text, rejecting duplicate keys (nlohmann would keep the last silently) and
/// nesting deeper than kMaxJsonDepth (refused as it is met, before any deep value exists).
json parse_text(const std::string& text, const Reader& rd);

}  // namespace slipsweep::detail
