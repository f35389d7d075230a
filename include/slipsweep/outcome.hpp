#pragma once
/// @file outcome.hpp
/// What one run ended as: the classes and reasons of MODEL.md / issue #2.

#include <array>
#include <cstdint>
#include <string_view>

namespace slipsweep {

/// Outcome class of a run (HDF5 `outcome`, uint8).
enum class Outcome : std::uint8_t { periodic = 0, fall = 1, diverging = 2, invalid = 3 };

/// Why the run ended (HDF5 `reason`, uint8).
enum class Reason : std::uint8_t {
  periodic = 0,        ///< periodic: apex n matches n-p and n-p matches n-2p
  flight_ground = 1,   ///< fall: apex at or below l0 cos(gamma_td), reaches y = 0 in flight
  stance_ground = 2,   ///< fall: y <= 0 during stance
  backward = 3,        ///< fall: forward speed <= 0 at an apex
  budget = 4,          ///< diverging: max_strides apexes without a period
  unbounded = 5,       ///< diverging: non-finite state or apex above max_apex_height
  stance_timeout = 6,  ///< diverging: stance longer than the timeout
  no_start = 7,        ///< invalid: energy below m g y0
};

inline constexpr std::array<std::string_view, 4> kOutcomeNames{"periodic", "fall", "diverging",
                                                               "invalid"};
inline constexpr std::array<std::string_view, 8> kReasonNames{
    "periodic", "flight_ground", "stance_ground", "backward",
    "budget",   "unbounded",     "stance_timeout", "no_start"};

/// The class a reason belongs to.
constexpr Outcome outcome_of(Reason r) {
  switch (r) {
    case Reason::periodic: return Outcome::periodic;
    case Reason::flight_ground:
    case Reason::stance_ground:
    case Reason::backward: return Outcome::fall;
    case Reason::no_start: return Outcome::invalid;
    default: return Outcome::diverging;
  }
}

}  // namespace slipsweep
