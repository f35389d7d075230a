#pragma once
/// @file batch.hpp
/// The SIMD batch engine: kLanes runs advance together, one run per lane of an Eigen
/// fixed-size array, through the same RK4 template and stance equations as the scalar
/// engine. Flight is closed form, so every lane is always in stance: a lane that lifts off
/// lands again at once, and a lane whose run ended takes the next cell of its queue.
/// Events are detected for all lanes together. A lane that crossed is bisected on its own,
/// with the other lanes evaluating four levels of its bisection tree per RK4 step (the same
/// midpoints and decisions as the scalar bisection), so every cell's result is bit-identical
/// to the scalar engine's.

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <functional>

#include "slipsweep/engine.hpp"
#include "slipsweep/fields.hpp"
#include "slipsweep/stance.hpp"
#include "slipsweep/sweep.hpp"

namespace slipsweep {

/// SIMD width in doubles, from the compile target (AVX-512: 8, AVX: 4, otherwise 2).
#if defined(__AVX512F__)
inline constexpr int kSimdWidth = 8;
#elif defined(__AVX__)
inline constexpr int kSimdWidth = 4;
#else
inline constexpr int kSimdWidth = 2;
#endif

#ifndef SLIPSWEEP_LANE_REGISTERS
#define SLIPSWEEP_LANE_REGISTERS 2
#endif
/// Runs per batch: SLIPSWEEP_LANE_REGISTERS SIMD registers per quantity. One stance RK4 step
/// is a chain of four dependent stages; two independent registers per quantity hide their
/// latency (measured on AVX-512, 2026-12-14, lane-steps/s of the bare kernel / the batch
/// engine: 8 lanes 1.14e8 / 0.99e8, 16 lanes 1.74e8 / 1.41e8, 32 lanes 1.80e8 / 0.46e8).
inline constexpr int kLanes = kSimdWidth * SLIPSWEEP_LANE_REGISTERS;

/// One value per lane.
using Lanes = Eigen::Array<double, kLanes, 1>;

/// The same stance constants in every lane.
inline StanceCoeffs<Lanes> broadcast(const StanceCoeffs<double>& c) {
  StanceCoeffs<Lanes> r;
#define SLIPSWEEP_COEFF_BROADCAST(name, value, doc) r.name = Lanes::Constant(c.name);
  SLIPSWEEP_STANCE_COEFFS(SLIPSWEEP_COEFF_BROADCAST)
#undef SLIPSWEEP_COEFF_BROADCAST
  return r;
}

/// The same stance state in every lane.
inline StanceState<Lanes> broadcast(const StanceState<double>& s) {
  return {Lanes::Constant(s.x), Lanes::Constant(s.y), Lanes::Constant(s.vx), Lanes::Constant(s.vy),
          Lanes::Constant(s.u)};
}

/// Where an engine takes its runs from and puts their results (one thread's queue).
class RunQueue {
 public:
  virtual ~RunQueue() = default;
  /// The next run to start: false when the queue is empty for good.
  virtual bool next(std::size_t& id, ModelParams& params) = 0;
  /// The result of run `id` (in completion order, not id order).
  virtual void done(std::size_t id, const RunResult& result) = 0;
};

/// Where the batched strides come from and go to (one thread's queue): the engine's primitive
/// for the apex map, "one stride from a given apex" (see stride() in engine.hpp).
class StrideQueue {
 public:
  virtual ~StrideQueue() = default;
  /// The next stride: its cell parameters with the start apex (apex_height; the speed from
  /// the energy). False when there is none now; the batch engine asks again for its idle
  /// lanes after every done(), and stops once no lane is busy and next() is false.
  virtual bool next(std::size_t& id, ModelParams& params) = 0;
  /// The outcome of stride `id` (in completion order); bit-identical to stride(params, options).
  virtual void done(std::size_t id, const StrideOutcome& outcome) = 0;
};

/// Run the strides of the queue on the batch engine: lanes refilled with the next stride.
void run_strides_batch(const RunOptions& options, StrideQueue& queue);
/// Run the strides of the queue one after the other on the scalar engine (stride()).
void run_strides_scalar(const RunOptions& options, StrideQueue& queue);

/// Run every run of the queue on the batch engine: a lane whose run ended takes the next run.
void run_batch(const RunOptions& options, RunQueue& queue);
/// Run every run of the queue one after the other on the scalar engine.
void run_scalar(const RunOptions& options, RunQueue& queue);

/// Run the cells [begin, end) of `sweep` on the batch engine into out[0 .. end-begin).
void run_cells_batch(const Sweep& sweep, std::size_t begin, std::size_t end, RunResult* out);

/// Run `count` runs with parameters params(0..count-1) on the batch engine into out[0..count).
void run_batch(const RunOptions& options, std::size_t count, const std::function<ModelParams(std::size_t)>& params,
               RunResult* out);

/// The bare stance kernel for the benchmark ceiling: `steps` RK4 steps of all lanes of the
/// passive stance (stance_rhs_passive, as the batch engine on a passive sweep), no events and
/// no branches. Returns a checksum of the final state (so nothing is optimised away).
double stance_kernel(const StanceCoeffs<Lanes>& coeffs, StanceState<Lanes> state, double dt, std::uint64_t steps);

/// A second ceiling, another algorithm for the same passive stance: state (x', y, vx, vy)
/// with 1/l from a square root and a divide per evaluation, positions of the RK4 stages from
/// the velocity stages (x'' = a(x')), `blocks` blocks of 64 lanes, `steps` steps of each.
/// Returns a checksum. Lane-steps: steps x blocks x 64.
double sqrt_stance_kernel(double k_m, double l0, double g, double dt, std::uint64_t steps, int blocks);

}  // namespace slipsweep
