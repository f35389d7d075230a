// The streamed commands (run, fixedpoints) as library calls: output names, refusals, the file's
// life (create or resume, stream, publish or keep resumable) and the report.
#include "slipsweep/commands.hpp"

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <new>

#include "slipsweep/files.hpp"
#include "slipsweep/shard.hpp"

namespace slipsweep {
namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

/// The file a streamed command writes, and what it needs around it.
struct Target {
  std::string path;     ///< the output, or its shard's file
  ShardSpec shard;
  std::string again;    ///< the -o (and --shard) arguments that continue it
};

Target target_of(const StreamRequest& request, const std::string& output) {
  Target t;
  t.shard = request.shard.empty() ? ShardSpec{} : parse_shard(request.shard, std::getenv);
  t.again = "-o " + output + (t.shard.sharded() ? " --shard " + t.shard.text() : std::string()) + request.resume_args;
  t.path = t.shard.sharded() ? shard_path(output, t.shard) : output;
  // InputError when the output (or one of the names made beside it) is the input file.
  refuse_output_is_input(t.path, {request.sweep_path});
  return t;
}

/// The streamed command `command` of the records `schema` on `grid` into the request's output:
/// open (create or resume), compute(file) with the runner options, then publish or report the
/// stop. Failures keep the .partial resumable and say so.
StreamReport stream_file(const Sweep& grid, const RecordSchema& schema, const std::string& command,
                         const std::string& output, const StreamRequest& request, const std::string& created_note,
                         std::size_t chunk_target,
                         const std::function<SweepSummary(ResultFile&, const RunnerOptions&)>& compute) {
  const auto start = Clock::now();
  const Target target = target_of(request, output);
  if (!request.resume) check_output_fits(grid, target.path, schema.bytes_per_cell());
  StreamReport report;
  report.path = target.path;
  report.resume_command = "slipsweep " + command + " " + request.sweep_path + " " + target.again + " --resume";
  if (request.on_target) request.on_target(report.path, report.resume_command);
  ResultFile file = request.resume ? ResultFile::resume(target.path, grid, target.shard, schema)
                                   : ResultFile::create(target.path, grid, request.force, chunk_target, target.shard,
                                                        schema);
  const auto note = [&](const std::string& text) {
    report.notes.push_back(text);
    if (request.on_note) request.on_note(text);
  };
  if (!request.resume && !created_note.empty()) note(created_note);
  if (file.units_rejected() > 0)
    note(std::to_string(file.units_rejected()) + " chunks of " + target.path +
         ".partial failed verification and will be recomputed");
  report.open_seconds = since(start);
  RunnerOptions options = request.runner;
  if (request.estimate_seconds) {
    const auto t = Clock::now();
    options.estimated_seconds = request.estimate_seconds();
    report.estimate_seconds = since(t);
  }
  const std::string keep = "; the chunks of earlier checkpoints stay in " + target.path +
                           ".partial unless the failed write damaged it: resume with " + report.resume_command;
  try {
    report.run = compute(file, options);
  } catch (const InputError&) {
    throw;
  } catch (const std::bad_alloc&) {  // from any thread of the run, reported like a failed write
    throw RuntimeError("out of memory during " + command + keep);
  } catch (const std::exception& e) {  // e.g. a full disk: the file keeps the finished chunks
    throw RuntimeError(std::string(e.what()) + keep);
  }
  if (report.run.low_disk || report.run.interrupted) {
    report.end = report.run.low_disk ? StreamEnd::low_disk : StreamEnd::interrupted;
    report.partial = read_status(target.path + ".partial");
    if (report.partial.shard.sharded())
      report.partial.cells_done = report.partial.shard_cells_done, report.partial.cells_total = report.partial.shard_cells;
    report.free_bytes = file.free_bytes();
    report.signal = options.stop != nullptr ? options.stop->load() : 0;
    return report;
  }
  report.totals = file.finish_records(&report.finish);
  return report;
}

}  // namespace

std::string StreamReport::stop_message() const {
  const std::string cells = std::to_string(partial.cells_done) + " of " + std::to_string(partial.cells_total) + " " +
                            unit;
  if (end == StreamEnd::low_disk)
    return "failed: the disk holding " + path + " is nearly full (" + std::to_string(free_bytes >> 20) +
           " MiB free): stopped at a checkpoint with " + cells + " in " + path +
           ".partial; free space, then resume with: " + resume_command;
  if (end == StreamEnd::interrupted)
    return "interrupted by signal " + std::to_string(signal) + ": " + cells + " are on disk in " + path +
           ".partial\nresume with: " + resume_command;
  return {};
}

std::string product_output_path(const std::string& output, const std::string& suffix) {
  const std::string ext = ".h5";
  if (output.size() > ext.size() && output.compare(output.size() - ext.size(), ext.size(), ext) == 0)
    return output.substr(0, output.size() - ext.size()) + suffix + ext;
  return output + suffix + ext;
}
std::string atlas_output_path(const std::string& output) { return product_output_path(output, "_fixedpoints"); }
std::string boundaries_output_path(const std::string& output) { return product_output_path(output, "_boundaries"); }

StreamReport run_sweep_file(const Sweep& sweep, const StreamRequest& request) {
  const std::string output = request.output.empty() ? sweep.output : request.output;
  return stream_file(sweep, basin_schema(), "run", output, request, "", 0,
                     [&](ResultFile& file, const RunnerOptions& options) { return run_sweep(sweep, file, options); });
}

StreamReport run_atlas_file(const Sweep& sweep, const StreamRequest& request, AtlasSummary& session) {
  const AtlasSetup atlas = atlas_setup(sweep);
  const std::string output = request.output.empty() ? atlas_output_path(sweep.output) : request.output;
  std::string dropped;
  if (atlas.dropped) {
    char text[200];
    std::snprintf(text, sizeof text,
                  "note: the apex_height axis is dropped: the start apex does not change the apex map (its first "
                  "value, %g m, only seeds the 2-D search)",
                  atlas.grid.base.apex_height);
    dropped = text;
  }
  return stream_file(atlas.grid, atlas.schema, "fixedpoints", output, request, dropped, 0,
                     [&](ResultFile& file, const RunnerOptions& options) {
                       return run_atlas(atlas.grid, file, options, session);
                     });
}

StreamReport run_boundaries_file(const Sweep& sweep, const StreamRequest& request, BoundaryResult& result) {
  const BoundarySetup setup = boundaries_setup(sweep);
  const std::string output = request.output.empty() ? boundaries_output_path(sweep.output) : request.output;
  std::vector<std::pair<std::size_t, RowBoundaries>> session;
  // One row per chunk: a row is a unit of work of its own (seconds of continuation).
  StreamReport report = stream_file(setup.rows, setup.schema, "boundaries", output, request, "", 1,
                                    [&](ResultFile& file, const RunnerOptions& options) {
                                      return run_boundaries(setup, file, options, session);
                                    });
  report.unit = "rows";
  if (report.end == StreamEnd::complete) result = boundary_report(setup, std::move(session), request.runner.threads);
  return report;
}

}  // namespace slipsweep
