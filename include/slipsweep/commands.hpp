#pragma once
/// @file commands.hpp
/// The work of the commands that stream a result file (`run`, `fixedpoints`), each one call on
/// plain options returning a report: the output's name (and its shard's), the refusals before
/// any work, the file created or resumed, the computation streamed into it, and the file
/// published or left resumable. The command line and the Python module parse, call and print.

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "slipsweep/atlas.hpp"
#include "slipsweep/boundaries.hpp"
#include "slipsweep/output.hpp"
#include "slipsweep/runner.hpp"
#include "slipsweep/sweep.hpp"

namespace slipsweep {

/// Where and how a streamed command writes its result file.
struct StreamRequest {
  std::string sweep_path;  ///< the sweep's file: refused as an output, named in the resume command
  std::string output;      ///< the result file (-o); empty: the kind's default (stream_output)
  std::string shard;       ///< "I/N", "slurm" (from the Slurm job array) or empty: the whole grid
  bool force = false;      ///< replace an existing output (or an interrupted .partial)
  bool resume = false;     ///< continue OUT.partial
  std::string resume_args; ///< further arguments the resume command repeats (" --set k=2e4")
  RunnerOptions runner;    ///< threads, engine, progress, checkpoints, the stop flag
  /// Called once the file to write and the command that resumes it are known, before the file
  /// is opened (the command line installs its signal handlers there). May be empty.
  std::function<void(const std::string& path, const std::string& resume_command)> on_target;
  /// Called once the file is open; returns the estimated time of the whole computation [s] for
  /// the progress line's first ETA (RunnerOptions::estimated_seconds). May be empty.
  std::function<double()> estimate_seconds;
  /// Receives each note for the user (StreamReport::notes) when it arises. May be empty.
  std::function<void(const std::string&)> on_note;
};

/// How a streamed command ended.
enum class StreamEnd : std::uint8_t {
  complete,     ///< the file is published (a shard: all of its chunks done)
  interrupted,  ///< RunnerOptions::stop was set: stopped at a unit boundary, resumable
  low_disk,     ///< the disk was nearly full: stopped at a checkpoint, resumable
};

/// What a streamed command did.
struct StreamReport {
  StreamEnd end = StreamEnd::complete;
  std::string path;            ///< the file written: the output, or its shard's file
  std::string resume_command;  ///< "slipsweep run SWEEP -o OUT [--shard I/N] ... --resume"
  std::string unit = "cells";  ///< what the file's cells are, for messages ("rows" of boundaries)
  std::vector<std::string> notes;  ///< for the user (stderr): chunks rejected on resume, dropped axes
  SweepSummary run;            ///< this session's cells, steps and times
  FileStatus partial;          ///< stopped early: the .partial file's own counts
  std::uint64_t free_bytes = 0;   ///< stopped early: free space beside the file
  int signal = 0;                 ///< interrupted: the value of RunnerOptions::stop
  double open_seconds = 0;        ///< from the call to the file opened [s]
  double estimate_seconds = 0;    ///< spent in StreamRequest::estimate_seconds [s]
  std::unique_ptr<RecordSummary> totals;  ///< complete: the whole file's (nullptr for a shard)
  FinishTimes finish;                     ///< complete: where finish() spent its time
  /// Stopped early: the one message saying why, where the cells are and how to resume.
  std::string stop_message() const;
};

/// The default output of a product beside the sweep's: its output with `suffix` before ".h5".
std::string product_output_path(const std::string& sweep_output, const std::string& suffix);
/// The default output of a stability atlas: the sweep's output with "_fixedpoints" before ".h5".
std::string atlas_output_path(const std::string& sweep_output);
/// The default output of stability boundaries: the sweep's output with "_boundaries" before ".h5".
std::string boundaries_output_path(const std::string& sweep_output);

/// `slipsweep run`: the basin maps of `sweep` into request.output (default: the sweep's
/// "output"; with a shard its shard file). InputError before any work for an output that is
/// the sweep file, does not fit the disk, exists (without force), or is locked by another
/// command; RuntimeError (naming the .partial that keeps the chunks done) when the run fails.
StreamReport run_sweep_file(const Sweep& sweep, const StreamRequest& request);

/// `slipsweep fixedpoints`: the stability atlas of `sweep` (atlas_setup) into request.output
/// (default: atlas_output_path), as run_sweep_file does; `session` receives the totals of this
/// session's cells.
StreamReport run_atlas_file(const Sweep& sweep, const StreamRequest& request, AtlasSummary& session);

/// `slipsweep boundaries` into an HDF5 result file (boundaries_setup: one cell per row of the
/// sweep without its last axis; default output boundaries_output_path), as run_sweep_file
/// does. Complete: `result` receives this session's rows (describe_row), with the existence
/// limits when the session computed every row of a 2-axis grid.
StreamReport run_boundaries_file(const Sweep& sweep, const StreamRequest& request, BoundaryResult& result);

}  // namespace slipsweep
