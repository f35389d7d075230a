/// @file summary_json.cpp
/// The `summary` attribute of a canonical result file as JSON text (JSON stays out of h5_*.cpp).

#include <nlohmann/json.hpp>

#include "slipsweep/output.hpp"

namespace slipsweep {

std::string summary_json(const ResultSummary& s) {
  // Ordered keys, outcomes in flag order, compact separators: the text is part of the file's
  // bytes, so it must not depend on anything but the counts.
  nlohmann::ordered_json counts = nlohmann::ordered_json::object();
  for (std::size_t k = 0; k < s.outcome_counts.size(); ++k) counts[std::string(kOutcomeNames[k])] = s.outcome_counts[k];
  nlohmann::ordered_json j = nlohmann::ordered_json::object();
  j["cells"] = s.cells;
  j["outcome_counts"] = std::move(counts);
  j["rk4_steps"] = s.rk4_steps;
  return j.dump();
}

}  // namespace slipsweep
