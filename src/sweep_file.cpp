/// @file sweep_file.cpp
/// Reading a sweep file within a size bound, and the output size checks of a sweep.

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include "slipsweep/fields.hpp"
#include "slipsweep/sweep.hpp"
#include "json_reader.hpp"
#include "sweep_checks.hpp"

namespace slipsweep {
namespace {

std::string gigabytes(std::uint64_t bytes) {
  const double gb = static_cast<double>(bytes) / 1e9;
  char buf[32];
  std::snprintf(buf, sizeof buf, gb < 1000 ? "%.3g" : "%.0f", gb);
  return buf;
}

/// Closes a file descriptor at scope exit.
struct Fd {
  int fd;
  ~Fd() {
    if (fd >= 0) ::close(fd);
  }
};

[[noreturn]] void cannot_read(const std::string& path, int err) {
  throw InputError(path + ": cannot read: " + std::strerror(err));
}

std::string too_large(const std::string& path, const std::string& size) {
  return path + ": " + size + ", more than the " + std::to_string(kMaxSweepFileBytes >> 20) +
         " MiB a sweep file may have (a sweep is a few kilobytes of JSON)";
}

}  // namespace

std::string read_sweep_file(const std::string& path) {
  // O_NONBLOCK: opening a FIFO without a writer must not wait for one (it then reads as empty).
  const Fd f{::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_NOCTTY | O_CLOEXEC)};
  if (f.fd < 0) cannot_read(path, errno);
  struct stat st {};
  if (::fstat(f.fd, &st) != 0) cannot_read(path, errno);
  if (S_ISDIR(st.st_mode)) cannot_read(path, EISDIR);
  if (!S_ISREG(st.st_mode) && !S_ISFIFO(st.st_mode))
    throw InputError(path + ": not a regular file or a pipe (" +
                     (S_ISCHR(st.st_mode) ? "a character device" : S_ISBLK(st.st_mode) ? "a block device" : "a socket") +
                     "); a sweep is a JSON file");
  if (S_ISREG(st.st_mode) && static_cast<std::uint64_t>(st.st_size) > kMaxSweepFileBytes)
    throw InputError(too_large(path, std::to_string(st.st_size) + " bytes"));
  // blocking reads from here on (a pipe's writer may still be writing)
  if (const int flags = ::fcntl(f.fd, F_GETFL); flags < 0 || ::fcntl(f.fd, F_SETFL, flags & ~O_NONBLOCK) != 0)
    cannot_read(path, errno);
  // read at most one byte beyond the bound (a file that grows, a pipe)
  std::string text;
  char buf[65536];
  for (;;) {
    const ssize_t n = ::read(f.fd, buf, sizeof buf);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) cannot_read(path, errno);
    if (n == 0) break;
    text.append(buf, static_cast<std::size_t>(n));
    if (text.size() > kMaxSweepFileBytes) throw InputError(too_large(path, "larger"));
  }
  return text;
}

Sweep load_sweep(const std::string& path) { return parse_sweep(read_sweep_file(path), path); }

Sweep load_sweep(const std::string& path, const std::vector<ParamOverride>& overrides) {
  return parse_sweep(read_sweep_file(path), path, overrides);
}

Sweep parse_sweep(const std::string& json_text, const std::string& source, const std::vector<ParamOverride>& overrides,
                  const std::string& option) {
  if (overrides.empty()) return parse_sweep(json_text, source);
  using detail::json;
  const detail::Reader rd{source, {}, 0};
  json root = detail::parse_text(json_text, rd);
  if (!root.is_object() || !root.contains("model") || !root["model"].is_object())
    return parse_sweep(json_text, source);  // its own refusal names what is wrong
  json& model = root["model"];
  for (std::size_t i = 0; i < overrides.size(); ++i) {
    const auto& [name, value] = overrides[i];
    const ParamForm* form = find_param_form(name);
    if (form == nullptr) throw InputError(option + " " + name + ": not a model parameter (docs/model.md lists them)");
    for (std::size_t j = 0; j < i; ++j) {
      const ParamForm* other = find_param_form(overrides[j].first);
      if (other->param == form->param)
        throw InputError(option + " " + name + ": the parameter is already set (as " + overrides[j].first + ")");
    }
    if (root.contains("axes") && root["axes"].is_array())
      for (const json& axis : root["axes"])
        if (axis.is_object() && axis.contains("param") && axis["param"].is_string())
          if (const ParamForm* a = find_param_form(axis["param"].get<std::string>()); a && a->param == form->param)
            throw InputError(option + " " + name + ": the sweep has an axis of this parameter (" +
                             axis["param"].get<std::string>() + "); " + option + " changes fixed parameters only");
    // Replace the parameter in whatever form the file gives it.
    for (auto it = model.begin(); it != model.end();) {
      const ParamForm* f = find_param_form(it.key());
      if (f && f->param == form->param) it = model.erase(it);
      else ++it;
    }
    // As a file would hold it: a whole number as a JSON integer (the stored sweep is the same).
    if (value == std::floor(value) && std::abs(value) < 9.0e15) model[name] = static_cast<std::int64_t>(value);
    else model[name] = value;
  }
  return parse_sweep(root.dump(), source);
}

std::vector<ParamOverride> parse_assignments(const std::string& text, const std::string& option) {
  std::vector<ParamOverride> out;
  std::size_t start = 0;
  while (start <= text.size()) {
    const std::size_t comma = std::min(text.find(',', start), text.size());
    const std::string item = text.substr(start, comma - start);
    const std::size_t eq = item.find('=');
    if (eq == std::string::npos || eq == 0) throw InputError(option + " '" + item + "': expected NAME=VALUE");
    const std::string value = item.substr(eq + 1);
    char* end = nullptr;
    const double v = std::strtod(value.c_str(), &end);
    if (value.empty() || end != value.c_str() + value.size() || !std::isfinite(v))
      throw InputError(option + " " + item + ": '" + value + "' is not a number");
    out.emplace_back(item.substr(0, eq), v);
    start = comma + 1;
  }
  return out;
}

std::uint64_t output_bytes_per_cell() { return kResultBytesPerCell; }

std::uint64_t estimated_output_bytes(const Sweep& sweep) {
  return static_cast<std::uint64_t>(sweep.cell_count()) * output_bytes_per_cell();
}

void check_output_fits(const Sweep& sweep, const std::string& output_path, std::uint64_t bytes_per_cell) {
  namespace fs = std::filesystem;
  std::vector<std::uint64_t> counts;
  for (const Axis& a : sweep.axes) counts.push_back(a.values.size());
  std::uint64_t cells = 0;
  if (const auto large = detail::grid_too_large(counts, cells)) throw InputError(output_path + ": " + *large);
  const std::uint64_t per_cell = bytes_per_cell > 0 ? bytes_per_cell : output_bytes_per_cell();
  const std::uint64_t need = cells > 0 && per_cell > std::numeric_limits<std::uint64_t>::max() / cells
                                    ? std::numeric_limits<std::uint64_t>::max()
                                    : cells * per_cell;

  // nearest existing parent directory of the output
  std::error_code ec;
  fs::path dir = fs::absolute(output_path, ec).parent_path();
  while (!fs::exists(dir, ec) && dir.has_parent_path() && dir.parent_path() != dir) dir = dir.parent_path();
  const fs::space_info space = fs::space(dir, ec);
  if (ec) throw InputError(output_path + ": cannot check the free space of " + dir.string() + ": " + ec.message());
  // finish() writes the canonical copy while the partial file still exists: room for both.
  if (need > space.available / 2)
    throw InputError(output_path + ": the output needs about " + gigabytes(need) + " GB but only " +
                     gigabytes(space.available) + " GB are free (room for it twice: the partial file and the final copy)");
}

}  // namespace slipsweep
