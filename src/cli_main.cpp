// slipsweep command line: run, merge, validate, status, trace, returnmap, fixedpoints, bench.
// Exit codes: 0 success, 2 bad input, 1 run-time failure, 130/143 interrupted by SIGINT/SIGTERM.
#include <CLI/CLI.hpp>
#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include <signal.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <sstream>
#include <thread>

#include "bench.hpp"
#include "progress.hpp"
#include "slipsweep/atlas.hpp"
#include "slipsweep/batch.hpp"
#include "slipsweep/boundaries.hpp"
#include "slipsweep/files.hpp"
#include "slipsweep/fixedpoints.hpp"
#include "slipsweep/output.hpp"
#include "slipsweep/runner.hpp"
#include "slipsweep/shard.hpp"
#include "slipsweep/sweep.hpp"
#include "slipsweep/trace.hpp"

using namespace slipsweep;

namespace {

// SIGINT / SIGTERM during `run`: the first one stops the sweep at the next unit boundary
// (chunks in flight finish and are written); a second one, or the end of the grace period
// after the first (SIGALRM), ends the process at once with _exit, like SIGKILL: the file
// keeps every chunk whose done flag reached the disk at a checkpoint (a flag on disk always
// follows its data), and --resume recomputes the rest.
std::atomic<int> g_signal{0};
unsigned g_grace_seconds = 20;
char g_first_message[512], g_second_message[8192], g_grace_message[8192];

void write_message(const char* text) {
  std::size_t n = std::strlen(text);
  while (n > 0) {
    const ssize_t w = ::write(STDERR_FILENO, text, n);
    if (w <= 0) return;
    text += w, n -= std::size_t(w);
  }
}

extern "C" void on_signal(int sig) {  // async-signal-safe only: atomics, alarm, write, _exit
  if (sig == SIGALRM) {
    write_message(g_grace_message);
    _exit(128 + g_signal.load());
  }
  int none = 0;
  if (g_signal.compare_exchange_strong(none, sig)) {
    write_message(g_first_message);
    if (g_grace_seconds > 0) alarm(g_grace_seconds);
    return;
  }
  write_message(g_second_message);
  _exit(128 + sig);
}

/// `out`: the file being written; `again`: the -o (and --shard) arguments that resume it;
/// `command`: the subcommand that resumes it.
void install_signal_handlers(const std::string& sweep_path, const std::string& out, const std::string& again,
                             unsigned grace_seconds, const char* command = "run") {
  g_grace_seconds = grace_seconds;
  const std::string limit =
      grace_seconds > 0 ? "at most " + std::to_string(grace_seconds) + " s, see --grace-seconds" : "no time limit";
  const std::string resume = "; chunks flushed at the last checkpoint stay in " + out +
                             ".partial: resume with: slipsweep " + command + " " + sweep_path + " " + again +
                             " --resume\n";
  std::snprintf(g_first_message, sizeof g_first_message,
                "slipsweep: signal received: stopping after the chunks in flight (%s); a second signal stops at "
                "once\n",
                limit.c_str());
  std::snprintf(g_second_message, sizeof g_second_message, "slipsweep: second signal: stopped at once%s",
                resume.c_str());
  std::snprintf(g_grace_message, sizeof g_grace_message,
                "slipsweep: the chunks in flight did not finish within %u s of the signal: stopped at once%s",
                grace_seconds, resume.c_str());
  struct sigaction action {};
  action.sa_handler = on_signal;
  sigemptyset(&action.sa_mask);
  action.sa_flags = SA_RESTART;
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
  sigaction(SIGALRM, &action, nullptr);
}

/// "k=20000,gamma_td_deg=22" -> pairs; InputError naming the bad piece.
std::vector<std::pair<std::string, double>> parse_at(const std::string& text) {
  std::vector<std::pair<std::string, double>> at;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) {
    const auto eq = item.find('=');
    if (eq == std::string::npos || eq == 0) throw InputError("--at '" + item + "': expected NAME=VALUE");
    const std::string value = item.substr(eq + 1);
    std::size_t used = 0;
    double v = 0;
    try {
      v = std::stod(value, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || used != value.size() || !std::isfinite(v))
      throw InputError("--at " + item + ": '" + value + "' is not a number");
    at.emplace_back(item.substr(0, eq), v);
  }
  return at;
}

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

/// InputError when `out` (or one of the names slipsweep makes beside it) is the input file.
void refuse_overwriting_input(const std::string& out, const std::string& input) {
  for (const char* suffix : {"", ".partial", ".tmp", ".lock"})
    refuse_output_is_input(out + suffix, {input}, suffix[0] ? "-o " + out + " (its " + suffix + " file)" : "-o");
}

std::vector<Attribute> param_attributes(const ModelParams& p) {
  std::vector<Attribute> attrs;
  for (const ParamInfo& info : kParams) attrs.push_back({std::string(info.name), param_value(p, info.param), ""});
  return attrs;
}

/// --set NAME=VALUE,...: fixed parameters given on the command line (its text, and parsed).
std::string g_set_text;
std::vector<ParamOverride> g_overrides;

/// The --set option, as the resume commands of the messages repeat it.
std::string set_args() { return g_set_text.empty() ? std::string() : " --set " + g_set_text; }

/// load_sweep (with --set), with its warnings (valid input that looks like a mistake) on stderr.
Sweep load(const std::string& sweep_path) {
  Sweep sweep = load_sweep(sweep_path, g_overrides);
  for (const std::string& w : sweep.warnings) std::fprintf(stderr, "%s\n", w.c_str());
  return sweep;
}

std::string describe_cell(const Sweep& sweep, std::size_t cell) {
  std::string s;
  const std::vector<std::size_t> index = sweep.unravel(cell);
  for (std::size_t i = 0; i < sweep.axes.size(); ++i) {
    std::ostringstream v;
    v << sweep.axes[i].name << "=" << sweep.axes[i].values[index[i]];
    s += (s.empty() ? "" : ",") + v.str();
  }
  return s.empty() ? "(single run)" : s;
}

/// read_status with the cell counts of the file's shard (the whole grid when not sharded).
FileStatus own_status(const std::string& file) {
  FileStatus s = read_status(file);
  if (s.shard.sharded()) s.cells_done = s.shard_cells_done, s.cells_total = s.shard_cells;
  return s;
}

/// When main() began, and the process's CPU time by then (the dynamic loader's work: start-up
/// before main, for `run --verbose`).
std::chrono::steady_clock::time_point g_main_start;
double g_cpu_before_main = 0.0;

/// The wall time of each phase of a run, after it (`run --verbose`): start-up, compute (and in
/// it the tail, chunk writes and checkpoints), the last checkpoint and the steps of finish().
/// The top-level lines add up to `total`, the process's time up to the end of cmd_run.
void print_phases(double setup, double estimate, const SweepSummary& s, const FinishTimes& f, double total) {
  const auto line = [](const char* name, double seconds) { std::printf("  %-40s %9.4f s\n", name, seconds); };
  std::printf("phases (wall time; the indented ones are parts of the line above):\n");
  line("start-up before main (CPU time)", g_cpu_before_main);
  line("start-up: sweep, output check, new file", setup);
  line("run-time estimate (progress ETA)", estimate);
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
  const double listed = g_cpu_before_main + setup + estimate + s.wall_seconds + f.commit + f.copy + f.sync + f.publish;
  line("report and the rest", total - listed);
  line("total", total);
}

int cmd_run(const std::string& sweep_path, std::string out, int threads, bool quiet, bool force, bool resume,
            const std::string& engine, double checkpoint_seconds, unsigned grace_seconds,
            const std::string& shard_text, bool verbose) {
  using Clock = std::chrono::steady_clock;
  const auto since = [](Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); };
  // --shard I/N (or slurm): the run computes that shard into OUT.shard-I-of-N.h5 (shard.hpp).
  const ShardSpec shard = shard_text.empty() ? ShardSpec{} : parse_shard(shard_text, std::getenv);
  const Sweep sweep = load(sweep_path);
  if (out.empty()) out = sweep.output;
  check_output_fits(sweep, out);
  // The -o (and --shard) arguments that continue this run; `out` becomes the file it writes.
  const std::string again =
      "-o " + out + (shard.sharded() ? " --shard " + shard.text() : std::string()) + set_args();
  if (shard.sharded()) out = shard_path(out, shard);
  refuse_overwriting_input(out, sweep_path);
  // Before opening: a signal while resume() verifies the file stops the run cleanly.
  install_signal_handlers(sweep_path, out, again, grace_seconds);
  ResultFile file = resume ? ResultFile::resume(out, sweep, shard) : ResultFile::create(out, sweep, force, 0, shard);
  if (resume && file.units_rejected() > 0)
    std::fprintf(stderr, "slipsweep: %zu chunks of %s.partial failed verification and will be recomputed\n",
                 file.units_rejected(), out.c_str());

  const double setup_seconds = since(g_main_start);
  const auto t_estimate = Clock::now();

  RunnerOptions options;
  options.threads = threads;
  options.quiet = quiet;
  options.engine = engine == "scalar" ? EngineKind::scalar : EngineKind::batch;
  options.stop = &g_signal;
  options.checkpoint_seconds = checkpoint_seconds;
  // The progress line starts with validate's estimate as its ETA. Its full sample (2e7 RK4
  // steps, 60 ms on this machine) is most of the work of a small sweep: a sample of a tenth
  // decides first whether the sweep takes long enough for the full one to matter.
  if (!quiet) {
    options.estimated_seconds = estimate_run_time(sweep, threads, kEstimateBudgetSteps / 10).seconds;
    if (options.estimated_seconds > 2.0) options.estimated_seconds = estimate_run_time(sweep, threads).seconds;
  }
  const double estimate_seconds = since(t_estimate);
  SweepSummary summary;
  const std::string keep = "; the chunks of earlier checkpoints stay in " + out +
                           ".partial unless the failed write damaged it: resume with slipsweep run " + sweep_path +
                           " " + again + " --resume";
  try {
    summary = run_sweep(sweep, file, options);
  } catch (const InputError&) {
    throw;
  } catch (const std::bad_alloc&) {  // from any thread of the run, reported like a failed write
    throw RuntimeError("out of memory during the sweep" + keep);
  } catch (const std::exception& e) {  // e.g. a full disk: the file keeps the finished chunks
    throw RuntimeError(std::string(e.what()) + keep);
  }
  if (summary.low_disk) {
    const FileStatus status = own_status(out + ".partial");
    std::fprintf(stderr,
                 "slipsweep: failed: the disk holding %s is nearly full (%llu MiB free): stopped at a checkpoint with "
                 "%zu of %zu cells in %s.partial; free space, then resume with: slipsweep run %s %s --resume\n",
                 out.c_str(), static_cast<unsigned long long>(file.free_bytes() >> 20), status.cells_done,
                 status.cells_total, out.c_str(), sweep_path.c_str(), again.c_str());
    return 1;
  }
  if (summary.interrupted) {
    const FileStatus status = own_status(out + ".partial");
    std::fprintf(stderr,
                 "slipsweep: interrupted by signal %d: %zu of %zu cells are on disk in %s.partial\n"
                 "resume with: slipsweep run %s %s --resume\n",
                 g_signal.load(), status.cells_done, status.cells_total, out.c_str(), sweep_path.c_str(),
                 again.c_str());
    return 128 + g_signal.load();
  }
  FinishTimes finish_times;
  const ResultSummary whole = file.finish(&finish_times);
  std::printf("%s: wrote %s\n%s", sweep.name.c_str(), out.c_str(), summary.report().c_str());
  if (summary.cells_before > 0 && whole.cells > 0) {  // resumed: the outcomes of the whole file too
    std::printf("outcomes of all %llu cells of the file:\n", static_cast<unsigned long long>(whole.cells));
    for (std::size_t i = 0; i < whole.outcome_counts.size(); ++i)
      std::printf("  %s: %llu\n", std::string(kOutcomeNames[i]).c_str(),
                  static_cast<unsigned long long>(whole.outcome_counts[i]));
  }
  if (verbose)
    print_phases(setup_seconds, estimate_seconds, summary, finish_times, g_cpu_before_main + since(g_main_start));
  return 0;
}

int cmd_validate(const std::string& sweep_path, int threads) {
  const Sweep sweep = load(sweep_path);
  check_output_fits(sweep, sweep.output);
  std::printf("%s: valid\n  grid:", sweep_path.c_str());
  if (sweep.axes.empty()) std::printf(" a single run");
  for (std::size_t i = 0; i < sweep.axes.size(); ++i)
    std::printf("%s %s[%zu]", i ? " x" : "", sweep.axes[i].name.c_str(), sweep.axes[i].values.size());
  std::printf(" = %zu cells\n  output: %s, about %.3g MB before compression\n", sweep.cell_count(),
              sweep.output.c_str(), double(estimated_output_bytes(sweep)) / 1e6);
  for (const std::string& note : sweep.notes) std::printf("  note: %s\n", note.c_str());
  const RunTimeEstimate est = estimate_run_time(sweep, threads);
  std::printf("  expected run time: %s (about %s on %d idle cores; %s at the machine's current load, the ETA that "
              "run starts with; from %zu sampled cells)\n",
              est.run_class.c_str(), format_duration(est.idle_seconds).c_str(), est.threads,
              format_duration(est.seconds).c_str(), est.sampled_cells);
  const ProductTimeEstimate atlas = estimate_atlas_time(sweep, threads);
  std::printf("  expected fixedpoints time: about %s on %d idle cores, %s at the current load (from %zu sampled cells)\n",
              format_duration(atlas.idle_seconds).c_str(), atlas.threads, format_duration(atlas.seconds).c_str(),
              atlas.sampled);
  const ProductTimeEstimate bnd = estimate_boundaries_time(sweep, threads);
  if (bnd.sampled > 0)
    std::printf("  expected boundaries time: about %s on %d idle cores, %s at the current load (from %zu sampled rows)\n",
                format_duration(bnd.idle_seconds).c_str(), bnd.threads, format_duration(bnd.seconds).c_str(), bnd.sampled);
  return 0;
}

int cmd_status(const std::string& path) {
  const FileStatus s = read_status(path);
  const std::string kind = s.command == "fixedpoints"  ? "stability atlas of sweep"
                           : s.command == "boundaries" ? "stability boundaries of sweep"
                                                       : "sweep";
  if (s.shard.sharded()) {  // a shard: its own chunks
    const std::string resume = "slipsweep " + s.command + " SWEEP --shard " + s.shard.text() + " --resume";
    const std::string state = s.complete                             ? "complete"
                              : s.shard_units_done == s.shard_units ? "all chunks done, not yet renamed (" + resume + ")"
                                                                    : "incomplete (resume with " + resume + ")";
    std::printf("%s: %s '%s', shard %s: %zu of its %zu chunks done (%zu of %zu cells, %.1f%%), %s\n", path.c_str(),
                kind.c_str(), s.sweep_name.c_str(), s.shard.text().c_str(), s.shard_units_done, s.shard_units,
                s.shard_cells_done,
                s.shard_cells, s.shard_cells ? 100.0 * double(s.shard_cells_done) / double(s.shard_cells) : 100.0,
                state.c_str());
    return 0;
  }
  std::printf("%s: %s '%s', %zu of %zu cells done (%.1f%%), %zu of %zu chunks, %s\n", path.c_str(), kind.c_str(),
              s.sweep_name.c_str(), s.cells_done, s.cells_total,
              s.cells_total ? 100.0 * double(s.cells_done) / double(s.cells_total) : 100.0, s.units_done,
              s.units_total,
              s.complete ? "complete"
                         : ("incomplete (resume with slipsweep " + s.command + " SWEEP --resume)").c_str());
  return 0;
}

std::string format_number(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%.12g", v);
  return text;
}

/// The cell that --at names. Each value must lie within half a grid step of its axis's range
/// (half the step between the two lowest, or the two highest, values); an axis with a single
/// value takes only that value (to 1e-9 relative). The nearest grid point is taken and, when
/// it differs from the values given, printed: "--at k=20000 -> k=20079.3650794 (cell 1040)".
/// A value given in another input form of an axis's parameter (alpha0_deg=68 for a
/// gamma_td_deg axis, gamma_td=0.384 for alpha0_deg, ...) as the axis's own coordinate; pairs
/// that name an axis, or no parameter, are returned unchanged. Forms that depend on the cell
/// (speed <-> energy) cannot be converted: InputError naming both.
std::pair<std::string, double> in_axis_form(const Sweep& sweep, const std::pair<std::string, double>& item) {
  const auto& [name, v] = item;
  if (std::any_of(sweep.axes.begin(), sweep.axes.end(), [&](const Axis& a) { return a.name == name; })) return item;
  const ParamForm* form = find_param_form(name);
  if (form == nullptr) return item;
  const auto axis = std::find_if(sweep.axes.begin(), sweep.axes.end(), [&](const Axis& a) { return a.param == form->param; });
  if (axis == sweep.axes.end()) return item;
  if (form->conversion != Conversion::affine || axis->conversion != Conversion::affine)
    throw InputError("--at " + name + ": the sweep's axis for this parameter is " + axis->name +
                     ", which depends on the cell's other parameters: give " + axis->name + "=VALUE");
  const double si = form_to_si(*form, v);
  return {axis->name, (si - axis->offset) / axis->to_si};
}

std::size_t resolve_at(const Sweep& sweep, const std::string& text) {
  auto at = parse_at(text);
  for (auto& item : at) {
    const auto converted = in_axis_form(sweep, item);
    if (converted.first != item.first)
      std::printf("--at %s=%s is %s=%s\n", item.first.c_str(), format_number(item.second).c_str(),
                  converted.first.c_str(), format_number(converted.second).c_str());
    item = converted;
  }
  for (std::size_t i = 0; i < at.size(); ++i) {
    const auto& [name, v] = at[i];
    for (std::size_t j = 0; j < i; ++j)
      if (at[j].first == name) throw InputError("--at " + name + ": given twice");
    const auto axis = std::find_if(sweep.axes.begin(), sweep.axes.end(), [&](const Axis& a) { return a.name == name; });
    if (axis == sweep.axes.end()) continue;  // nearest_cell names the unknown axis
    std::vector<double> sorted = axis->values;
    std::sort(sorted.begin(), sorted.end());
    const std::size_t n = sorted.size();
    const std::string given = "--at " + name + "=" + format_number(v);
    if (n == 1) {
      if (std::abs(v - sorted[0]) > 1e-9 * std::abs(sorted[0]))
        throw InputError(given + ": the axis " + name + " has the single value " + format_number(sorted[0]));
      continue;
    }
    const double below = 0.5 * (sorted[1] - sorted[0]), above = 0.5 * (sorted[n - 1] - sorted[n - 2]);
    if (v < sorted[0] - below || v > sorted[n - 1] + above)
      throw InputError(given + ": outside the axis " + name + ", whose " + std::to_string(n) + " values run from " +
                       format_number(sorted[0]) + " to " + format_number(sorted[n - 1]) + " " + axis->units +
                       " (values within half a grid step of that range are taken)");
  }
  const std::size_t cell = sweep.nearest_cell(at);
  // The grid values of the cell.
  const std::vector<std::size_t> index = sweep.unravel(cell);
  std::vector<double> value(sweep.axes.size());
  for (std::size_t i = 0; i < sweep.axes.size(); ++i) value[i] = sweep.axes[i].values[index[i]];
  std::string given, taken;
  bool snapped = false;
  for (const auto& [name, v] : at) {
    const std::size_t i = std::size_t(
        std::find_if(sweep.axes.begin(), sweep.axes.end(), [&](const Axis& a) { return a.name == name; }) -
        sweep.axes.begin());
    snapped = snapped || value[i] != v;
    given += (given.empty() ? "" : ",") + name + "=" + format_number(v);
    taken += (taken.empty() ? "" : ",") + name + "=" + format_number(value[i]);
  }
  if (snapped) std::printf("--at %s -> %s (cell %zu)\n", given.c_str(), taken.c_str(), cell);
  return cell;
}

/// The default atlas path: the sweep's output with "_fixedpoints" before ".h5".
std::string product_path(const std::string& output, const std::string& suffix) {
  const std::string ext = ".h5";
  if (output.size() > ext.size() && output.compare(output.size() - ext.size(), ext.size(), ext) == 0)
    return output.substr(0, output.size() - ext.size()) + suffix + ext;
  return output + suffix + ext;
}
std::string atlas_path(const std::string& output) { return product_path(output, "_fixedpoints"); }
std::string boundaries_path(const std::string& output) { return product_path(output, "_boundaries"); }

/// slipsweep merge: `files` = OUT.h5 SHARD..., or --sweep SWEEP --shards N [-o OUT] [--fixedpoints].
int cmd_merge(const std::vector<std::string>& files, const std::string& sweep_path, std::size_t shards,
              std::string out, bool force, bool atlas, bool boundaries) {
  MergeOptions options;
  options.force = force;
  options.sweep_path = sweep_path;
  if (atlas && boundaries) throw InputError("merge: give --fixedpoints or --boundaries, not both");
  if (atlas) options.command = "fixedpoints";
  if (boundaries) options.command = "boundaries";
  MergeReport report;
  if (!sweep_path.empty()) {
    if (!files.empty())
      throw InputError("merge: give either OUT.h5 SHARD... or --sweep SWEEP --shards N, not both ('" + files[0] + "')");
    if (shards == 0) throw InputError("merge --sweep " + sweep_path + ": --shards N is required (N >= 1)");
    const Sweep sweep = load_sweep(sweep_path);
    if (out.empty()) out = atlas ? atlas_path(sweep.output) : boundaries ? boundaries_path(sweep.output) : sweep.output;
    report = merge_sweep_shards(out, sweep, shards, options);
  } else {
    if (shards != 0 || !out.empty()) throw InputError("merge: --shards and -o go with --sweep SWEEP");
    if (files.size() < 2) throw InputError("merge: expected OUT.h5 SHARD... (the merged file, then every shard file)");
    out = files[0];
    report = merge_shards(out, {files.begin() + 1, files.end()}, nullptr, options);
  }
  const double s = report.seconds > 0 ? report.seconds : 1e-9;
  std::printf("%s: merged %zu shards (%zu chunks, %llu cells, %.1f MB) in %.3g s: %.3g cells/s, %.3g MB/s written\n",
              out.c_str(), report.shards, report.units, static_cast<unsigned long long>(report.cells),
              double(report.bytes_written) / 1e6, report.seconds, double(report.cells) / s,
              double(report.bytes_written) / 1e6 / s);
  return 0;
}

int cmd_trace(const std::string& sweep_path, const std::string& at, const std::string& out, const TraceOptions& options,
              bool force) {
  const Sweep sweep = load(sweep_path);
  refuse_overwriting_input(out, sweep_path);
  const std::size_t cell = resolve_at(sweep, at);
  const SeriesOutput output(out, force);  // claimed before the work
  const Trace trace = trace_run(sweep.cell_params(cell), sweep.options, options);
  std::vector<Column> cols;
  if (options.samples) {
    cols = {{"t", "s", "time since the start apex", {}},
            {"x", "m", "body forward position", {}},
            {"y", "m", "body height", {}},
            {"vx", "m s-1", "forward velocity", {}},
            {"vy", "m s-1", "vertical velocity", {}},
            {"phase", "1", "0 flight, 1 stance", {}},
            {"leg_length", "m", "leg length", {}},
            {"grf_x", "N", "horizontal ground reaction force", {}},
            {"grf_y", "N", "vertical ground reaction force", {}},
            {"foot_x", "m", "foot position in stance (NaN in flight)", {}}};
    for (Column& c : cols) c.values.reserve(trace.samples.size());
    for (const TraceSample& s : trace.samples) {
      const double row[] = {s.t, s.x, s.y, s.vx, s.vy, double(s.phase), s.leg_length, s.grf_x, s.grf_y, s.foot_x};
      for (std::size_t c = 0; c < cols.size(); ++c) cols[c].values.push_back(row[c]);
    }
  } else {
    cols = {{"stride", "1", "stride that ends at this apex (0: the start apex)", {}},
            {"t", "s", "time since the start apex", {}},
            {"x", "m", "body forward position", {}},
            {"apex_height", "m", "apex height", {}},
            {"apex_speed", "m s-1", "forward speed at the apex", {}},
            {"energy", "J", "mechanical energy m g y + m vx^2/2 at the apex", {}}};
    for (const ApexRecord& a : trace.apexes) {
      const double row[] = {double(a.index), a.t, a.x, a.height, a.speed, a.energy};
      for (std::size_t c = 0; c < cols.size(); ++c) cols[c].values.push_back(row[c]);
    }
  }
  const std::string where = describe_cell(sweep, cell);
  const std::string_view outcome = kOutcomeNames[std::size_t(trace.result.outcome)];
  const std::string_view reason = kReasonNames[std::size_t(trace.result.reason)];
  std::vector<Attribute> attrs = param_attributes(trace.params);
  attrs.push_back({"kind", 0, options.samples ? "slipsweep trace" : "slipsweep apex trace"});
  attrs.push_back({"cell", 0, where});
  attrs.push_back({"outcome", 0, std::string(outcome)});
  attrs.push_back({"reason", 0, std::string(reason)});
  attrs.push_back({"strides", double(trace.result.strides), ""});
  attrs.push_back({"strides_recorded", double(trace.strides_recorded), ""});
  write_series(output, cols, attrs);
  const std::size_t rows = options.samples ? trace.samples.size() : trace.apexes.size();
  std::string recorded;
  if (trace.strides_recorded < trace.result.strides)
    recorded = "; the first " + std::to_string(trace.strides_recorded) + " strides recorded";
  std::printf("%s: %zu %s of the run at %s (%s, %s after %u strides%s)\n", out.c_str(), rows,
              options.samples ? "samples" : "apexes", where.c_str(), outcome.data(), reason.data(),
              trace.result.strides, recorded.c_str());
  return 0;
}

int cmd_returnmap(const std::string& sweep_path, const std::string& at, const std::string& out, std::size_t samples,
                  bool force) {
  const Sweep sweep = load(sweep_path);
  if (samples < 2) throw InputError("--samples " + std::to_string(samples) + ": must be >= 2");
  refuse_overwriting_input(out, sweep_path);
  const std::size_t cell = resolve_at(sweep, at);
  const SeriesOutput output(out, force);  // claimed before the work
  const ModelParams p = sweep.cell_params(cell);
  // The curve: the height map at the cell's energy, feasible samples only (NaN where the stride
  // does not lift off or its next apex is no valid start); the fixed points and multipliers
  // come from the atlas's finder, on the map that governs the cell (1-D P_E or 2-D P).
  const ApexMap map(p, sweep.options);
  const FixedPointResult fps = find_fixed_points(p, sweep.options, sweep.fixed_points);
  const double lo = map.y_touchdown(), hi = p.energy / (p.m * p.g);
  std::vector<double> y_in, y_out, v_out;
  std::uint64_t steps = 0;
  for (std::size_t i = 0; i < samples; ++i) {
    const double y = lo + (hi - lo) * (double(i) + 0.5) / double(samples);
    Apex next{std::nan(""), std::nan("")};
    if (!map.stride_at_energy(y, next, steps)) next = {std::nan(""), std::nan("")};
    y_in.push_back(y), y_out.push_back(next.height), v_out.push_back(next.speed);
  }
  std::vector<Column> cols{{"apex_height_in", "m", "apex height y_i", y_in},
                           {"apex_height_out", "m", "next apex height y_i+1 (NaN: no feasible stride)", y_out},
                           {"apex_speed_out", "m s-1", "forward speed at the next apex", v_out}};
  const std::string which = fps.two_dimensional
                                ? "2-D map P(y, vx): the curve is its height at the cell's start energy, not a closed map"
                                : "1-D map P_E(y) at the cell's energy";
  std::vector<Attribute> attrs = param_attributes(p);
  attrs.push_back({"kind", 0, "slipsweep returnmap"});
  attrs.push_back({"cell", 0, describe_cell(sweep, cell)});
  attrs.push_back({"y_touchdown", lo, ""});
  attrs.push_back({"y_max", hi, ""});
  attrs.push_back({"map", 0, which});
  attrs.push_back({"map_dimension", fps.two_dimensional ? 2.0 : 1.0, ""});
  attrs.push_back({"fixed_point_count", double(fps.points.size()), ""});
  std::printf("%s: return map at %s, %zu apex heights in (%.6g, %.6g) m; %s\n", out.c_str(),
              describe_cell(sweep, cell).c_str(), samples, lo, hi, which.c_str());
  for (std::size_t i = 0; i < fps.points.size(); ++i) {
    const FixedPoint& fp = fps.points[i];
    const std::string key = "fixed_point_" + std::to_string(i) + "_";
    attrs.push_back({key + "apex_height", fp.apex_height, ""});
    attrs.push_back({key + "apex_speed", fp.apex_speed, ""});
    attrs.push_back({key + "multiplier_real", fp.multiplier[0].real(), ""});
    attrs.push_back({key + "multiplier_imag", fp.multiplier[0].imag(), ""});
    attrs.push_back({key + "multiplier2_real", fp.multiplier[1].real(), ""});
    attrs.push_back({key + "multiplier2_imag", fp.multiplier[1].imag(), ""});
    attrs.push_back({key + "spectral_radius", fp.spectral_radius, ""});
    attrs.push_back({key + "stable", fp.stable ? 1.0 : 0.0, ""});
    std::printf("  fixed point %zu: y* = %.9f m, vx* = %.9f m/s, multiplier%s %.6g%+.6gi", i, fp.apex_height,
                fp.apex_speed, fps.two_dimensional ? "s" : "", fp.multiplier[0].real(), fp.multiplier[0].imag());
    if (fps.two_dimensional) std::printf(", %.6g%+.6gi", fp.multiplier[1].real(), fp.multiplier[1].imag());
    std::printf(" (spectral radius %.6g: %s)\n", fp.spectral_radius, fp.stable ? "stable" : "unstable");
  }
  if (fps.points.empty()) std::printf("  no fixed point\n");
  write_series(output, cols, attrs);
  return 0;
}

/// Stability boundaries along the sweep's last axis (boundaries.hpp), written to `out` (CSV or
/// HDF5 by extension; default: the sweep's output with _boundaries.h5 for .h5). An HDF5 output
/// is a result file of the registered kind: --shard, --resume and merge as for fixedpoints.
int cmd_boundaries(const std::string& sweep_path, std::string out, int threads, bool quiet, bool force, bool resume,
                   double checkpoint_seconds, unsigned grace_seconds, const std::string& shard_text) {
  const ShardSpec shard = shard_text.empty() ? ShardSpec{} : parse_shard(shard_text, std::getenv);
  const Sweep sweep = load(sweep_path);
  if (out.empty()) out = boundaries_path(sweep.output);
  const bool csv = out.ends_with(".csv");
  if (!csv && !out.ends_with(".h5") && !out.ends_with(".hdf5"))
    throw InputError("-o " + out + ": unknown extension (use .h5, .hdf5 or .csv)");
  if (csv && (shard.sharded() || resume))
    throw InputError("boundaries: --shard and --resume write an HDF5 result file, not " + out);
  BoundaryResult r;
  if (csv) {
    refuse_overwriting_input(out, sweep_path);
    const SeriesOutput output(out, force);  // claimed before the work
    r = find_boundaries(sweep, {threads, quiet});
    write_boundaries(output, r, sweep.normalized_json);
  } else {
    const BoundarySetup setup = boundaries_setup(sweep);
    const std::string again = "-o " + out + (shard.sharded() ? " --shard " + shard.text() : std::string()) + set_args();
    if (shard.sharded()) out = shard_path(out, shard);
    refuse_overwriting_input(out, sweep_path);
    install_signal_handlers(sweep_path, out, again, grace_seconds, "boundaries");
    ResultFile file = resume ? ResultFile::resume(out, setup.rows, shard, setup.schema)
                             : ResultFile::create(out, setup.rows, force, 1, shard, setup.schema);
    RunnerOptions options;
    options.threads = threads, options.quiet = quiet, options.checkpoint_seconds = checkpoint_seconds;
    options.stop = &g_signal;
    std::vector<std::pair<std::size_t, RowBoundaries>> session;
    const SweepSummary run = run_boundaries(setup, file, options, session);
    if (run.low_disk || run.interrupted) {
      const FileStatus st = own_status(out + ".partial");
      std::fprintf(stderr, "slipsweep: %s: %zu of %zu rows are on disk in %s.partial\nresume with: slipsweep "
                   "boundaries %s %s --resume\n", run.low_disk ? "failed: the disk is nearly full" : "interrupted",
                   st.cells_done, st.cells_total, out.c_str(), sweep_path.c_str(), again.c_str());
      return run.low_disk ? 1 : 128 + g_signal.load();
    }
    file.finish_records();
    r = boundary_report(setup, std::move(session), threads);
  }
  std::size_t count = 0;
  for (const RowBoundaries& row : r.rows) count += row.boundaries.size();
  std::printf("%s: wrote %s (%zu boundaries in %zu rows%s)\n", sweep.name.c_str(), out.c_str(), count, r.rows.size(),
              csv ? "" : " computed now");
  for (std::size_t i = 0; i < r.rows.size(); ++i) std::printf("%s\n", describe_row(r, i).c_str());
  for (const ExistenceLimit& e : r.existence) std::printf("%s\n", describe_limit(r, e).c_str());
  return 0;
}

int cmd_fixedpoints(const std::string& sweep_path, std::string out, int threads, bool quiet, bool force, bool resume,
                    double checkpoint_seconds, unsigned grace_seconds, const std::string& shard_text) {
  // --shard I/N (or slurm): the shard's chunks into OUT.shard-I-of-N.h5, as for run.
  const ShardSpec shard = shard_text.empty() ? ShardSpec{} : parse_shard(shard_text, std::getenv);
  const Sweep sweep = load(sweep_path);
  if (out.empty()) out = atlas_path(sweep.output);
  const AtlasSetup atlas = atlas_setup(sweep);
  const Sweep& grid = atlas.grid;
  // The -o (and --shard) arguments that continue this run; `out` becomes the file it writes.
  const std::string again =
      "-o " + out + (shard.sharded() ? " --shard " + shard.text() : std::string()) + set_args();
  if (shard.sharded()) out = shard_path(out, shard);
  refuse_overwriting_input(out, sweep_path);
  if (!resume) check_output_fits(grid, out, atlas.schema.bytes_per_cell());
  install_signal_handlers(sweep_path, out, again, grace_seconds, "fixedpoints");
  ResultFile file = resume ? ResultFile::resume(out, grid, shard, atlas.schema)
                           : ResultFile::create(out, grid, force, 0, shard, atlas.schema);
  if (atlas.dropped && !resume)
    std::fprintf(stderr, "slipsweep: note: the apex_height axis is dropped: the start apex does not change the apex "
                         "map (its first value, %g m, only seeds the 2-D search)\n", grid.base.apex_height);
  if (resume && file.units_rejected() > 0)
    std::fprintf(stderr, "slipsweep: %zu chunks of %s.partial failed verification and will be recomputed\n",
                 file.units_rejected(), out.c_str());
  const std::string keep = "; the chunks of earlier checkpoints stay in " + out +
                           ".partial unless the failed write damaged it: resume with slipsweep fixedpoints " +
                           sweep_path + " " + again + " --resume";
  SweepSummary run;
  AtlasSummary session;
  try {
    RunnerOptions options;
    options.threads = threads;
    options.quiet = quiet;
    options.checkpoint_seconds = checkpoint_seconds;
    options.stop = &g_signal;
    run = run_atlas(grid, file, options, session);
  } catch (const InputError&) {
    throw;
  } catch (const std::bad_alloc&) {
    throw RuntimeError("out of memory during the atlas" + keep);
  } catch (const std::exception& e) {
    throw RuntimeError(std::string(e.what()) + keep);
  }
  if (run.low_disk || run.interrupted) {
    const FileStatus status = own_status(out + ".partial");
    if (run.low_disk)
      std::fprintf(stderr,
                   "slipsweep: failed: the disk holding %s is nearly full (%llu MiB free): stopped at a checkpoint "
                   "with %zu of %zu cells in %s.partial; free space, then resume with: slipsweep fixedpoints %s %s "
                   "--resume\n",
                   out.c_str(), static_cast<unsigned long long>(file.free_bytes() >> 20), status.cells_done,
                   status.cells_total, out.c_str(), sweep_path.c_str(), again.c_str());
    else
      std::fprintf(stderr,
                   "slipsweep: interrupted by signal %d: %zu of %zu cells are on disk in %s.partial\n"
                   "resume with: slipsweep fixedpoints %s %s --resume\n",
                   g_signal.load(), status.cells_done, status.cells_total, out.c_str(), sweep_path.c_str(),
                   again.c_str());
    return run.low_disk ? 1 : 128 + g_signal.load();
  }
  const std::unique_ptr<RecordSummary> totals = file.finish_records();
  const double wall = run.wall_seconds > 0 ? run.wall_seconds : 1e-9;
  const AtlasSummary& now = session;
  std::printf("%s: wrote %s\n%llu cells computed in %.3g s: %.4g cells/s, %.4g RK4 steps/s\n", sweep.name.c_str(),
              out.c_str(), (unsigned long long)now.cells, run.wall_seconds, double(now.cells) / wall,
              double(now.rk4_steps) / wall);
  // The whole file (a shard: its own cells only; the merge writes the totals).
  const auto* whole = dynamic_cast<const AtlasTotals*>(totals.get());
  const AtlasSummary& s = whole != nullptr ? whole->totals : now;
  if (run.cells_before > 0 && whole != nullptr)
    std::printf("the file has %llu cells: %llu from this session, %llu from earlier ones\n",
                (unsigned long long)s.cells, (unsigned long long)now.cells, (unsigned long long)run.cells_before);
  std::printf("  with a stable fixed point: %llu\n  only unstable fixed points: %llu\n  no fixed point: %llu\n"
              "  (1-D map P_E: %llu cells, 2-D map P(y, vx): %llu cells)%s\n",
              (unsigned long long)s.stable, (unsigned long long)s.only_unstable, (unsigned long long)s.none,
              (unsigned long long)s.map_1d, (unsigned long long)s.map_2d,
              whole == nullptr ? " in this session's cells of the shard" : "");
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  g_main_start = std::chrono::steady_clock::now();
  {
    timespec cpu{};
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &cpu);
    g_cpu_before_main = double(cpu.tv_sec) + 1e-9 * double(cpu.tv_nsec);
  }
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

  std::string sweep_path, out, engine = "batch", at, file;
  int threads = 0;
  bool quiet = false, force = false, resume = false, verbose = false;
  double checkpoint_seconds = 5.0;
  unsigned grace_seconds = 20;
  TraceOptions trace_options;
  bool apexes = false;
  std::size_t samples = 400;
  std::string shard_text;                // run --shard
  std::vector<std::string> merge_files;  // merge OUT.h5 SHARD...
  std::size_t merge_shard_count = 0;     // merge --shards N
  bool merge_atlas = false;              // merge --fixedpoints
  bool merge_boundaries = false;         // merge --boundaries
  BenchOptions bench;

  auto* run = app.add_subcommand("run", "Run a sweep and write its HDF5 basin maps");
  run->add_option("sweep", sweep_path, "Sweep JSON file")->required();
  run->add_option("-o,--output", out,
                  "Output HDF5 file (default: the sweep's \"output\"); missing directories are created");
  // The options of the commands that stream a result file (run, fixedpoints).
  const auto add_streaming_options = [&](CLI::App* cmd, const std::string& merge_command) {
    cmd->add_option("--threads", threads, "OpenMP threads (default: all cores)")->check(bounded(1, max_threads(), true));
    cmd->add_flag("--quiet", quiet, "No progress line");
    cmd->add_flag("--force", force, "Overwrite an existing output (or an interrupted .partial)");
    cmd->add_flag("--resume", resume, "Continue an interrupted run from OUT.partial");
    cmd->add_option("--checkpoint-seconds", checkpoint_seconds,
                    "Flush finished chunks to disk at least this often (default 5; 1e-9 .. 86400)")
        ->check(bounded(1e-9, 86400));
    cmd->add_option("--grace-seconds", grace_seconds,
                    "After a first SIGINT/SIGTERM, wait at most this long for the chunks in flight, then stop at "
                    "once (default 20; 0: no limit). A second signal always stops at once")
        ->check(bounded(0, 86400, true));
    cmd->get_option("--force")->excludes("--resume");
    cmd->add_option("--shard", shard_text,
                    "Compute only shard I of N (I/N, 0 <= I < N) into OUT.shard-I-of-N.h5, or 'slurm': I and N "
                    "from the Slurm job array; then " + merge_command);
  };
  add_streaming_options(run, "slipsweep merge");
  run->add_flag("--verbose", verbose, "After the run, the wall time of each of its phases");
  run->add_option("--engine", engine, "batch (SIMD, default) or scalar (the reference)")
      ->check(CLI::IsMember({"batch", "scalar"}));

  auto* merge = app.add_subcommand("merge", "Join the shards of a sweep (run --shard I/N) into its result file");
  merge->add_option("files", merge_files, "OUT.h5 SHARD...: the merged file, then every shard file");
  merge->add_option("--sweep", sweep_path, "The sweep: merge OUT.shard-I-of-N.h5 for I = 0 .. N-1");
  merge->add_option("--shards", merge_shard_count, "N, the shard count (with --sweep)")
      ->check(bounded(1, double(kMaxShards), true));
  merge->add_option("-o,--output", out, "Merged file (with --sweep; default: the sweep's \"output\")");
  merge->add_flag("--force", force, "Overwrite an existing merged file");
  merge->add_flag("--fixedpoints", merge_atlas,
                  "The shards are of a stability atlas (fixedpoints --shard I/N): with --sweep, the default output "
                  "is the atlas's (the sweep's output with _fixedpoints before .h5); the kind is also read from the "
                  "shard files");
  merge->add_flag("--boundaries", merge_boundaries,
                  "The shards are of stability boundaries (boundaries --shard I/N): with --sweep, the default output "
                  "is the sweep's output with _boundaries before .h5");

  auto* validate = app.add_subcommand("validate", "Check a sweep file; print grid size, output size, run time");
  validate->add_option("sweep", sweep_path, "Sweep JSON file")->required();
  validate->add_option("--threads", threads, "Threads the run-time estimate is for (default: all cores)")
      ->check(bounded(1, max_threads(), true));

  auto* status = app.add_subcommand("status", "Print the progress of a result file (complete or .partial)");
  status->add_option("file", file, "Result HDF5 file")->required();

  auto* trace = app.add_subcommand("trace", "Write one run's time series (HDF5 or CSV by extension)");
  trace->add_option("sweep", sweep_path, "Sweep JSON file")->required();
  trace->add_option("--at", at, "Grid point, e.g. k=20000,gamma_td_deg=22: the nearest cell, printed when it differs; a value more "
                  "than half a grid step outside an axis is an error; axes with one value may be left out");
  trace->add_option("-o,--output", out, "Output .h5 or .csv")->required();
  trace->add_option("--flight-dt", trace_options.flight_dt,
                    "Flight sampling interval [s] (default 2e-3; at most 1e6 samples per flight)")
      ->check(bounded(1e-9, 1e3));
  trace->add_option("--strides", trace_options.strides,
                    "Record only the first N strides; the run still goes to its end, so outcome, reason and strides "
                    "are the cell's own (default: record all)")
      ->check(bounded(0, 1e9, true));
  trace->add_flag("--force", force, "Overwrite an existing output");
  trace->add_flag("--apexes", apexes,
                  "Write one row per apex (stride, t, x, apex_height, apex_speed, energy) instead of the time "
                  "series (cheap for long runs; full traces stop at 5e6 samples)");

  auto* returnmap = app.add_subcommand(
      "returnmap", "Sample the apex return map of one grid point and find its fixed points (as fixedpoints does)");
  returnmap->add_option("sweep", sweep_path, "Sweep JSON file")->required();
  returnmap->add_option("--at", at, "Grid point, e.g. k=20000,gamma_td_deg=22: the nearest cell, printed when it differs; a value more "
                  "than half a grid step outside an axis is an error; axes with one value may be left out");
  returnmap->add_option("-o,--output", out, "Output .h5 or .csv")->required();
  returnmap->add_flag("--force", force, "Overwrite an existing output");
  returnmap->add_option("--samples", samples, "Apex heights sampled (default 400; 2 .. 1e6)")
      ->check(bounded(2, 1e6, true));

  auto* fixedpoints = app.add_subcommand(
      "fixedpoints", "Find every fixed point of the apex map and its multipliers over a sweep's grid (stability atlas)");
  fixedpoints->add_option("sweep", sweep_path, "Sweep JSON file")->required();
  fixedpoints->add_option("-o,--output", out, "Output HDF5 file (default: the sweep's output with _fixedpoints before .h5)");
  add_streaming_options(fixedpoints, "slipsweep merge --fixedpoints");

  auto* boundaries = app.add_subcommand(
      "boundaries", "Locate flip, fold and graze boundaries of the stable fixed points along the sweep's last axis");
  boundaries->add_option("sweep", sweep_path, "Sweep JSON file")->required();
  boundaries->add_option("-o,--output", out,
                         "Output .h5 (a result file: --shard, --resume) or .csv (default: the sweep's output with "
                         "_boundaries before .h5)");
  add_streaming_options(boundaries, "slipsweep merge --boundaries");

  auto* benchcmd = app.add_subcommand("bench", "Throughput benchmark: kernel ceiling, scalar vs batch, threads");
  benchcmd->add_option("--sweep", bench.sweep_path,
                       "Workload (default: sweeps/bench.json of the source tree the binary was built from)");
  benchcmd->add_option("--json", bench.json_path, "Also write the results as JSON here");
  benchcmd->add_option("--threads", bench.threads, "Threads for the parallel runs (default: all cores)")
      ->check(bounded(1, max_threads(), true));

  // --set on every command that reads a sweep.
  for (CLI::App* cmd : {run, validate, trace, returnmap, fixedpoints, boundaries})
    cmd->add_option("--set", g_set_text,
                    "Fixed model parameters instead of the file's, e.g. speed=6,k=2e4 (any input form of a "
                    "parameter; not an axis)");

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

  // The command, its refusals (exit 2) and its failures (exit 1).
  const auto dispatch = [&]() -> int {
    try {
      if (!g_set_text.empty()) g_overrides = parse_assignments(g_set_text, "--set");
      if (*run)
        return cmd_run(sweep_path, out, threads, quiet, force, resume, engine, checkpoint_seconds, grace_seconds,
                       shard_text, verbose);
      if (*merge)
        return cmd_merge(merge_files, sweep_path, merge_shard_count, out, force, merge_atlas, merge_boundaries);
      if (*validate) return cmd_validate(sweep_path, threads);
      if (*status) return cmd_status(file);
      if (*trace) {
        trace_options.samples = !apexes;
        return cmd_trace(sweep_path, at, out, trace_options, force);
      }
      if (*returnmap) return cmd_returnmap(sweep_path, at, out, samples, force);
      if (*fixedpoints)
        return cmd_fixedpoints(sweep_path, out, threads, quiet, force, resume, checkpoint_seconds, grace_seconds,
                               shard_text);
      if (*boundaries)
        return cmd_boundaries(sweep_path, out, threads, quiet, force, resume, checkpoint_seconds, grace_seconds,
                              shard_text);
      if (*benchcmd) return run_bench(bench);
    } catch (const InputError& e) {
      std::cerr << "slipsweep: error: " << e.what() << "\n";
      return 2;
    } catch (const std::exception& e) {
      std::cerr << "slipsweep: failed: " << e.what() << "\n";
      return 1;
    }
    return 0;
  };
  const int code = dispatch();
  // A command that stopped early (a full disk, a signal, a failed write) may leave a file that
  // HDF5 failed to close: its exit handler would close it again, and can crash. Every file of
  // ours is closed or abandoned by now, so leave without it.
  std::fflush(stdout);
  std::fflush(stderr);
  if (code != 0) std::_Exit(code);
  return 0;
}
