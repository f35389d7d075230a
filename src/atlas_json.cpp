/// @file atlas_json.cpp
/// JSON texts of the stability atlas: its summary and its options (atlas.hpp).
#include <nlohmann/json.hpp>

#include "slipsweep/atlas.hpp"

namespace slipsweep {

std::string atlas_summary_json(const AtlasSummary& s) {
  nlohmann::ordered_json j;
  j["cells"] = s.cells;
  j["with_stable_fixed_point"] = s.stable;
  j["only_unstable_fixed_points"] = s.only_unstable;
  j["without_fixed_point"] = s.none;
  j["map_1d_cells"] = s.map_1d;
  j["map_2d_cells"] = s.map_2d;
  j["rk4_steps"] = s.rk4_steps;
  return j.dump();
}

std::string fixed_point_options_json(const FixedPointOptions& f) {
  nlohmann::ordered_json j;
  for (const OptionInfo<FixedPointOptions>& o : kFixedPointOptions) {
    if (o.count) j[std::string(o.key)] = f.*o.count;  // counts as JSON integers
    else j[std::string(o.key)] = f.*o.real;
  }
  return j.dump();
}

}  // namespace slipsweep
