#pragma once
/// @file outcome.hpp
/// What one run ended as: the outcome classes and the reasons (docs/model.md, "Outcomes").
/// Each is declared once, in an X-macro table; the enums, the name arrays (HDF5
/// flag_meanings) and outcome_of() are generated from it. Codes are the row order and are
/// stored in files: append new rows, never reorder.

#include <array>
#include <cstddef>
#include <cstdint>
#include <string_view>

namespace slipsweep {

/// X(name): outcome classes in code order (HDF5 `outcome`, uint8).
#define SLIPSWEEP_OUTCOMES(X) \
  X(periodic)                 \
  X(fall)                     \
  X(diverging)                \
  X(invalid)

/// X(name, outcome): reasons in code order (HDF5 `reason`, uint8), with their class.
///  periodic:       apex n matches n-p and n-p matches n-2p
///  flight_ground:  apex at or below the touchdown height l0 cos(gamma_td): reaches y = 0 in flight
///  stance_ground:  y <= 0 during stance
///  backward:       forward speed <= 0 at an apex
///  budget:         max_strides apexes without a period
///  unbounded:      non-finite state, or apex above max_apex_height
///  stance_timeout: stance longer than the timeout
///  no_start:       energy below m g y0
#define SLIPSWEEP_REASONS(X)      \
  X(periodic, periodic)           \
  X(flight_ground, fall)          \
  X(stance_ground, fall)          \
  X(backward, fall)               \
  X(budget, diverging)            \
  X(unbounded, diverging)         \
  X(stance_timeout, diverging)    \
  X(no_start, invalid)

#define SLIPSWEEP_ENUM_ROW(name, ...) name,
#define SLIPSWEEP_NAME_ROW(name, ...) #name,
#define SLIPSWEEP_COUNT_ROW(...) +1

/// Outcome class of a run.
enum class Outcome : std::uint8_t { SLIPSWEEP_OUTCOMES(SLIPSWEEP_ENUM_ROW) };
/// Why the run ended.
enum class Reason : std::uint8_t { SLIPSWEEP_REASONS(SLIPSWEEP_ENUM_ROW) };

inline constexpr std::size_t kOutcomeCount = 0 SLIPSWEEP_OUTCOMES(SLIPSWEEP_COUNT_ROW);
inline constexpr std::size_t kReasonCount = 0 SLIPSWEEP_REASONS(SLIPSWEEP_COUNT_ROW);

/// Names by code (the words of the HDF5 flag_meanings).
inline constexpr std::array<std::string_view, kOutcomeCount> kOutcomeNames{SLIPSWEEP_OUTCOMES(SLIPSWEEP_NAME_ROW)};
inline constexpr std::array<std::string_view, kReasonCount> kReasonNames{SLIPSWEEP_REASONS(SLIPSWEEP_NAME_ROW)};

/// The class of each reason, by reason code.
#define SLIPSWEEP_CLASS_ROW(name, outcome) Outcome::outcome,
inline constexpr std::array<Outcome, kReasonCount> kReasonOutcomes{SLIPSWEEP_REASONS(SLIPSWEEP_CLASS_ROW)};
#undef SLIPSWEEP_CLASS_ROW

#undef SLIPSWEEP_ENUM_ROW
#undef SLIPSWEEP_NAME_ROW
#undef SLIPSWEEP_COUNT_ROW

/// The class a reason belongs to.
constexpr Outcome outcome_of(Reason r) { return kReasonOutcomes[static_cast<std::size_t>(r)]; }

/// Name of an outcome / a reason.
constexpr std::string_view name_of(Outcome o) { return kOutcomeNames[static_cast<std::size_t>(o)]; }
constexpr std::string_view name_of(Reason r) { return kReasonNames[static_cast<std::size_t>(r)]; }

// The codes are stored in files.
static_assert(static_cast<int>(Reason::periodic) == 0 && static_cast<int>(Reason::flight_ground) == 1 &&
              static_cast<int>(Reason::stance_ground) == 2 && static_cast<int>(Reason::backward) == 3 &&
              static_cast<int>(Reason::budget) == 4 && static_cast<int>(Reason::unbounded) == 5 &&
              static_cast<int>(Reason::stance_timeout) == 6 && static_cast<int>(Reason::no_start) == 7);
static_assert(static_cast<int>(Outcome::periodic) == 0 && static_cast<int>(Outcome::fall) == 1 &&
              static_cast<int>(Outcome::diverging) == 2 && static_cast<int>(Outcome::invalid) == 3);

}  // namespace slipsweep
