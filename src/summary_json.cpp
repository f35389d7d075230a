/// @file summary_json.cpp
/// The `summary` attribute of a canonical result file as JSON text (JSON stays out of h5_*.cpp).

#include <nlohmann/json.hpp>

#include "slipsweep/output.hpp"

namespace slipsweep {

std::string summary_json(const ResultSummary& s) {
  // The layout of the text (", " and ": " separators, outcomes in flag order) is part of the
  // file format, so it is spelled out; nlohmann quotes the names.
  const auto key = [](std::string_view name) { return nlohmann::json(std::string(name)).dump() + ": "; };
  std::string out = "{" + key("cells") + std::to_string(s.cells) + ", " + key("outcome_counts") + "{";
  for (std::size_t k = 0; k < s.outcome_counts.size(); ++k)
    out += (k ? ", " : "") + key(kOutcomeNames[k]) + std::to_string(s.outcome_counts[k]);
  return out + "}, " + key("rk4_steps") + std::to_string(s.rk4_steps) + "}";
}

}  // namespace slipsweep
