// Series files (traces, return maps): 1-D HDF5 datasets or CSV. HDF5 code kept here.
#include <hdf5.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "slipsweep/output.hpp"
#include "slipsweep/trace.hpp"

namespace slipsweep {
namespace {

bool ends_with(const std::string& s, const std::string& tail) {
  return s.size() >= tail.size() && s.compare(s.size() - tail.size(), tail.size(), tail) == 0;
}

/// Closes an HDF5 handle at scope exit.
struct H5Handle {
  hid_t id;
  herr_t (*close)(hid_t);
  ~H5Handle() {
    if (id >= 0) close(id);
  }
};

void check(herr_t status, const std::string& what) {
  if (status < 0) throw RuntimeError(what);
}

void write_text_attr(hid_t obj, const std::string& name, const std::string& value, const std::string& path) {
  H5Handle type{H5Tcopy(H5T_C_S1), H5Tclose};
  check(H5Tset_size(type.id, std::max<std::size_t>(value.size(), 1)), path + ": cannot write attribute " + name);
  H5Handle space{H5Screate(H5S_SCALAR), H5Sclose};
  H5Handle attr{H5Acreate2(obj, name.c_str(), type.id, space.id, H5P_DEFAULT, H5P_DEFAULT), H5Aclose};
  check(attr.id, path + ": cannot write attribute " + name);
  check(H5Awrite(attr.id, type.id, value.c_str()), path + ": cannot write attribute " + name);
}

void write_number_attr(hid_t obj, const std::string& name, double value, const std::string& path) {
  H5Handle space{H5Screate(H5S_SCALAR), H5Sclose};
  H5Handle attr{H5Acreate2(obj, name.c_str(), H5T_IEEE_F64LE, space.id, H5P_DEFAULT, H5P_DEFAULT), H5Aclose};
  check(attr.id, path + ": cannot write attribute " + name);
  check(H5Awrite(attr.id, H5T_NATIVE_DOUBLE, &value), path + ": cannot write attribute " + name);
}

void write_h5(const std::string& tmp, const std::string& path, const std::vector<Column>& columns,
              const std::vector<Attribute>& attrs) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  H5Handle file{H5Fcreate(tmp.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), H5Fclose};
  if (file.id < 0) throw RuntimeError(path + ": cannot create the file");
  for (const Attribute& a : attrs) {
    if (a.text.empty()) write_number_attr(file.id, a.name, a.number, path);
    else write_text_attr(file.id, a.name, a.text, path);
  }
  for (const Column& c : columns) {
    const hsize_t n = c.values.size();
    H5Handle space{H5Screate_simple(1, &n, nullptr), H5Sclose};
    H5Handle dset{H5Dcreate2(file.id, c.name.c_str(), H5T_IEEE_F64LE, space.id, H5P_DEFAULT, H5P_DEFAULT,
                             H5P_DEFAULT),
                  H5Dclose};
    check(dset.id, path + ": cannot create dataset " + c.name);
    if (n) check(H5Dwrite(dset.id, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, c.values.data()),
                 path + ": cannot write dataset " + c.name);
    write_text_attr(dset.id, "units", c.units, path);
    write_text_attr(dset.id, "long_name", c.long_name, path);
  }
}

void write_csv(const std::string& tmp, const std::string& path, const std::vector<Column>& columns,
               const std::vector<Attribute>& attrs) {
  std::FILE* f = std::fopen(tmp.c_str(), "w");
  if (!f) throw RuntimeError(path + ": cannot create the file: " + std::strerror(errno));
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

void write_series(const std::string& path, const std::vector<Column>& columns, const std::vector<Attribute>& attrs) {
  const bool h5 = ends_with(path, ".h5") || ends_with(path, ".hdf5");
  if (!h5 && !ends_with(path, ".csv"))
    throw InputError("-o " + path + ": unknown extension (use .h5, .hdf5 or .csv)");
  const std::filesystem::path parent = std::filesystem::path(path).parent_path();
  std::error_code ec;
  if (!parent.empty()) std::filesystem::create_directories(parent, ec);
  const std::string tmp = path + ".partial";
  try {
    if (h5) write_h5(tmp, path, columns, attrs);
    else write_csv(tmp, path, columns, attrs);
  } catch (...) {
    std::filesystem::remove(tmp, ec);
    throw;
  }
  std::filesystem::rename(tmp, path, ec);
  if (ec) throw RuntimeError(path + ": cannot rename the finished file: " + ec.message());
}

}  // namespace slipsweep
