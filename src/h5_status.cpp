/// @file h5_status.cpp
/// read_status (output.hpp): the progress of a complete or partial result file of any kind,
/// read without a lock (a running sweep's file shows its last checkpoint).

#include <filesystem>
#include <string>
#include <vector>

#include "h5_result.hpp"
#include "h5_schema.hpp"
#include "h5_util.hpp"
#include "slipsweep/output.hpp"
#include "slipsweep/result_kinds.hpp"

namespace slipsweep {
namespace fs = std::filesystem;

// ---------------------------------------------------------------------------------------------
// Status

FileStatus read_status(const std::string& file) {
  h5::quiet();
  std::error_code ec;
  std::string name = file;
  if (!fs::exists(name, ec)) {
    if (fs::exists(file + ".partial", ec))
      name = file + ".partial";
    else
      throw InputError(file + ": no such result file (nor " + file + ".partial)");
  }
  return h5::with_path(name, [&] {
    // No file lock: `status` may look at a file a running sweep is writing (it sees the last
    // checkpoint).
    h5::Obj fapl = h5::file_access(false);
    hid_t fid = H5Fopen(name.c_str(), H5F_ACC_RDONLY, fapl.get());
    if (fid < 0) {
      const std::string reason = h5::reason();
      // Already open in this process by a ResultFile: HDF5 shares the file only when the access
      // properties match.
      h5::Obj same_as_writer = h5::file_access(true);
      fid = H5Fopen(name.c_str(), H5F_ACC_RDONLY, same_as_writer.get());
      if (fid < 0) throw InputError(name + ": cannot be read (" + reason + ")");
    }
    h5::Obj f(fid, H5Fclose);
    if (!h5::has_attr(f.get(), "sweep") || !h5::has_attr(f.get(), "title"))
      throw InputError(name + ": not a slipsweep result file (no 'sweep' attribute)");
    FileStatus st;
    st.sweep_name = h5::read_attr_string(f.get(), "title");
    // The file's kind, and the grid's shape from the kind's field with one value per cell.
    const ResultKind& kind = result_kind(h5::file_kind(f.get()));
    st.command = kind.command;
    if (st.sweep_name.ends_with(kind.title_suffix))
      st.sweep_name.resize(st.sweep_name.size() - kind.title_suffix.size());
    const std::string& first = kind.cell_field;
    if (!h5::link_exists(f.get(), first.c_str()))
      throw InputError(name + ": not a complete slipsweep result file (no dataset '" + first + "')");
    std::vector<hsize_t> shape;
    {
      h5::Obj ds = h5::open_dataset(f.get(), first);
      shape = h5::dataset_dims(ds.get(), first);
    }
    const h5::Progress progress = h5::read_progress(f.get(), name, shape, nullptr);
    st.cells_total = 1;
    for (hsize_t n : shape) st.cells_total *= static_cast<std::size_t>(n);
    st.units_total = progress.layout.units.size();
    for (std::size_t u = 0; u < progress.done.size(); ++u)
      if (progress.done[u]) {
        ++st.units_done;
        st.cells_done += progress.layout.units[u].end - progress.layout.units[u].begin;
      }
    st.complete = h5::has_attr(f.get(), "complete") && h5::read_attr_u64(f.get(), "complete") == 1;
    st.partial = name != file || name.ends_with(".partial");
    st.shard = h5::read_shard(f.get(), name);
    if (st.shard.sharded()) {
      for (std::size_t u = 0; u < progress.done.size(); ++u) {
        if (!st.shard.owns(u)) continue;
        const std::size_t cells = progress.layout.units[u].end - progress.layout.units[u].begin;
        ++st.shard_units;
        st.shard_cells += cells;
        if (progress.done[u]) ++st.shard_units_done, st.shard_cells_done += cells;
      }
      st.complete = !st.partial && st.shard_units_done == st.shard_units;
    }
    return st;
  });
}

}  // namespace slipsweep
