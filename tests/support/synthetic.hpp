#pragma once
// Records that are a known function of the flat cell index f (no physics needed), for the
// file-protocol tests (test_h5_output.cpp, test_shard.cpp), and writing them unit by unit.
// The basin values are also those of tests/xarray_open.py:
//   reason = f % 9, outcome = class of that reason, period = f % 5, strides = 1000 + 3 f,
//   apex_height = 0.5 + 0.001 f, apex_speed = -2 + 0.25 f, steps = 2^40 + 7 f;
// every further field i of fields.hpp (from the gait fields on): extra_at<T>(i, f).
// The atlas values: synthetic_fixed_points().

#include <cmath>
#include <complex>
#include <cstdint>
#include <fstream>
#include <iterator>
#include <limits>
#include <string>
#include <type_traits>
#include <vector>

#include "slipsweep/atlas.hpp"
#include "slipsweep/fields.hpp"
#include "slipsweep/output.hpp"

namespace slipsweep::test {

inline constexpr std::uint8_t kOutcomeOfReason[9] = {0, 1, 1, 1, 2, 2, 2, 3, 0};
inline std::uint8_t reason_at(std::size_t f) { return static_cast<std::uint8_t>(f % 9); }
inline std::uint8_t outcome_at(std::size_t f) { return kOutcomeOfReason[f % 9]; }
inline std::uint8_t period_at(std::size_t f) { return static_cast<std::uint8_t>(f % 5); }
inline std::uint32_t strides_at(std::size_t f) { return static_cast<std::uint32_t>(1000 + 3 * f); }
inline double height_at(std::size_t f) { return 0.5 + 0.001 * double(f); }
inline double speed_at(std::size_t f) { return -2.0 + 0.25 * double(f); }
inline std::uint64_t steps_at(std::size_t f) { return (std::uint64_t{1} << 40) + 7 * f; }  // > 2^32

/// Fields 0 .. kNamedFields - 1 of fields.hpp have the formulas above; each later field i of
/// stored type T holds extra_at<T>(i, f), so that a field added to the table gets a value of its
/// own without an edit here: i + 0.001 f (float64), 1000 i + f (integers).
inline constexpr std::size_t kNamedFields = 7;
template <class T>
T extra_at(std::size_t field, std::size_t f) {
  if constexpr (std::is_floating_point_v<T>) return static_cast<T>(double(field) + 0.001 * double(f));
  else return static_cast<T>(1000 * field + f);
}

/// The synthetic basin result of cell `f`.
inline RunResult synthetic(std::size_t f) {
  RunResult r;
  std::size_t field = 0;
  for_each_field([&](const FieldInfo&, auto access) {
    using Stored = typename decltype(access)::Stored;
    if (field >= kNamedFields) access.set(r, extra_at<Stored>(field, f));
    ++field;
  });
  r.reason = static_cast<Reason>(reason_at(f));
  r.outcome = static_cast<Outcome>(outcome_at(f));
  r.period = period_at(f);
  r.strides = strides_at(f);
  r.apex_height = height_at(f);
  r.apex_speed = speed_at(f);
  r.steps = steps_at(f);
  return r;
}

/// Write the synthetic results of the cells of unit `unit` to a basin file.
inline void write_unit(ResultFile& file, std::size_t unit) {
  const WorkUnit u = file.layout().units.at(unit);
  std::vector<RunResult> rs;
  for (std::size_t f = u.begin; f < u.end; ++f) rs.push_back(synthetic(f));
  file.write_unit(unit, rs);
}

/// The synthetic value of gait row g (0 = the first row of SLIPSWEEP_ATLAS_GAIT_FIELDS) of
/// fixed point i of cell f: 10 (g + 1) + 0.001 f + 0.1 i.
inline double synthetic_gait(std::size_t g, std::size_t f, std::size_t i) {
  return 10.0 * double(g + 1) + 0.001 * double(f) + 0.1 * double(i);
}

/// The synthetic fixed points of cell `f`: found = f % 5 distinct fixed points (more than
/// max_fixed_points = 3 for f % 5 = 4), map 2-D for odd f; fixed point i at apex height
/// 0.9 + 0.001 f + 0.1 i, speed 5 - 0.01 f, multipliers (0.5 - 0.2 i) +- 0.1 i j (the second NaN
/// on the 1-D map), spectral radius their modulus, stable when it is < 1, gait synthetic_gait();
/// steps 2^40 + 11 f; undecided for f % 4 = 2.
inline FixedPointResult synthetic_fixed_points(std::size_t f) {
  FixedPointResult r;
  r.two_dimensional = f % 2 == 1;
  r.found = static_cast<std::uint32_t>(f % 5);
  r.steps = (std::uint64_t{1} << 40) + 11 * f;
  r.undecided = f % 4 == 2;
  for (std::uint32_t i = 0; i < r.found && i < 3; ++i) {
    FixedPoint p;
    p.apex_height = 0.9 + 0.001 * double(f) + 0.1 * i;
    p.apex_speed = 5.0 - 0.01 * double(f);
    const double re = 0.5 - 0.2 * i - 0.3 * double(f % 3);
    p.multiplier[0] = {re, 0.1 * i};
    p.multiplier[1] = r.two_dimensional ? std::complex<double>(re, -0.1 * i)
                                        : std::complex<double>(std::numeric_limits<double>::quiet_NaN(), 0.0);
    p.spectral_radius = std::abs(p.multiplier[0]);
    p.stable = p.spectral_radius < 1;
    std::size_t g = 0;
#define SLIPSWEEP_SYNTHETIC_GAIT(name, member, ...) p.gait.member = synthetic_gait(g++, f, i);
    SLIPSWEEP_ATLAS_GAIT_FIELDS(SLIPSWEEP_SYNTHETIC_GAIT)
#undef SLIPSWEEP_SYNTHETIC_GAIT
    r.points.push_back(p);
  }
  return r;
}

/// Write the synthetic fixed points of the cells of unit `unit` to an atlas file keeping `kept`.
inline void write_atlas_unit(ResultFile& file, std::size_t unit, std::size_t kept) {
  const WorkUnit u = file.layout().units.at(unit);
  std::vector<FixedPointResult> rs;
  for (std::size_t f = u.begin; f < u.end; ++f) rs.push_back(synthetic_fixed_points(f));
  file.write_columns(unit, atlas_columns(rs, kept));
}

/// The bytes of a file.
inline std::string file_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

}  // namespace slipsweep::test
