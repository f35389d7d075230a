#pragma once
/// @file trace.hpp
/// One run as a time series (for plots), and the sampled apex return map of one
/// parameter point. Files are written by h5_series.cpp (HDF5 or CSV).

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "slipsweep/files.hpp"  // SeriesOutput

#include "slipsweep/engine.hpp"

namespace slipsweep {

/// One sample of a trajectory. Positions are absolute (the start apex is at x = 0).
struct TraceSample {
  double t;           ///< time since the start apex [s]
  double x, y;        ///< body position [m]
  double vx, vy;      ///< body velocity [m/s]
  std::uint8_t phase; ///< 0 flight, 1 stance
  double leg_length;  ///< l in stance, l0 in flight [m]
  double grf_x;       ///< horizontal ground reaction force on the body [N] (0 in flight)
  double grf_y;       ///< vertical ground reaction force [N] (0 in flight)
  double foot_x;      ///< foot position in stance [m], NaN in flight
};

/// One apex of a run (the vertex of a flight parabola, vy = 0).
struct ApexRecord {
  std::uint32_t index;  ///< apex number n: 0 is the start apex, apex n ends stride n
  double t;             ///< time since the start apex [s]
  double x;             ///< forward position [m]
  double height;        ///< apex height y [m]
  double speed;         ///< forward speed vx [m/s]
  double energy;        ///< mechanical energy m g y + m vx^2 / 2 [J] (constant when c = tau = 0)
};

/// Largest number of time-series samples of one trace (each is 80 bytes in memory and on disk).
inline constexpr std::size_t kMaxTraceSamples = 5'000'000;
/// Largest number of samples of one flight phase that --flight-dt may ask for.
inline constexpr std::size_t kMaxFlightSamples = 1'000'000;

/// What trace_run records.
struct TraceOptions {
  double flight_dt = 2e-3;    ///< flight sampling interval [s], > 0 (sample times i * flight_dt)
  /// Record the first this many strides only (0: all). The run itself always goes on to its
  /// end, so Trace::result is the cell's result whatever the cap.
  std::uint32_t strides = 0;
  bool samples = true;        ///< false: the apexes only, no time series (cheap for long runs)
  std::size_t max_samples = kMaxTraceSamples;  ///< InputError beyond this many samples
};

struct Trace {
  ModelParams params;
  RunResult result;                 ///< of the whole run: the same as simulate() (the sweep's cell)
  std::uint32_t strides_recorded = 0;  ///< strides whose samples and apexes are in the trace
  std::vector<TraceSample> samples; ///< empty unless TraceOptions::samples
  std::vector<ApexRecord> apexes;   ///< apexes 0 .. strides_recorded that the run reached
};

/// Simulate one run with the scalar engine (so the result equals the sweep's) and record the
/// apexes, and unless options.samples is false, every stance step end plus flight samples at
/// t_apex + i flight_dt (descending) and t_liftoff + i flight_dt (ascending). Recording stops
/// after options.strides strides; the simulation does not.
/// Throws InputError when flight_dt is not a positive finite number, when one flight would
/// take more than kMaxFlightSamples samples, or when the trace would exceed max_samples.
Trace trace_run(const ModelParams& p, const RunOptions& o, const TraceOptions& options = {});

/// A named column for the series writers.
struct Column {
  std::string name, units, long_name;
  std::vector<double> values;
};
/// A named scalar attribute (number or string).
struct Attribute {
  std::string name;
  double number = 0;
  std::string text;  ///< used when not empty
};

/// Write columns and attributes as HDF5 (1-D datasets) or CSV ("# name = value" lines, a
/// header, rows) to `out`: to "<path>.partial" (created new), then renamed to the path (over an
/// existing file only if forced). RuntimeError on I/O failure.
void write_series(const SeriesOutput& out, const std::vector<Column>& columns, const std::vector<Attribute>& attrs);

}  // namespace slipsweep
