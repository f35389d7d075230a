#pragma once
/// @file sweep_checks.hpp
/// Checks of a sweep that look at its whole grid rather than one value (no JSON here): the
/// grid size limit, the RK4 step against the stance's time scale, starts that fall at once,
/// the energy of a sweep given by its start speed, and angles that look like another quantity.
/// sweep_json.cpp runs them while it validates a sweep file.

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "slipsweep/sweep.hpp"

namespace slipsweep::detail {

/// Largest grid [cells].
inline constexpr std::uint64_t kMaxCells = std::uint64_t{1} << 40;

/// The product of the axis lengths in `cells`, or a message when it overflows 64 bits or
/// exceeds kMaxCells.
std::optional<std::string> grid_too_large(const std::vector<std::uint64_t>& counts, std::uint64_t& cells);

/// A note for touchdown angles in degrees that look like another quantity (radians, or an
/// angle of attack), or "".
std::string angle_warning(std::string_view name, const std::vector<double>& values);

/// The stance time scale that bounds the step: the spring half-period T = pi sqrt(m/k) [s]
/// of the grid's lightest, stiffest cell (smallest m, largest k).
struct ShortestStance {
  double m = 0;            ///< [kg]
  double k = 0;            ///< [N/m]
  double half_period = 0;  ///< pi sqrt(m/k) [s]
};
/// nullopt when m or k depends on the cell in a way not bounded by the axes alone.
std::optional<ShortestStance> shortest_stance(const Sweep& s);

/// The step may be at most T/kMinStepsPerStance (refused beyond) and should be at most
/// T/kCoarseStepsPerStance (a warning beyond).
inline constexpr double kMinStepsPerStance = 20.0;
inline constexpr double kCoarseStepsPerStance = 100.0;

/// "dt = ...: ..." when integrator.dt is not small against the shortest stance, else "".
std::string step_size_error(const Sweep& s);
/// "warning: dt = ... is coarse ..." when dt exceeds T/kCoarseStepsPerStance, else "".
std::string step_size_warning(const Sweep& s);

/// Warnings with the count of cells whose start is likely a mistake: gamma_td < 0 (alpha0 >
/// 90 deg, the leg touches down behind the hip), and a start apex at or below the touchdown
/// height l0 cos(gamma_td) (the run falls in the first stride).
std::vector<std::string> start_warnings(const Sweep& s);

/// For a sweep that gives `speed` (the forward speed at the start apex) and sweeps m, g or
/// apex_height: the energy m g y0 + m v^2/2 then differs between cells; the note says so with
/// its range. "" otherwise.
std::string speed_energy_note(const Sweep& s);

}  // namespace slipsweep::detail
