#pragma once
// Sweep documents as text for the JSON tests, and the message a parse of one gives.

#include <string>

#include "slipsweep/sweep.hpp"

namespace slipsweep::test {

/// A sweep document: {"model": <model_json>, <rest>}.
inline std::string doc(const std::string& model_json, const std::string& rest = "") {
  return "{\"model\": " + model_json + (rest.empty() ? "" : ", " + rest) + "}";
}

/// The InputError message of parsing `text` as "t.json", or "(no error)".
inline std::string error_of(const std::string& text) {
  try {
    parse_sweep(text, "t.json");
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no error)";
}

}  // namespace slipsweep::test
