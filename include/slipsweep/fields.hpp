#pragma once
/// @file fields.hpp
/// The single table of output fields. The HDF5 writer, the README and analysis/
/// follow this list: add a field here and nowhere else.

#include <array>
#include <cstdint>
#include <string_view>

#include "slipsweep/outcome.hpp"

namespace slipsweep {

enum class FieldType : std::uint8_t { u8, u32, u64, f64 };

struct FieldInfo {
  std::string_view name;           ///< dataset name
  FieldType type;                  ///< stored type
  std::string_view units;          ///< UDUNITS string ("1" for dimensionless)
  std::string_view long_name;      ///< meaning
  std::string_view flag_meanings;  ///< CF flag_meanings (flags 0..n-1), empty if not a flag field
};

inline constexpr std::array<FieldInfo, 7> kFields{{
    {"outcome", FieldType::u8, "1", "outcome class of the run",
     "periodic fall diverging invalid"},
    {"reason", FieldType::u8, "1", "why the run ended",
     "periodic flight_ground stance_ground backward budget unbounded stance_timeout no_start"},
    {"period", FieldType::u8, "1", "period of the periodic orbit in strides (0 if not periodic)", ""},
    {"strides", FieldType::u32, "1", "number of the stride in which the run ended", ""},
    {"apex_height", FieldType::f64, "m", "apex height of the periodic orbit, or of the last apex reached", ""},
    {"apex_speed", FieldType::f64, "m s-1", "forward speed at that apex", ""},
    {"steps", FieldType::u64, "1", "RK4 steps taken, event bisection included", ""},
}};

/// Value of field `i` of kFields for one result, as double (for generic code and tests).
inline double field_value(const RunResult& r, std::size_t i) {
  switch (i) {
    case 0: return static_cast<double>(r.outcome);
    case 1: return static_cast<double>(r.reason);
    case 2: return r.period;
    case 3: return r.strides;
    case 4: return r.apex_height;
    case 5: return r.apex_speed;
    default: return static_cast<double>(r.steps);
  }
}

}  // namespace slipsweep
