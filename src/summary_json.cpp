/// @file summary_json.cpp
/// The `summary` attribute of a canonical result file as JSON text (JSON stays out of h5_*.cpp).

#include <nlohmann/json.hpp>

#include "slipsweep/output.hpp"

namespace slipsweep {

std::string summary_json(const ResultSummary& s) {
  // The layout of the text (", " and ": " separators, outcomes in flag order) is part of the
  // file format, so it is spelled out; nlohmann quotes the names.
  std::string out = "{";
  const auto add = [&](std::string_view name, const std::string& value) {
    out += nlohmann::json(std::string(name)).dump();
    out += ": ";
    out += value;
  };
  add("cells", std::to_string(s.cells));
  out += ", ";
  std::string counts = "{";
  for (std::size_t k = 0; k < s.outcome_counts.size(); ++k) {
    if (k) counts += ", ";
    counts += nlohmann::json(std::string(kOutcomeNames[k])).dump();
    counts += ": ";
    counts += std::to_string(s.outcome_counts[k]);
  }
  counts += "}";
  add("outcome_counts", counts);
  out += ", ";
  add("rk4_steps", std::to_string(s.rk4_steps));
  out += "}";
  return out;
}

}  // namespace slipsweep
