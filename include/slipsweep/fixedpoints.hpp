#pragma once
/// @file fixedpoints.hpp
/// Fixed points of the apex return map and their multipliers (docs/model.md, "The apex return
/// map and its fixed points"), one cell at a time.
///
///  - Conservative cells (c = 0 and tau = 0): the 1-D map P_E(y) at the cell's energy E. It is
///    sampled over the search interval l0 cos(gamma_td) < y < min(E/(m g), max_apex_height l0)
///    on a non-uniform grid (see FixedPointOptions), keeping only feasible samples; every sign
///    change of P_E(y) - y between two consecutive feasible samples is refined by a safeguarded
///    regula falsi (Illinois) to root_tol, and the multiplier P_E'(y*) is a central difference
///    at the refined root.
///  - Other cells: Newton on P(z) - z, z = (y, vx), with a forward-difference Jacobian, from the
///    start apex, the first apexes of the run from it and a newton_seeds x newton_seeds grid over
///    the (y, vx) box; roots are deduplicated and their multipliers are the eigenvalues of a
///    central-difference Jacobian DP (a complex pair is possible).
///
/// The 1-D search also evaluates P_E 1e-12 l0 inside the domain's ends, finds the ends of every
/// feasible window by bisection on feasibility (1e-9 l0), and refines the dips of |P_E(y) - y|
/// that may hide a pair of roots near a fold (FixedPointResult::undecided when it cannot decide).
/// It can miss a root in a feasible window no sample falls into and two folds within one sample
/// spacing (docs/atlas.md). The Newton search can miss a fixed point whose basin of Newton
/// attraction holds none of the seeds.

#include <complex>
#include <cstdint>
#include <vector>

#include "slipsweep/engine.hpp"
#include "slipsweep/fixedpoint_options.hpp"
#include "slipsweep/model.hpp"

namespace slipsweep {

/// The apex map of one cell: its start apexes and search interval, and one scalar stride
/// (engine.hpp's stride()). Constant per cell.
class ApexMap {
 public:
  ApexMap(const ModelParams& p, const RunOptions& o);
  /// P_E: one stride from height y with the speed the cell's energy gives there; false when
  /// the stride is not feasible: the start is not valid, the stance does not lift off, or the
  /// next apex is not a valid start (at most l0 cos gamma_td, vx <= 0, above
  /// max_apex_height l0, not finite).
  bool stride_at_energy(double y, Apex& next, std::uint64_t& steps) const;
  /// The cell with the start apex (y [m], vx [m/s]): energy m g y + m vx^2/2.
  ModelParams start(double y, double vx) const;
  /// The cell with the start apex height y [m] at its own energy.
  ModelParams start_at_energy(double y) const;

  const ModelParams& params() const { return p_; }
  const RunOptions& options() const { return o_; }
  double y_touchdown() const { return y_td_; }  ///< l0 cos gamma_td [m]
  double y_upper() const { return y_hi_; }      ///< min(E/(m g), max_apex_height l0) [m]
  bool conservative() const { return is_passive(p_); }  ///< c = tau = 0 (stance.hpp)

 private:
  ModelParams p_;
  RunOptions o_;
  double y_td_ = 0, y_hi_ = 0;
};

/// One fixed point of the apex map.
struct FixedPoint {
  double apex_height = 0;  ///< y* [m]
  double apex_speed = 0;   ///< vx* [m/s]
  /// Multipliers: P_E'(y*) (imaginary part 0) and NaN for a 1-D fixed point; the two
  /// eigenvalues of DP for a 2-D one (the larger modulus first). NaN when not computable.
  std::complex<double> multiplier[2];
  double spectral_radius = 0;  ///< largest modulus of the multipliers
  bool stable = false;         ///< spectral_radius < 1
  /// The gait quantities (RunResult's gait fields, the others unused) of one stride from the
  /// fixed point: from y* at the cell's energy on the 1-D map, from (y*, vx*) on the 2-D map;
  /// NaN when that stride is not feasible. Its RK4 steps are not counted in
  /// FixedPointResult::steps (the search's).
  RunResult gait;
};

/// All fixed points found in one cell.
struct FixedPointResult {
  bool two_dimensional = false;      ///< the 2-D map (c or tau nonzero) or the 1-D map P_E
  std::uint32_t found = 0;           ///< distinct fixed points found (may exceed points.size())
  /// The 1-D search met a dip of |P_E(y) - y| to within 1e-12 l0 of zero without a sign change:
  /// a double root (a fold) or a pair of fixed points closer than it can resolve, not counted.
  bool undecided = false;
  std::vector<FixedPoint> points;    ///< ascending apex height, at most max_fixed_points
  std::uint64_t steps = 0;           ///< RK4 steps spent
};

/// Where a fixed-point search takes its cells from and puts their results (one thread's queue).
class FixedPointQueue {
 public:
  virtual ~FixedPointQueue() = default;
  /// The next cell: false when there is none for good.
  virtual bool next(std::size_t& id, ModelParams& params) = 0;
  /// The fixed points of cell `id` (in completion order, not id order).
  virtual void done(std::size_t id, const FixedPointResult& result) = 0;
};

/// Find the fixed points of every cell of the queue. The search of a cell asks for its strides
/// in rounds (the samples of P_E, one regula falsi step per bracket, one Newton step per seed,
/// the difference strides of the multipliers); with `batched` the strides of all cells in
/// flight share the batch engine's SIMD lanes (a new cell starts whenever the lanes would idle),
/// otherwise they run one after the other on the scalar engine. Same bits either way.
void find_fixed_points(const RunOptions& o, const FixedPointOptions& f, FixedPointQueue& cells, bool batched);

/// Find the fixed points of the cell `p` (its apex_height is only a seed of the 2-D search).
FixedPointResult find_fixed_points(const ModelParams& p, const RunOptions& o, const FixedPointOptions& f);

/// The heights at which the 1-D search samples P_E, ascending, strictly inside (lo, hi).
std::vector<double> sample_heights(double lo, double hi, const FixedPointOptions& f);

}  // namespace slipsweep
