#pragma once
// Sweeps built in code for tests (no JSON): the passive plane and a damped, torque-driven cube.

#include <numbers>

#include "slipsweep/sweep.hpp"

namespace slipsweep::test {

inline Axis linspace_axis(const std::string& name, Param param, double a, double b, std::size_t n,
                          double to_si = 1.0, const std::string& units = "") {
  Axis axis{name, param, to_si, units, {}};
  for (std::size_t i = 0; i < n; ++i) axis.values.push_back(n == 1 ? a : a + (b - a) * double(i) / double(n - 1));
  return axis;
}

/// k 5-50 kN/m x gamma_td 10-40 deg at E = 1860 J, y0 = 1 m (the Seyfarth plane).
inline Sweep passive_plane(std::size_t nk, std::size_t ng) {
  Sweep s;
  s.name = "passive_plane";
  s.axes = {linspace_axis("k", Param::k, 5000, 50000, nk, 1.0, "N m-1"),
            linspace_axis("gamma_td_deg", Param::gamma_td, 10, 40, ng, std::numbers::pi / 180, "degree")};
  return s;
}

/// c 0-120 N s/m x tau -40..60 N m x gamma_td 15-30 deg at k = 20 kN/m.
inline Sweep damped_torque_cube(std::size_t nc, std::size_t nt, std::size_t ng) {
  Sweep s;
  s.name = "damped_torque";
  s.axes = {linspace_axis("c", Param::c, 0, 120, nc, 1.0, "N s m-1"),
            linspace_axis("tau", Param::tau, -40, 60, nt, 1.0, "N m"),
            linspace_axis("gamma_td_deg", Param::gamma_td, 15, 30, ng, std::numbers::pi / 180, "degree")};
  return s;
}

}  // namespace slipsweep::test
