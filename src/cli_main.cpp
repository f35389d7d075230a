// slipsweep command line: run, merge, validate, status, trace, returnmap, fixedpoints,
// boundaries, bench. It parses, calls the library (commands.hpp, trace.hpp, boundaries.hpp,
// shard.hpp, bench.hpp) and prints.
// Exit codes: 0 success, 2 bad input, 1 run-time failure, 130/143 interrupted by SIGINT/SIGTERM.
#include <CLI/CLI.hpp>
#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <thread>

#include "bench.hpp"
#include "cli_signals.hpp"
#include "cpu_clock.hpp"
#include "progress.hpp"
#include "slipsweep/boundaries.hpp"
#include "slipsweep/commands.hpp"
#include "slipsweep/files.hpp"
#include "slipsweep/shard.hpp"
#include "slipsweep/sweep.hpp"
#include "slipsweep/trace.hpp"

using namespace slipsweep;

namespace {

/// Bounds of a numeric option, checked on its text before CLI11 converts it (so "-1" cannot wrap
/// around an unsigned, "nan" cannot pass a comparison): a finite number in [lo, hi], a whole
/// number when `whole`. The message is one short line: "--samples: -1 is not in 2 .. 1e+06".
CLI::Validator bounded(double lo, double hi, bool whole = false) {
  char range[96];
  std::snprintf(range, sizeof range, "%s%.6g .. %.6g", whole ? "a whole number in " : "a number in ", lo, hi);
  const std::string expected = range;
  return CLI::Validator(
      [=](std::string& text) -> std::string {
        const std::string shown = text.size() > 40 ? text.substr(0, 40) + "..." : text;
        char* end = nullptr;
        const double v = std::strtod(text.c_str(), &end);
        if (text.empty() || end != text.c_str() + text.size() || !std::isfinite(v))
          return "'" + shown + "' is not " + expected;
        if ((whole && v != std::floor(v)) || v < lo || v > hi) return shown + " is not " + expected;
        return {};
      },
      "", "bounded");
}

/// The most threads an option may ask for: 64 per hardware thread (more only wastes memory and
/// can exhaust the process limit).
double max_threads() {
  const unsigned hw = std::thread::hardware_concurrency();
  return 64.0 * double(hw > 0 ? hw : 1);
}

/// Every option of every command, as parsed.
struct Args {
  std::string sweep_path, out, engine = "batch", at, file, set_text, shard;
  int threads = 0;
  bool quiet = false, force = false, resume = false, verbose = false, apexes = false, no_estimate = false;
  bool merge_atlas = false, merge_boundaries = false;  // merge --fixedpoints, --boundaries
  double checkpoint_seconds = 5.0;
  unsigned grace_seconds = 20;
  TraceOptions trace;
  std::size_t samples = 400;
  std::vector<std::string> merge_files;  // merge OUT.h5 SHARD...
  std::size_t merge_shards = 0;          // merge --shards N
  BenchOptions bench;
};

/// When main() began, and the process's CPU time by then (the dynamic loader's work: start-up
/// before main, for `run --verbose`).
std::chrono::steady_clock::time_point g_main_start;
double g_cpu_before_main = 0.0;
double seconds_since_main() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - g_main_start).count();
}

/// load_sweep with --set, its warnings (valid input that looks like a mistake) on stderr.
Sweep load(const Args& a) {
  Sweep sweep = load_sweep(a.sweep_path, a.set_text.empty() ? std::vector<ParamOverride>{}
                                                            : parse_assignments(a.set_text, "--set"));
  for (const std::string& w : sweep.warnings) std::fprintf(stderr, "%s\n", w.c_str());
  return sweep;
}

/// The request of a streamed command (run, fixedpoints) from its options.
StreamRequest stream_request(const Args& a) {
  StreamRequest r;
  r.sweep_path = a.sweep_path;
  r.output = a.out;
  r.shard = a.shard;
  r.force = a.force, r.resume = a.resume;
  r.resume_args = a.set_text.empty() ? std::string() : " --set " + a.set_text;
  r.runner.threads = a.threads;
  r.runner.quiet = a.quiet;
  r.runner.engine = a.engine == "scalar" ? EngineKind::scalar : EngineKind::batch;
  r.runner.checkpoint_seconds = a.checkpoint_seconds;
  r.runner.stop = &stop_signal();
  // Before the file opens: a signal while resume verifies it stops the command cleanly.
  const unsigned grace = a.grace_seconds;
  r.on_target = [grace](const std::string& path, const std::string& resume) {
    install_signal_handlers(path, resume, grace);
  };
  r.on_note = [](const std::string& note) { std::fprintf(stderr, "slipsweep: %s\n", note.c_str()); };
  return r;
}

/// A streamed command that stopped early: its message, and the exit code (1 for a full disk,
/// 128 + the signal when interrupted); 0 when it completed.
int stopped(const StreamReport& r) {
  if (r.end == StreamEnd::complete) return 0;
  std::fprintf(stderr, "slipsweep: %s\n", r.stop_message().c_str());
  return r.end == StreamEnd::low_disk ? 1 : 128 + r.signal;
}

/// The wall time of each phase of a run, after it (`run --verbose`): start-up, compute (and in
/// it the tail, chunk writes and checkpoints), the last checkpoint and the steps of finish().
/// The top-level lines add up to `total`, the process's time up to the end of the command.
void print_phases(double setup, const StreamReport& r, double total) {
  const auto line = [](const char* name, double seconds) { std::printf("  %-40s %9.4f s\n", name, seconds); };
  const SweepSummary& s = r.run;
  const FinishTimes& f = r.finish;
  std::printf("phases (wall time; the indented ones are parts of the line above):\n");
  line("start-up before main (CPU time)", g_cpu_before_main);
  line("start-up: sweep, output check, new file", setup);
  line("run-time estimate (progress ETA)", r.estimate_seconds);
  line("set-up of the compute", s.wall_seconds - s.compute_seconds - s.last_checkpoint_seconds);
  line("compute", s.compute_seconds);
  line("  tail: from the opening of the last unit", s.tail_seconds);
  line("  chunk writes (one thread at a time)", s.write_seconds);
  line("  checkpoints", s.checkpoint_seconds);
  line("last checkpoint", s.last_checkpoint_seconds);
  line("finish: last commit", f.commit);
  line("finish: canonical copy", f.copy);
  line("finish: fsync", f.sync);
  line("finish: close, rename, remove partial", f.publish);
  const double listed =
      g_cpu_before_main + setup + r.estimate_seconds + s.wall_seconds + f.commit + f.copy + f.sync + f.publish;
  line("report and the rest", total - listed);
  line("total", total);
}

int cmd_run(const Args& a) {
  const double t0 = seconds_since_main();
  const Sweep sweep = load(a);
  StreamRequest request = stream_request(a);
  // The progress line starts with validate's estimate as its ETA. Its full sample (2e7 RK4
  // steps, and a wait for the longest runs in flight) would be a large part of the work of a
  // small sweep: samples of 1/100 and 1/10 of it decide first whether the sweep takes long
  // enough (10 s, 100 s) for the next, better one to be a small part of it.
  if (!a.quiet)
    request.estimate_seconds = [&] {
      double seconds = 0;
      for (const double fraction : {0.01, 0.1, 1.0}) {
        seconds = estimate_run_time(sweep, a.threads, kEstimateBudgetSteps * fraction).seconds;
        if (seconds <= 1000 * fraction) break;
      }
      return seconds;
    };
  const StreamReport r = run_sweep_file(sweep, request);
  if (const int code = stopped(r)) return code;
  std::printf("%s: wrote %s\n%s", sweep.name.c_str(), r.path.c_str(), r.run.report().c_str());
  const auto* whole = dynamic_cast<const BasinSummary*>(r.totals.get());
  if (r.run.cells_before > 0 && whole != nullptr && whole->totals.cells > 0) {  // resumed: the whole file too
    std::printf("outcomes of all %llu cells of the file:\n", static_cast<unsigned long long>(whole->totals.cells));
    for (std::size_t i = 0; i < whole->totals.outcome_counts.size(); ++i)
      std::printf("  %s: %llu\n", std::string(kOutcomeNames[i]).c_str(),
                  static_cast<unsigned long long>(whole->totals.outcome_counts[i]));
  }
  if (a.verbose) print_phases(t0 + r.open_seconds, r, g_cpu_before_main + seconds_since_main());
  return 0;
}

int cmd_fixedpoints(const Args& a) {
  const Sweep sweep = load(a);
  AtlasSummary now;
  const StreamReport r = run_atlas_file(sweep, stream_request(a), now);
  if (const int code = stopped(r)) return code;
  const double wall = r.run.wall_seconds > 0 ? r.run.wall_seconds : 1e-9;
  std::printf("%s: wrote %s\n%llu cells computed in %.3g s: %.4g cells/s, %.4g RK4 steps/s\n", sweep.name.c_str(),
              r.path.c_str(), (unsigned long long)now.cells, r.run.wall_seconds, double(now.cells) / wall,
              double(now.rk4_steps) / wall);
  // The whole file (a shard: its own cells only; the merge writes the totals).
  const auto* whole = dynamic_cast<const AtlasTotals*>(r.totals.get());
  const AtlasSummary& s = whole != nullptr ? whole->totals : now;
  if (r.run.cells_before > 0 && whole != nullptr)
    std::printf("the file has %llu cells: %llu from this session, %llu from earlier ones\n",
                (unsigned long long)s.cells, (unsigned long long)now.cells, (unsigned long long)r.run.cells_before);
  std::printf("  with a stable fixed point: %llu\n  only unstable fixed points: %llu\n  no fixed point: %llu\n"
              "  (1-D map P_E: %llu cells, 2-D map P(y, vx): %llu cells)%s\n",
              (unsigned long long)s.stable, (unsigned long long)s.only_unstable, (unsigned long long)s.none,
              (unsigned long long)s.map_1d, (unsigned long long)s.map_2d,
              whole == nullptr ? " in this session's cells of the shard" : "");
  return 0;
}

/// One line of `validate`: a product's estimated time.
void print_estimate(const char* what, const ProductTimeEstimate& e, const char* unit) {
  std::printf("  expected %s time: about %s on %d idle cores, %s at the current load (from %zu sampled %s)\n", what,
              format_duration(e.idle_seconds).c_str(), e.threads, format_duration(e.seconds).c_str(), e.sampled, unit);
}

int cmd_validate(const Args& a) {
  const Sweep sweep = load(a);
  check_output_fits(sweep, sweep.output);
  std::printf("%s: valid\n  grid:", a.sweep_path.c_str());
  if (sweep.axes.empty()) std::printf(" a single run");
  for (std::size_t i = 0; i < sweep.axes.size(); ++i)
    std::printf("%s %s[%zu]", i ? " x" : "", sweep.axes[i].name.c_str(), sweep.axes[i].values.size());
  std::printf(" = %zu cells\n  output: %s, about %.3g MB before compression\n", sweep.cell_count(),
              sweep.output.c_str(), double(estimated_output_bytes(sweep)) / 1e6);
  for (const std::string& note : sweep.notes) std::printf("  note: %s\n", note.c_str());
  if (a.no_estimate) return 0;
  const RunTimeEstimate est = estimate_run_time(sweep, a.threads);
  std::printf("  expected run time: %s (about %s on %d idle cores; %s at the machine's current load, the ETA that "
              "run starts with; from %zu sampled cells)\n",
              est.run_class.c_str(), format_duration(est.idle_seconds).c_str(), est.threads,
              format_duration(est.seconds).c_str(), est.sampled_cells);
  print_estimate("fixedpoints", estimate_atlas_time(sweep, a.threads), "cells");
  const ProductTimeEstimate bnd = estimate_boundaries_time(sweep, a.threads);
  if (bnd.sampled > 0) print_estimate("boundaries", bnd, "rows");
  return 0;
}

int cmd_status(const Args& a) {
  const FileStatus s = read_status(a.file);
  const std::string kind = s.command == "fixedpoints"  ? "stability atlas of sweep"
                           : s.command == "boundaries" ? "stability boundaries of sweep"
                                                       : "sweep";
  const auto percent = [](std::size_t done, std::size_t total) {
    return total ? 100.0 * double(done) / double(total) : 100.0;
  };
  if (s.shard.sharded()) {  // a shard: its own chunks
    const std::string resume = "slipsweep " + s.command + " SWEEP --shard " + s.shard.text() + " --resume";
    const std::string state = s.complete                             ? "complete"
                              : s.shard_units_done == s.shard_units ? "all chunks done, not yet renamed (" + resume + ")"
                                                                    : "incomplete (resume with " + resume + ")";
    std::printf("%s: %s '%s', shard %s: %zu of its %zu chunks done (%zu of %zu cells, %.1f%%), %s\n", a.file.c_str(),
                kind.c_str(), s.sweep_name.c_str(), s.shard.text().c_str(), s.shard_units_done, s.shard_units,
                s.shard_cells_done, s.shard_cells, percent(s.shard_cells_done, s.shard_cells), state.c_str());
    return 0;
  }
  const std::string state =
      s.complete ? "complete" : "incomplete (resume with slipsweep " + s.command + " SWEEP --resume)";
  std::printf("%s: %s '%s', %zu of %zu cells done (%.1f%%), %zu of %zu chunks, %s\n", a.file.c_str(), kind.c_str(),
              s.sweep_name.c_str(), s.cells_done, s.cells_total, percent(s.cells_done, s.cells_total), s.units_done,
              s.units_total, state.c_str());
  return 0;
}

/// The cell --at names, with the conversions and the grid values taken printed.
std::size_t chosen_cell(const Sweep& sweep, const std::string& at) {
  const CellChoice choice = choose_cell(sweep, at.empty() ? std::vector<ParamOverride>{} : parse_assignments(at, "--at"), "--at");
  for (const std::string& note : choice.notes) std::printf("%s\n", note.c_str());
  return choice.cell;
}

/// A series file's output: refused when it is the input, claimed (locked) before the work.
SeriesOutput claim_series(const Args& a) {
  refuse_output_is_input(a.out, {a.sweep_path});
  return SeriesOutput(a.out, a.force);
}

int cmd_trace(const Args& a) {
  const Sweep sweep = load(a);
  TraceOptions options = a.trace;
  options.samples = !a.apexes;
  const std::size_t cell = chosen_cell(sweep, a.at);
  const SeriesOutput output = claim_series(a);  // claimed before the work
  const Trace trace = trace_run(sweep.cell_params(cell), sweep.options, options);
  const std::string where = describe_cell(sweep, cell);
  write_series(output, trace_columns(trace, options.samples), trace_attributes(trace, where, options.samples));
  const std::size_t rows = options.samples ? trace.samples.size() : trace.apexes.size();
  std::string recorded;
  if (trace.strides_recorded < trace.result.strides)
    recorded = "; the first " + std::to_string(trace.strides_recorded) + " strides recorded";
  std::printf("%s: %zu %s of the run at %s (%s, %s after %u strides%s)\n", a.out.c_str(), rows,
              options.samples ? "samples" : "apexes", where.c_str(),
              kOutcomeNames[std::size_t(trace.result.outcome)].data(),
              kReasonNames[std::size_t(trace.result.reason)].data(), trace.result.strides, recorded.c_str());
  return 0;
}

int cmd_returnmap(const Args& a) {
  const Sweep sweep = load(a);
  const std::size_t cell = chosen_cell(sweep, a.at);
  const SeriesOutput output = claim_series(a);  // claimed before the work
  const ReturnMap map = sample_return_map(sweep.cell_params(cell), sweep.options, sweep.fixed_points, a.samples);
  const FixedPointResult& fps = map.fixed_points;
  const std::string where = describe_cell(sweep, cell);
  std::printf("%s: return map at %s, %zu apex heights in (%.6g, %.6g) m; %s\n", a.out.c_str(), where.c_str(),
              a.samples, map.y_touchdown, map.y_max, return_map_description(map).c_str());
  for (std::size_t i = 0; i < fps.points.size(); ++i) {
    const FixedPoint& fp = fps.points[i];
    std::printf("  fixed point %zu: y* = %.9f m, vx* = %.9f m/s, multiplier%s %.6g%+.6gi", i, fp.apex_height,
                fp.apex_speed, fps.two_dimensional ? "s" : "", fp.multiplier[0].real(), fp.multiplier[0].imag());
    if (fps.two_dimensional) std::printf(", %.6g%+.6gi", fp.multiplier[1].real(), fp.multiplier[1].imag());
    std::printf(" (spectral radius %.6g: %s)\n", fp.spectral_radius, fp.stable ? "stable" : "unstable");
  }
  if (fps.points.empty()) std::printf("  no fixed point\n");
  write_series(output, return_map_columns(map), return_map_attributes(map, where));
  return 0;
}

/// Stability boundaries along the sweep's last axis (boundaries.hpp), written to -o: a CSV, or
/// an HDF5 result file of the registered kind (--shard, --resume and merge as for fixedpoints;
/// default: the sweep's output with _boundaries before .h5).
int cmd_boundaries(Args a) {
  const Sweep sweep = load(a);
  if (a.out.empty()) a.out = boundaries_output_path(sweep.output);
  const bool csv = a.out.ends_with(".csv");
  if (!csv && !a.out.ends_with(".h5") && !a.out.ends_with(".hdf5"))
    throw InputError("-o " + a.out + ": unknown extension (use .h5, .hdf5 or .csv)");
  if (csv && (!a.shard.empty() || a.resume))
    throw InputError("boundaries: --shard and --resume write an HDF5 result file, not " + a.out);
  BoundaryResult r;
  std::string written = a.out, computed;
  if (csv) {
    const SeriesOutput output = claim_series(a);  // claimed before the work
    r = find_boundaries(sweep, {a.threads, a.quiet});
    write_boundaries(output, r, sweep.normalized_json);
  } else {
    const StreamReport report = run_boundaries_file(sweep, stream_request(a), r);
    if (const int code = stopped(report)) return code;
    written = report.path, computed = " computed now";
  }
  std::size_t count = 0;
  for (const RowBoundaries& row : r.rows) count += row.boundaries.size();
  std::printf("%s: wrote %s (%zu boundaries in %zu rows%s)\n", sweep.name.c_str(), written.c_str(), count,
              r.rows.size(), computed.c_str());
  for (std::size_t i = 0; i < r.rows.size(); ++i) std::printf("%s\n", describe_row(r, i).c_str());
  for (const ExistenceLimit& e : r.existence) std::printf("%s\n", describe_limit(r, e).c_str());
  return 0;
}

/// slipsweep merge: OUT.h5 SHARD..., or --sweep SWEEP --shards N [-o OUT] [--fixedpoints | --boundaries].
int cmd_merge(Args a) {
  MergeOptions options;
  options.force = a.force;
  options.sweep_path = a.sweep_path;
  if (a.merge_atlas && a.merge_boundaries) throw InputError("merge: give --fixedpoints or --boundaries, not both");
  if (a.merge_atlas) options.command = "fixedpoints";
  if (a.merge_boundaries) options.command = "boundaries";
  MergeReport report;
  if (!a.sweep_path.empty()) {
    if (!a.merge_files.empty())
      throw InputError("merge: give either OUT.h5 SHARD... or --sweep SWEEP --shards N, not both ('" +
                       a.merge_files[0] + "')");
    if (a.merge_shards == 0) throw InputError("merge --sweep " + a.sweep_path + ": --shards N is required (N >= 1)");
    const Sweep sweep = load_sweep(a.sweep_path);
    if (a.out.empty())
      a.out = a.merge_atlas        ? atlas_output_path(sweep.output)
              : a.merge_boundaries ? boundaries_output_path(sweep.output)
                                   : sweep.output;
    report = merge_sweep_shards(a.out, sweep, a.merge_shards, options);
  } else {
    if (a.merge_shards != 0 || !a.out.empty()) throw InputError("merge: --shards and -o go with --sweep SWEEP");
    if (a.merge_files.size() < 2)
      throw InputError("merge: expected OUT.h5 SHARD... (the merged file, then every shard file)");
    a.out = a.merge_files[0];
    report = merge_shards(a.out, {a.merge_files.begin() + 1, a.merge_files.end()}, nullptr, options);
  }
  const double s = report.seconds > 0 ? report.seconds : 1e-9;
  std::printf("%s: merged %zu shards (%zu chunks, %llu cells, %.1f MB) in %.3g s: %.3g cells/s, %.3g MB/s written\n",
              a.out.c_str(), report.shards, report.units, static_cast<unsigned long long>(report.cells),
              double(report.bytes_written) / 1e6, report.seconds, double(report.cells) / s,
              double(report.bytes_written) / 1e6 / s);
  return 0;
}

// ---- the command line's options ----

void add_threads(CLI::App* cmd, Args& a, const char* what) {
  cmd->add_option("--threads", a.threads, what)->check(bounded(1, max_threads(), true));
}

/// The options of the commands that stream a result file (run, fixedpoints).
void add_streaming_options(CLI::App* cmd, Args& a, const std::string& merge_command) {
  add_threads(cmd, a, "OpenMP threads (default: all cores)");
  cmd->add_flag("--quiet", a.quiet, "No progress line");
  cmd->add_flag("--force", a.force, "Overwrite an existing output (or an interrupted .partial)");
  cmd->add_flag("--resume", a.resume, "Continue an interrupted run from OUT.partial");
  cmd->add_option("--checkpoint-seconds", a.checkpoint_seconds,
                  "Flush finished chunks to disk at least this often (default 5; 1e-9 .. 86400)")
      ->check(bounded(1e-9, 86400));
  cmd->add_option("--grace-seconds", a.grace_seconds,
                  "After a first SIGINT/SIGTERM, wait at most this long for the chunks in flight, then stop at "
                  "once (default 20; 0: no limit). A second signal always stops at once")
      ->check(bounded(0, 86400, true));
  cmd->get_option("--force")->excludes("--resume");
  cmd->add_option("--shard", a.shard,
                  "Compute only shard I of N (I/N, 0 <= I < N) into OUT.shard-I-of-N.h5, or 'slurm': I and N "
                  "from the Slurm job array; then " + merge_command);
}

/// --at, -o and --force of the commands that write one cell's series (trace, returnmap).
void add_series_options(CLI::App* cmd, Args& a) {
  cmd->add_option("sweep", a.sweep_path, "Sweep JSON file")->required();
  cmd->add_option("--at", a.at,
                  "Grid point, e.g. k=20000,gamma_td_deg=22: the nearest cell, printed when it differs; a value more "
                  "than half a grid step outside an axis is an error; axes with one value may be left out");
  cmd->add_option("-o,--output", a.out, "Output .h5 or .csv")->required();
  cmd->add_flag("--force", a.force, "Overwrite an existing output");
}

/// The commands that compute a result file: run, fixedpoints, boundaries.
void add_compute_commands(CLI::App& app, Args& a) {
  auto* run = app.add_subcommand("run", "Run a sweep and write its HDF5 basin maps");
  run->add_option("sweep", a.sweep_path, "Sweep JSON file")->required();
  run->add_option("-o,--output", a.out,
                  "Output HDF5 file (default: the sweep's \"output\"); missing directories are created");
  add_streaming_options(run, a, "slipsweep merge");
  run->add_flag("--verbose", a.verbose, "After the run, the wall time of each of its phases");
  run->add_option("--engine", a.engine, "batch (SIMD, default) or scalar (the reference)")
      ->check(CLI::IsMember({"batch", "scalar"}));

  auto* fixedpoints = app.add_subcommand(
      "fixedpoints", "Find every fixed point of the apex map and its multipliers over a sweep's grid (stability atlas)");
  fixedpoints->add_option("sweep", a.sweep_path, "Sweep JSON file")->required();
  fixedpoints->add_option("-o,--output", a.out,
                          "Output HDF5 file (default: the sweep's output with _fixedpoints before .h5)");
  add_streaming_options(fixedpoints, a, "slipsweep merge --fixedpoints");

  auto* boundaries = app.add_subcommand(
      "boundaries", "Locate flip, fold and graze boundaries of the stable fixed points along the sweep's last axis");
  boundaries->add_option("sweep", a.sweep_path, "Sweep JSON file")->required();
  boundaries->add_option("-o,--output", a.out,
                         "Output .h5 (a result file: --shard, --resume) or .csv (default: the sweep's output with "
                         "_boundaries before .h5)");
  add_streaming_options(boundaries, a, "slipsweep merge --boundaries");
}

/// The commands around the results: merge, validate, status, trace, returnmap, bench.
void add_other_commands(CLI::App& app, Args& a) {
  auto* merge = app.add_subcommand("merge", "Join the shards of a sweep (run --shard I/N) into its result file");
  merge->add_option("files", a.merge_files, "OUT.h5 SHARD...: the merged file, then every shard file");
  merge->add_option("--sweep", a.sweep_path, "The sweep: merge OUT.shard-I-of-N.h5 for I = 0 .. N-1");
  merge->add_option("--shards", a.merge_shards, "N, the shard count (with --sweep)")
      ->check(bounded(1, double(kMaxShards), true));
  merge->add_option("-o,--output", a.out, "Merged file (with --sweep; default: the sweep's \"output\")");
  merge->add_flag("--force", a.force, "Overwrite an existing merged file");
  merge->add_flag("--fixedpoints", a.merge_atlas,
                  "The shards are of a stability atlas (fixedpoints --shard I/N): with --sweep, the default output "
                  "is the atlas's (the sweep's output with _fixedpoints before .h5); the kind is also read from the "
                  "shard files");
  merge->add_flag("--boundaries", a.merge_boundaries,
                  "The shards are of stability boundaries (boundaries --shard I/N): with --sweep, the default output "
                  "is the sweep's output with _boundaries before .h5");

  auto* validate = app.add_subcommand("validate", "Check a sweep file; print grid size, output size, run time");
  validate->add_option("sweep", a.sweep_path, "Sweep JSON file")->required();
  add_threads(validate, a, "Threads the run-time estimate is for (default: all cores)");
  validate->add_flag("--no-estimate", a.no_estimate,
                     "Check the sweep and print its grid and output only, without the time estimates (their samples "
                     "take seconds of computing)");

  auto* status = app.add_subcommand("status", "Print the progress of a result file (complete or .partial)");
  status->add_option("file", a.file, "Result HDF5 file")->required();

  auto* trace = app.add_subcommand("trace", "Write one run's time series (HDF5 or CSV by extension)");
  add_series_options(trace, a);
  trace->add_option("--flight-dt", a.trace.flight_dt,
                    "Flight sampling interval [s] (default 2e-3; at most 1e6 samples per flight)")
      ->check(bounded(1e-9, 1e3));
  trace->add_option("--strides", a.trace.strides,
                    "Record only the first N strides; the run still goes to its end, so outcome, reason and strides "
                    "are the cell's own (default: record all)")
      ->check(bounded(0, 1e9, true));
  trace->add_flag("--apexes", a.apexes,
                  "Write one row per apex (stride, t, x, apex_height, apex_speed, energy) instead of the time "
                  "series (cheap for long runs; full traces stop at 5e6 samples)");

  auto* returnmap = app.add_subcommand(
      "returnmap", "Sample the apex return map of one grid point and find its fixed points (as fixedpoints does)");
  add_series_options(returnmap, a);
  returnmap->add_option("--samples", a.samples, "Apex heights sampled (default 400; 2 .. 1e6)")
      ->check(bounded(2, double(kMaxReturnMapSamples), true));

  auto* bench = app.add_subcommand("bench", "Throughput benchmark: kernel ceiling, scalar vs batch, threads");
  bench->add_option("--sweep", a.bench.sweep_path,
                    "Workload (default: sweeps/bench.json of the source tree the binary was built from)");
  bench->add_option("--json", a.bench.json_path, "Also write the results as JSON here");
  bench->add_option("--threads", a.bench.threads, "Threads for the parallel runs (default: all cores)")
      ->check(bounded(1, max_threads(), true));
}

/// The chosen command, its refusals (exit 2) and its failures (exit 1).
int dispatch(const CLI::App& app, const Args& a) {
  const auto chosen = [&](const char* name) { return app.got_subcommand(name); };
  try {
    if (chosen("run")) return cmd_run(a);
    if (chosen("fixedpoints")) return cmd_fixedpoints(a);
    if (chosen("boundaries")) return cmd_boundaries(a);
    if (chosen("merge")) return cmd_merge(a);
    if (chosen("validate")) return cmd_validate(a);
    if (chosen("status")) return cmd_status(a);
    if (chosen("trace")) return cmd_trace(a);
    if (chosen("returnmap")) return cmd_returnmap(a);
    if (chosen("bench")) return run_bench(a.bench);
  } catch (const InputError& e) {
    std::cerr << "slipsweep: error: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "slipsweep: failed: " << e.what() << "\n";
    return 1;
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  g_main_start = std::chrono::steady_clock::now();
  g_cpu_before_main = cpu_seconds(CLOCK_PROCESS_CPUTIME_ID);
#if defined(__GLIBC__)
  // zlib allocates and frees ~256 KiB per compressed chunk; without these glibc gives the
  // memory back with brk at every free and page-faults it in again: 60x slower writes of
  // small chunks (measured with strace -c: 4500 brk calls for 160 chunks).
  mallopt(M_TRIM_THRESHOLD, 64 << 20);
  mallopt(M_TOP_PAD, 16 << 20);
#endif
  CLI::App app{"slipsweep: parameter-space explorer for the SLIP running model"};
  app.set_version_flag("--version", std::string("slipsweep ") + SLIPSWEEP_VERSION);
  app.require_subcommand(1);
  Args args;
  add_compute_commands(app, args);
  add_other_commands(app, args);
  // --set on every command that reads a sweep.
  for (const char* name : {"run", "validate", "trace", "returnmap", "fixedpoints", "boundaries"})
    app.get_subcommand(name)->add_option("--set", args.set_text,
                                         "Fixed model parameters instead of the file's, e.g. speed=6,k=2e4 (any "
                                         "input form of a parameter; not an axis)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << "slipsweep: error: " << e.what() << " (see slipsweep --help)\n";
    return 2;
  }
  const int code = dispatch(app, args);
  // A command that stopped early (a full disk, a signal, a failed write) may leave a file that
  // HDF5 failed to close: its exit handler would close it again, and can crash. Every file of
  // ours is closed or abandoned by now, so leave without it.
  std::fflush(stdout);
  std::fflush(stderr);
  if (code != 0) std::_Exit(code);
  return 0;
}
