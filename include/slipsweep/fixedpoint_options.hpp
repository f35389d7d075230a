#pragma once
/// @file fixedpoint_options.hpp
/// Options of the fixed-point search (`slipsweep fixedpoints`, `returnmap`): the "fixed_points"
/// block of a sweep file, as plain data with one table row per option (read generically by
/// sweep_json.cpp) and validation. The search itself is in fixedpoints.hpp.

#include <array>
#include <cstdint>
#include <string_view>

namespace slipsweep {

/// Options of the fixed-point search; the defaults need no tuning (fixedpoints.hpp says what
/// the default 1-D sampling resolves and what it can miss).
struct FixedPointOptions {
  std::uint32_t samples = 100;        ///< uniform samples of P_E: spacing 1/samples of the search interval, >= 2
  std::uint32_t lower_samples = 50;   ///< extra samples over the lowest lower_fraction of the interval
  double lower_fraction = 0.05;       ///< part of the interval above l0 cos(gamma_td) sampled densely, in (0, 1)
  double end_fraction = 0.001;        ///< one sample this far (relative) inside each end, in (0, 0.5)
  std::uint32_t max_fixed_points = 4; ///< fixed points kept per cell (the lowest), 1..16
  double root_tol = 1e-11;            ///< root bracket width / last Newton step [m; m/s for vx], in (0, 1e-3)
  std::uint32_t newton_seeds = 3;     ///< seed grid per (y, vx) dimension for 2-D cells, 0..16
  std::uint32_t newton_iterations = 40; ///< Newton iterations per seed, 1..1000
};

/// Most fixed points a file can keep per cell (FixedPointOptions::max_fixed_points <= this).
inline constexpr std::uint32_t kMaxFixedPointsLimit = 16;

/// One row of the option table: the JSON key and the member (a count or a number).
struct FixedPointOptionInfo {
  std::string_view name;
  std::uint32_t FixedPointOptions::*count = nullptr;  ///< set for integer options
  double FixedPointOptions::*number = nullptr;        ///< set for real options
};

inline constexpr std::array<FixedPointOptionInfo, 8> kFixedPointOptions{{
    {"samples", &FixedPointOptions::samples, nullptr},
    {"lower_samples", &FixedPointOptions::lower_samples, nullptr},
    {"lower_fraction", nullptr, &FixedPointOptions::lower_fraction},
    {"end_fraction", nullptr, &FixedPointOptions::end_fraction},
    {"max_fixed_points", &FixedPointOptions::max_fixed_points, nullptr},
    {"root_tol", nullptr, &FixedPointOptions::root_tol},
    {"newton_seeds", &FixedPointOptions::newton_seeds, nullptr},
    {"newton_iterations", &FixedPointOptions::newton_iterations, nullptr},
}};

/// Throws InputError naming the first bad option ("samples = 1: must be >= 2").
void validate(const FixedPointOptions& f);

}  // namespace slipsweep
