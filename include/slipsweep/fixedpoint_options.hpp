#pragma once
/// @file fixedpoint_options.hpp
/// Options of the fixed-point search (`slipsweep fixedpoints`, `returnmap`, `boundaries`): the
/// "fixed_points" block of a sweep file, declared once like the integrator and classify
/// options of model.hpp (struct member, JSON key, default, Rule, doc), read generically by
/// sweep_json.cpp and stored as the atlas's fixed_point_options attribute in table order. The
/// search itself is in fixedpoints.hpp; its fixed numerical constants, with where each number
/// comes from, are in src/fixedpoint_search.hpp.

#include <array>
#include <cstdint>
#include <span>
#include <string_view>

#include "slipsweep/model.hpp"

namespace slipsweep {

/// Most fixed points a file can keep per cell (FixedPointOptions::max_fixed_points <= this).
inline constexpr std::uint32_t kMaxFixedPointsLimit = 16;

/// X(type, name, default, rule, doc): the fixed-point search. The defaults need no tuning
/// (fixedpoints.hpp says what the default 1-D sampling resolves and what it can miss).
#define SLIPSWEEP_FIXED_POINT_OPTIONS(X)                                                                      \
  X(std::uint32_t, samples, 100,                                                                            \
    (::slipsweep::Rule{::slipsweep::RuleKind::in_range, 2, 1000000, "must be in 2..1000000"}),              \
    "uniform samples of P_E: spacing 1/samples of the search interval")                                     \
  X(std::uint32_t, lower_samples, 50,                                                                       \
    (::slipsweep::Rule{::slipsweep::RuleKind::in_range, 0, 1000000, "must be in 0..1000000"}),              \
    "extra samples over the lowest lower_fraction of the interval")                                         \
  X(double, lower_fraction, 0.05, (::slipsweep::Rule{::slipsweep::RuleKind::between, 0, 1, "must be in (0, 1)"}), \
    "part of the interval above l0 cos(gamma_td) sampled densely")                                          \
  X(double, end_fraction, 0.001,                                                                            \
    (::slipsweep::Rule{::slipsweep::RuleKind::between, 0, 0.5, "must be in (0, 0.5)"}),                     \
    "one sample this far (relative) inside each end of the interval")                                       \
  X(std::uint32_t, max_fixed_points, 4,                                                                     \
    (::slipsweep::Rule{::slipsweep::RuleKind::in_range, 1, ::slipsweep::kMaxFixedPointsLimit,               \
                       "must be in 1..16"}),                                                                \
    "fixed points kept per cell (the lowest)")                                                              \
  X(double, root_tol, 1e-11, (::slipsweep::Rule{::slipsweep::RuleKind::between, 0, 1e-3, "must be in (0, 1e-3)"}), \
    "root bracket width / last Newton step [m; m/s for vx]")                                                \
  X(std::uint32_t, newton_seeds, 3,                                                                         \
    (::slipsweep::Rule{::slipsweep::RuleKind::in_range, 0, 16, "must be in 0..16"}),                        \
    "seed grid per (y, vx) dimension for 2-D cells")                                                        \
  X(std::uint32_t, newton_iterations, 40,                                                                   \
    (::slipsweep::Rule{::slipsweep::RuleKind::in_range, 1, 1000, "must be in 1..1000"}),                    \
    "Newton iterations per seed")

/// Options of the fixed-point search (see SLIPSWEEP_FIXED_POINT_OPTIONS).
struct FixedPointOptions {
#define SLIPSWEEP_FP_OPTION_MEMBER(type, name, def, rule, doc) type name = def;
  SLIPSWEEP_FIXED_POINT_OPTIONS(SLIPSWEEP_FP_OPTION_MEMBER)
#undef SLIPSWEEP_FP_OPTION_MEMBER
};

/// The fixed-point options' table (JSON key, member, rule, doc), in declaration order.
inline constexpr std::array kFixedPointOptions = [] {
  using Block = FixedPointOptions;
#define SLIPSWEEP_FP_OPTION_INFO(type, name, def, rule, doc) OptionInfo<Block>{#name, &Block::name, rule, doc},
  return std::array{SLIPSWEEP_FIXED_POINT_OPTIONS(SLIPSWEEP_FP_OPTION_INFO)};
#undef SLIPSWEEP_FP_OPTION_INFO
}();

/// The table and the JSON name of the block (as option_table / block_name in model.hpp).
constexpr std::span<const OptionInfo<FixedPointOptions>> option_table(const FixedPointOptions*) {
  return kFixedPointOptions;
}
constexpr std::string_view block_name(const FixedPointOptions*) { return "fixed_points"; }

/// Throws OptionError (block "fixed_points") naming the first option that breaks its rule
/// ("samples = 1: must be in 2..1000000").
void validate(const FixedPointOptions& f);

}  // namespace slipsweep
