/// @file h5_series.cpp
/// Series files (traces, return maps): 1-D HDF5 datasets or CSV, written to "<path>.partial"
/// and renamed when complete.
#include <hdf5.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>

#include <unistd.h>

#include "h5_result.hpp"
#include "h5_util.hpp"
#include "slipsweep/files.hpp"
#include "slipsweep/output.hpp"
#include "slipsweep/trace.hpp"

namespace slipsweep {
namespace {

/// A series file: root attributes, then one float64 dataset per column with units and long_name
/// (default HDF5 file properties). Errors keep HDF5's reason (h5_util).
void write_h5(const std::string& tmp, const std::string& path, const std::vector<Column>& columns,
              const std::vector<Attribute>& attrs) {
  h5::quiet();
  h5::with_path(path, [&] {
    const hid_t fid = H5Fcreate(tmp.c_str(), H5F_ACC_EXCL, H5P_DEFAULT, H5P_DEFAULT);  // new: O_EXCL
    if (fid < 0) throw RuntimeError("cannot create the file: " + h5::reason());
    h5::Obj file(fid, H5Fclose);
    for (const Attribute& a : attrs) {
      if (a.text.empty()) h5::write_attr_f64(fid, a.name.c_str(), a.number);
      else h5::write_attr_cstring(fid, a.name.c_str(), a.text);
    }
    for (const Column& c : columns) {
      h5::Obj space = h5::simple_space({static_cast<hsize_t>(c.values.size())});
      h5::Obj ds{h5::check_id(H5Dcreate2(fid, c.name.c_str(), H5T_IEEE_F64LE, space.get(), H5P_DEFAULT, H5P_DEFAULT,
                                         H5P_DEFAULT),
                              "creating dataset '" + c.name + "'"),
                 H5Dclose};
      if (!c.values.empty())
        h5::write_all(ds.get(), H5T_NATIVE_DOUBLE, c.values.data(), "writing dataset '" + c.name + "'");
      h5::write_attr_cstring(ds.get(), "units", c.units);
      h5::write_attr_cstring(ds.get(), "long_name", c.long_name);
    }
    if (file.close() < 0) h5::fail("closing the file");
  });
}

void write_csv(const std::string& tmp, const std::string& path, const std::vector<Column>& columns,
               const std::vector<Attribute>& attrs) {
  const int fd = create_new(tmp);
  std::FILE* f = ::fdopen(fd, "w");
  if (!f) {
    ::close(fd);
    throw RuntimeError(path + ": cannot create the file: " + std::strerror(errno));
  }
  for (const Attribute& a : attrs) {
    if (a.text.empty()) std::fprintf(f, "# %s = %.17g\n", a.name.c_str(), a.number);
    else std::fprintf(f, "# %s = %s\n", a.name.c_str(), a.text.c_str());
  }
  for (std::size_t c = 0; c < columns.size(); ++c) std::fprintf(f, "%s%s", c ? "," : "", columns[c].name.c_str());
  std::fprintf(f, "\n");
  const std::size_t rows = columns.empty() ? 0 : columns[0].values.size();
  for (std::size_t r = 0; r < rows; ++r) {
    for (std::size_t c = 0; c < columns.size(); ++c) std::fprintf(f, "%s%.17g", c ? "," : "", columns[c].values[r]);
    std::fprintf(f, "\n");
  }
  const bool ok = std::ferror(f) == 0;
  if (std::fclose(f) != 0 || !ok) throw RuntimeError(path + ": write failed: " + std::strerror(errno));
}

}  // namespace

void write_series(const SeriesOutput& out, const std::vector<Column>& columns, const std::vector<Attribute>& attrs) {
  const std::string& path = out.path;
  const std::string tmp = path + ".partial";
  remove_stale(tmp);  // a killed command's (we hold the lock), or a link: removed as an entry
  std::error_code ec;
  try {
    if (out.hdf5) write_h5(tmp, path, columns, attrs);
    else write_csv(tmp, path, columns, attrs);
  } catch (...) {
    std::filesystem::remove(tmp, ec);
    throw;
  }
  try {
    h5::publish(tmp, path, out.force);  // without force, never over a file that appeared meanwhile
  } catch (...) {
    std::filesystem::remove(tmp, ec);
    throw;
  }
}

}  // namespace slipsweep
