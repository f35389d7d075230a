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
#include "slipsweep/fixedpoints.hpp"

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

/// The columns of a trace file: the time series (t, x, y, vx, vy, phase, leg_length, grf_x,
/// grf_y, foot_x) when options.samples, otherwise the apexes (stride, t, x, apex_height,
/// apex_speed, energy); each with its units and long name (docs/file-format.md).
std::vector<Column> trace_columns(const Trace& trace, bool samples);
/// The attributes of a trace file: the cell's parameters, kind, cell (its description), outcome,
/// reason, strides, strides_recorded.
std::vector<Attribute> trace_attributes(const Trace& trace, const std::string& cell, bool samples);

/// The apex return map of one parameter point, sampled, with its fixed points.
struct ReturnMap {
  ModelParams params;
  FixedPointResult fixed_points;  ///< the atlas's finder on the map that governs the cell (1-D or 2-D)
  double y_touchdown = 0;         ///< lower end of the sampled apex heights: l0 cos(gamma_td) [m]
  double y_max = 0;               ///< upper end: E / (m g) [m]
  std::vector<double> apex_height_in;   ///< sampled apex heights y_i, the midpoints of equal steps [m]
  std::vector<double> apex_height_out;  ///< next apex height [m]; NaN where no feasible stride
  std::vector<double> apex_speed_out;   ///< forward speed at the next apex [m/s]; NaN likewise
};
/// Largest number of apex heights sample_return_map takes.
inline constexpr std::size_t kMaxReturnMapSamples = 1'000'000;
/// The height map at the cell's energy at `samples` apex heights in (y_touchdown, y_max), and
/// the fixed points; InputError unless 2 <= samples <= kMaxReturnMapSamples.
ReturnMap sample_return_map(const ModelParams& p, const RunOptions& o, const FixedPointOptions& f,
                            std::size_t samples);
/// The columns of a return-map file: apex_height_in, apex_height_out, apex_speed_out.
std::vector<Column> return_map_columns(const ReturnMap& map);
/// The attributes of a return-map file: the parameters, kind, cell, y_touchdown, y_max, map,
/// map_dimension, fixed_point_count and per fixed point i its fixed_point_<i>_* values.
std::vector<Attribute> return_map_attributes(const ReturnMap& map, const std::string& cell);
/// Which map a return map samples, in words (1-D P_E, or the height of the 2-D map).
std::string return_map_description(const ReturnMap& map);

/// Write columns and attributes as HDF5 (1-D datasets) or CSV ("# name = value" lines, a
/// header, rows) to `out`: to "<path>.partial" (created new), then renamed to the path (over an
/// existing file only if forced). RuntimeError on I/O failure.
void write_series(const SeriesOutput& out, const std::vector<Column>& columns, const std::vector<Attribute>& attrs);

}  // namespace slipsweep
