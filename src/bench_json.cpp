// The JSON form of the benchmark report (`slipsweep bench --json`).
#include <cstdio>
#include <filesystem>
#include <unistd.h>
#include <nlohmann/json.hpp>

#include "bench.hpp"
#include "slipsweep/files.hpp"
#include "slipsweep/output.hpp"

namespace slipsweep {

void write_bench_json(const std::string& path, const BenchReport& r) {
  using nlohmann::json;
  json rows = json::array(), ceilings = json::array();
  for (const BenchRow& row : r.ceilings)
    ceilings.push_back({{"name", row.name}, {"threads", row.threads}, {"seconds", row.seconds},
                        {"rk4_steps", row.steps}, {"rk4_steps_per_s", double(row.steps) / row.seconds}});
  for (const BenchRow& row : r.rows) {
    json j = {{"name", row.name},   {"threads", row.threads},  {"seconds", row.seconds},
              {"runs", row.runs},   {"rk4_steps", row.steps}};
    // runs/s does not apply to the bare kernel (no runs): null there.
    j["runs_per_s"] = row.runs ? json(double(row.runs) / row.seconds) : json(nullptr);
    j["rk4_steps_per_s"] = double(row.steps) / row.seconds;
    rows.push_back(std::move(j));
  }
  const json doc = {{"sweep", r.sweep_path},
                    {"cells", r.cells},
                    {"cpu", r.cpu},
                    {"simd_doubles", r.simd_doubles},
                    {"lanes", r.lanes},
                    {"compiler", r.compiler},
                    {"flags", r.flags},
                    {"rounds", r.rounds},
                    {"rows", rows},
                    {"ceilings", ceilings},
                    {"batch_fraction_of_kernel_all_threads", r.batch_fraction_of_kernel_all},
                    {"batch_fraction_of_sqrt_kernel_all_threads", r.batch_fraction_of_sqrt_kernel},
                    {"batch_fraction_of_kernel", r.batch_fraction_of_kernel},
                    {"batch_speedup_over_scalar", r.batch_speedup_over_scalar},
                    {"batch_thread_scaling", r.batch_thread_scaling},
                    {"scalar_thread_scaling", r.scalar_thread_scaling},
                    {"atlas_cells", r.atlas_cells},
                    {"atlas_fraction_of_batch_1_thread", r.atlas_fraction_of_batch_1},
                    {"atlas_fraction_of_batch", r.atlas_fraction_of_batch},
                    {"identical", r.identical}};
  // Under the output's lock; the temporary created new (never through a link), then renamed
  // over `path` (a report: replaced without --force).
  const OutputLock lock = OutputLock::acquire(path);
  const std::string tmp = path + ".partial";
  remove_stale(tmp);
  // Invalid UTF-8 (e.g. in a CPU name) is replaced, never a throw.
  const std::string text = doc.dump(2, ' ', false, json::error_handler_t::replace) + "\n";
  const int fd = create_new(tmp);
  std::size_t done = 0;
  while (done < text.size()) {
    const ssize_t w = ::write(fd, text.data() + done, text.size() - done);
    if (w <= 0) break;
    done += static_cast<std::size_t>(w);
  }
  std::error_code ec;
  if (::close(fd) != 0 || done != text.size()) {
    std::filesystem::remove(tmp, ec);
    throw RuntimeError(path + ": cannot write the benchmark JSON");
  }
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    const std::string why = ec.message();
    std::filesystem::remove(tmp, ec);
    throw RuntimeError(path + ": cannot write the benchmark JSON: " + why);
  }
}

}  // namespace slipsweep
