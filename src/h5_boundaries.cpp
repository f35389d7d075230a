/// @file h5_boundaries.cpp
/// The file of `slipsweep boundaries` (boundaries.hpp): one record per boundary as CSV, or as
/// HDF5 1-D datasets along `boundary` plus the branches along `branch_point`; written to
/// "<path>.partial" and renamed when complete.
#include <hdf5.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>

#include "h5_result.hpp"
#include "h5_util.hpp"
#include "slipsweep/boundaries.hpp"
#include "slipsweep/output.hpp"

namespace slipsweep {
namespace {

/// The records as columns: numbers, and the text columns param, kind, stable_side.
struct Records {
  std::vector<std::string> names;              // every column in file order
  std::vector<std::vector<double>> numbers;    // per column (empty for a text column)
  std::vector<std::vector<std::string>> texts; // per column (empty for a number column)
  std::size_t rows = 0;
};

/// With `existence`, the existence limits follow as records of kind "existence" (CSV only):
/// the outer axis' column and `value` the limit, `param` the outer axis' name, the fixed point
/// and multipliers NaN, `stable_side` the side of `value` on which a stable interval exists.
Records records(const BoundaryResult& r, bool existence) {
  Records c;
  const auto number = [&](const std::string& n) {
    c.names.push_back(n), c.numbers.emplace_back(), c.texts.emplace_back();
  };
  const auto text = [&](const std::string& n) {
    c.names.push_back(n), c.numbers.emplace_back(), c.texts.emplace_back();
  };
  for (const std::string& p : r.row_params) number(p);
  text("param");
  number("value");
  text("kind");
  for (const char* n : {"apex_height", "apex_speed", "multiplier_real", "multiplier_imag"}) number(n);
  text("stable_side");
  const std::size_t k = r.row_params.size();
  for (const RowBoundaries& row : r.rows)
    for (const Boundary& b : row.boundaries) {
      for (std::size_t a = 0; a < k; ++a) c.numbers[a].push_back(row.row_values[a]);
      c.texts[k].push_back(r.param);
      c.numbers[k + 1].push_back(b.value);
      c.texts[k + 2].push_back(boundary_kind_name(b.kind));
      c.numbers[k + 3].push_back(b.apex_height);
      c.numbers[k + 4].push_back(b.apex_speed);
      c.numbers[k + 5].push_back(b.multiplier_real);
      c.numbers[k + 6].push_back(b.multiplier_imag);
      c.texts[k + 7].push_back(b.stable_above ? "above" : "below");
      ++c.rows;
    }
  const double nan = std::nan("");
  for (const ExistenceLimit& e : existence ? r.existence : std::vector<ExistenceLimit>{}) {
    for (std::size_t a = 0; a < k; ++a) c.numbers[a].push_back(a == 0 ? e.value : nan);
    c.texts[k].push_back(r.row_params.at(0));
    c.numbers[k + 1].push_back(e.value);
    c.texts[k + 2].push_back("existence");
    for (std::size_t i = 3; i < 7; ++i) c.numbers[k + i].push_back(nan);
    c.texts[k + 7].push_back(e.stable_above ? "above" : "below");
    ++c.rows;
  }
  return c;
}

void write_csv(const std::string& tmp, const std::string& path, const Records& c) {
  const int fd = create_new(tmp);  // never through a link
  std::FILE* f = ::fdopen(fd, "w");
  if (!f) {
    ::close(fd);
    throw RuntimeError(path + ": cannot create the file: " + std::strerror(errno));
  }
  for (std::size_t i = 0; i < c.names.size(); ++i) std::fprintf(f, "%s%s", i ? "," : "", c.names[i].c_str());
  std::fprintf(f, "\n");
  for (std::size_t r = 0; r < c.rows; ++r) {
    for (std::size_t i = 0; i < c.names.size(); ++i) {
      if (i) std::fputc(',', f);
      if (c.numbers[i].size() != c.rows) std::fputs(c.texts[i][r].c_str(), f);
      else std::fprintf(f, "%.17g", c.numbers[i][r]);
    }
    std::fprintf(f, "\n");
  }
  const bool ok = std::ferror(f) == 0;
  if (std::fclose(f) != 0 || !ok) throw RuntimeError(path + ": write failed: " + std::strerror(errno));
}

void dataset_f64(hid_t loc, const std::string& name, const std::vector<double>& v, const char* units) {
  h5::Obj space = h5::simple_space({static_cast<hsize_t>(v.size())});
  h5::Obj ds{h5::check_id(H5Dcreate2(loc, name.c_str(), H5T_IEEE_F64LE, space.get(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                          "creating dataset '" + name + "'"),
             H5Dclose};
  if (!v.empty()) h5::write_all(ds.get(), H5T_NATIVE_DOUBLE, v.data(), "writing dataset '" + name + "'");
  h5::write_attr_cstring(ds.get(), "units", units);
}

void dataset_text(hid_t loc, const std::string& name, const std::vector<std::string>& v) {
  std::size_t width = 1;
  for (const std::string& s : v) width = std::max(width, s.size());
  std::vector<char> buf(v.size() * width, '\0');
  for (std::size_t i = 0; i < v.size(); ++i) std::memcpy(buf.data() + i * width, v[i].data(), v[i].size());
  h5::Obj type{h5::check_id(H5Tcopy(H5T_C_S1), "string type"), H5Tclose};
  h5::check(H5Tset_size(type.get(), width), "string size");
  h5::check(H5Tset_strpad(type.get(), H5T_STR_NULLPAD), "string padding");
  h5::Obj space = h5::simple_space({static_cast<hsize_t>(v.size())});
  h5::Obj ds{h5::check_id(H5Dcreate2(loc, name.c_str(), type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                          "creating dataset '" + name + "'"),
             H5Dclose};
  if (!v.empty()) h5::write_all(ds.get(), type.get(), buf.data(), "writing dataset '" + name + "'");
}

void write_h5(const std::string& tmp, const std::string& path, const BoundaryResult& r, const Records& c,
              const std::string& sweep_json) {
  h5::quiet();
  h5::with_path(path, [&] {
    const hid_t fid = H5Fcreate(tmp.c_str(), H5F_ACC_EXCL, H5P_DEFAULT, H5P_DEFAULT);  // new: O_EXCL
    if (fid < 0) throw RuntimeError("cannot create the file: " + h5::reason());
    h5::Obj file(fid, H5Fclose);
    h5::write_attr_string(fid, "kind", "slipsweep boundaries");
    h5::write_attr_string(fid, "sweep", sweep_json);
    h5::write_attr_string(fid, "slipsweep_version", SLIPSWEEP_VERSION);
    h5::write_attr_string(fid, "param", r.param);
    h5::write_attr_string(fid, "param_units", r.units);
    for (std::size_t i = 0; i < c.names.size(); ++i) {
      if (c.names[i] == "param" || c.names[i] == "kind" || c.names[i] == "stable_side") {
        dataset_text(fid, c.names[i], c.texts[i]);
        continue;
      }
      const bool mult = c.names[i].rfind("multiplier", 0) == 0;
      const char* units = c.names[i] == "apex_height" ? "m" : c.names[i] == "apex_speed" ? "m s-1" : mult ? "1" : "";
      dataset_f64(fid, c.names[i], c.numbers[i], c.names[i] == "value" ? r.units.c_str() : units);
    }
    // The branches, flattened along branch_point: row, branch (within the row), and the points.
    std::vector<double> row, branch, param, y, v, mu, stable;
    std::vector<std::vector<double>> others(r.row_params.size());
    for (std::size_t i = 0; i < r.rows.size(); ++i)
      for (std::size_t b = 0; b < r.rows[i].branches.size(); ++b)
        for (const BranchPoint& q : r.rows[i].branches[b]) {
          for (std::size_t a = 0; a < others.size(); ++a) others[a].push_back(r.rows[i].row_values[a]);
          row.push_back(double(i)), branch.push_back(double(b)), param.push_back(q.param);
          y.push_back(q.apex_height), v.push_back(q.apex_speed), mu.push_back(q.multiplier);
          stable.push_back(q.stable ? 1.0 : 0.0);
        }
    h5::Obj g{h5::check_id(H5Gcreate2(fid, "branches", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), "creating /branches"),
              H5Gclose};
    dataset_f64(g.get(), "row", row, "1");
    for (std::size_t a = 0; a < others.size(); ++a) dataset_f64(g.get(), r.row_params[a], others[a], "");
    dataset_f64(g.get(), "branch", branch, "1");
    dataset_f64(g.get(), "param", param, r.units.c_str());
    dataset_f64(g.get(), "apex_height", y, "m");
    dataset_f64(g.get(), "apex_speed", v, "m s-1");
    dataset_f64(g.get(), "multiplier", mu, "1");
    dataset_f64(g.get(), "stable", stable, "1");
    g.close();
    // The existence limits along the outer axis (2-axis sweeps).
    std::vector<double> ev, elo, ehi, eabove;
    for (const ExistenceLimit& e : r.existence)
      ev.push_back(e.value), elo.push_back(e.row_lo), ehi.push_back(e.row_hi), eabove.push_back(e.stable_above);
    h5::Obj x{h5::check_id(H5Gcreate2(fid, "existence", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), "creating /existence"),
              H5Gclose};
    h5::write_attr_string(x.get(), "param", r.row_params.empty() ? "" : r.row_params.front());
    dataset_f64(x.get(), "value", ev, "");
    dataset_f64(x.get(), "row_lo", elo, "");
    dataset_f64(x.get(), "row_hi", ehi, "");
    dataset_f64(x.get(), "stable_above", eabove, "1");
    x.close();
    if (file.close() < 0) h5::fail("closing the file");
  });
}

}  // namespace

void write_boundaries(const SeriesOutput& out, const BoundaryResult& r, const std::string& sweep_json) {
  const std::string& path = out.path;
  const std::string tmp = path + ".partial";
  remove_stale(tmp);  // a killed command's (we hold the lock), or a link: removed as an entry
  const Records c = records(r, !out.hdf5);  // HDF5: the limits in /existence
  std::error_code ec;
  try {
    if (out.hdf5) write_h5(tmp, path, r, c, sweep_json);
    else write_csv(tmp, path, c);
  } catch (...) {
    std::filesystem::remove(tmp, ec);
    throw;
  }
  try {
    h5::publish(tmp, path, out.force);
  } catch (...) {
    std::filesystem::remove(tmp, ec);
    throw;
  }
}

}  // namespace slipsweep
