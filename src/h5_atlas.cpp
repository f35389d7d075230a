/// @file h5_atlas.cpp
/// The stability atlas file (atlas.hpp): written whole, to a temporary name, then renamed.

#include <hdf5_hl.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <limits>

#include "h5_result.hpp"
#include "h5_util.hpp"
#include "slipsweep/atlas.hpp"
#include "slipsweep/output.hpp"

namespace slipsweep {

namespace {

using h5::check;
using h5::check_id;
using h5::Obj;

constexpr const char* kAtlasConventions =
    "SLIP point mass on a massless spring leg (docs/model.md of slipsweep " SLIPSWEEP_VERSION
    "): fixed points of the apex return map, the 1-D map P_E(y) at the cell's energy for c = tau = 0 "
    "(one multiplier P_E', the second NaN), else the 2-D map P(y, vx) (two eigenvalues of DP); "
    "stable when every multiplier has modulus < 1";
constexpr unsigned kCreationOrder = H5P_CRT_ORDER_TRACKED | H5P_CRT_ORDER_INDEXED;

struct Writer {
  hid_t f;
  std::vector<Obj> scales;  // grid coordinates, then fixed_point, multiplier
  std::vector<hsize_t> grid_shape, grid_chunk;

  Obj scale(const std::string& name, const std::vector<double>* values, std::size_t n, const std::string& units,
            const std::string& long_name) {
    Obj dcpl = h5::plist(H5P_DATASET_CREATE, "creating a property list");
    check(H5Pset_obj_track_times(dcpl.get(), false), "turning off object times");
    check(H5Pset_attr_creation_order(dcpl.get(), kCreationOrder), "setting attribute creation order");
    Obj space = h5::simple_space({hsize_t(n)});
    const std::string what = "creating coordinate '" + name + "'";
    const hid_t ftype = values ? H5T_IEEE_F64LE : H5T_STD_I32LE;
    Obj ds{check_id(H5Dcreate2(f, name.c_str(), ftype, space.get(), H5P_DEFAULT, dcpl.get(), H5P_DEFAULT), what),
           H5Dclose};
    if (values) {
      h5::write_all(ds.get(), H5T_NATIVE_DOUBLE, values->data(), what);
    } else {
      std::vector<std::int32_t> idx(n);
      for (std::size_t i = 0; i < n; ++i) idx[i] = std::int32_t(i);
      h5::write_all(ds.get(), H5T_NATIVE_INT32, idx.data(), what);
    }
    check(H5DSset_scale(ds.get(), name.c_str()), "making '" + name + "' a dimension scale");
    h5::write_attr_string(ds.get(), "units", units);
    h5::write_attr_string(ds.get(), "long_name", long_name);
    return ds;
  }

  /// A dataset over the grid plus `extra` trailing dimensions (scales `extra_scales`).
  void field(const std::string& name, hid_t ftype, hid_t mtype, const void* data, const void* fill,
             const std::vector<hsize_t>& extra, const std::vector<std::size_t>& extra_scales, const std::string& units,
             const std::string& long_name, const char* flag_meanings = nullptr) {
    const std::string what = "writing dataset '" + name + "'";
    std::vector<hsize_t> shape = grid_shape, chunk = grid_chunk;
    shape.insert(shape.end(), extra.begin(), extra.end());
    chunk.insert(chunk.end(), extra.begin(), extra.end());
    Obj dcpl = h5::plist(H5P_DATASET_CREATE, "creating a property list");
    check(H5Pset_obj_track_times(dcpl.get(), false), what);
    check(H5Pset_attr_creation_order(dcpl.get(), kCreationOrder), what);
    if (!shape.empty()) {
      check(H5Pset_chunk(dcpl.get(), int(chunk.size()), chunk.data()), what);
      check(H5Pset_shuffle(dcpl.get()), what);
      check(H5Pset_deflate(dcpl.get(), 4), what);
    }
    check(H5Pset_fill_value(dcpl.get(), mtype, fill), what);
    Obj space = h5::simple_space(shape);
    Obj ds{check_id(H5Dcreate2(f, name.c_str(), ftype, space.get(), H5P_DEFAULT, dcpl.get(), H5P_DEFAULT), what),
           H5Dclose};
    h5::write_all(ds.get(), mtype, data, what);
    h5::write_attr_string(ds.get(), "units", units);
    h5::write_attr_string(ds.get(), "long_name", long_name);
    h5::write_attr(ds.get(), "_FillValue", ftype, mtype, fill);
    if (flag_meanings) {
      const std::uint8_t values[2] = {0, 1};
      h5::write_attr(ds.get(), "flag_values", H5T_STD_U8LE, H5T_NATIVE_UINT8, values, 2);
      h5::write_attr_string(ds.get(), "flag_meanings", flag_meanings);
    }
    const std::size_t grid_dims = grid_shape.size();
    for (std::size_t a = 0; a < grid_dims; ++a)
      check(H5DSattach_scale(ds.get(), scales[a].get(), unsigned(a)), what + ": attaching a scale");
    for (std::size_t e = 0; e < extra_scales.size(); ++e)
      check(H5DSattach_scale(ds.get(), scales[extra_scales[e]].get(), unsigned(grid_dims + e)),
            what + ": attaching a scale");
  }
};

void write_file(const std::string& name, const Sweep& original, const Sweep& grid, const Atlas& a, bool dropped) {
  Obj fcpl = h5::plist(H5P_FILE_CREATE, "creating a file creation property list");
  check(H5Pset_obj_track_times(fcpl.get(), false), "turning off object times");
  check(H5Pset_link_creation_order(fcpl.get(), kCreationOrder), "setting link creation order");
  check(H5Pset_attr_creation_order(fcpl.get(), kCreationOrder), "setting attribute creation order");
  Obj fapl = h5::file_access(true);
  const hid_t fid = H5Fcreate(name.c_str(), H5F_ACC_TRUNC, fcpl.get(), fapl.get());
  if (fid < 0) throw RuntimeError("cannot create the file: " + h5::reason());
  Obj file(fid, H5Fclose);
  {
    Writer w{fid, {}, {}, {}};
    h5::write_attr_string(fid, "title", original.name + " (stability atlas)");
    h5::write_attr_string(fid, "sweep", original.normalized_json);
    h5::write_attr_string(fid, "slipsweep_version", SLIPSWEEP_VERSION);
    h5::write_attr_string(fid, "model_conventions", kAtlasConventions);
    h5::write_attr_string(fid, "Conventions", "CF-1.8");
    h5::write_attr_string(fid, "kind", "slipsweep fixedpoints");
    h5::write_attr_string(fid, "fixed_point_options", fixed_point_options_json(grid.fixed_points));
    h5::write_attr_string(fid, "dropped_axes", dropped ? "apex_height" : "");
    h5::write_attr_u8(fid, "complete", 1);
    h5::write_attr_string(fid, "summary", atlas_summary_json(summarize(a)));

    const ChunkLayout layout = chunk_layout(grid.shape(), default_chunk_target(grid.cell_count()));
    for (const Axis& axis : grid.axes) {
      std::string long_name(param_info(axis.param).long_name);
      if (axis.name == "gamma_td_deg") long_name += " (degrees)";
      w.scales.push_back(w.scale(coordinate_name(axis), &axis.values, axis.values.size(), axis.units, long_name));
      w.grid_shape.push_back(axis.values.size());
    }
    w.grid_chunk.assign(layout.chunk_dims.begin(), layout.chunk_dims.end());
    const std::size_t fp = w.scales.size(), mu = fp + 1;
    w.scales.push_back(w.scale("fixed_point", nullptr, a.kept, "1", "index of the fixed point, by ascending apex height"));
    w.scales.push_back(w.scale("multiplier", nullptr, 2, "1", "index of the multiplier, by descending modulus"));

    const double nan = std::numeric_limits<double>::quiet_NaN();
    const std::uint8_t fill8 = 255;
    const std::uint64_t fill64 = std::numeric_limits<std::uint64_t>::max();
    const hsize_t K = a.kept;
    w.field("fixed_point_count", H5T_STD_U8LE, H5T_NATIVE_UINT8, a.count.data(), &fill8, {}, {}, "1",
            "fixed points of the apex map found in the cell");
    w.field("fixed_point_apex_height", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, a.height.data(), &nan, {K}, {fp}, "m",
            "apex height of the fixed point");
    w.field("fixed_point_apex_speed", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, a.speed.data(), &nan, {K}, {fp}, "m s-1",
            "forward speed at the apex of the fixed point");
    w.field("fixed_point_multiplier_real", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, a.mult_re.data(), &nan, {K, 2},
            {fp, mu}, "1", "real part of the Floquet multiplier of the apex map");
    w.field("fixed_point_multiplier_imag", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, a.mult_im.data(), &nan, {K, 2},
            {fp, mu}, "1", "imaginary part of the Floquet multiplier of the apex map");
    w.field("fixed_point_spectral_radius", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, a.radius.data(), &nan, {K}, {fp}, "1",
            "largest modulus of the multipliers");
    w.field("fixed_point_stable", H5T_STD_U8LE, H5T_NATIVE_UINT8, a.stable.data(), &fill8, {K}, {fp}, "1",
            "stability of the fixed point", "unstable stable");
    w.field("fixed_point_map_dimension", H5T_STD_U8LE, H5T_NATIVE_UINT8, a.map_dimension.data(), &fill8, {}, {}, "1",
            "dimension of the apex map searched: 1 (P_E at fixed energy) or 2 (P(y, vx))");
    w.field("steps", H5T_STD_U64LE, H5T_NATIVE_UINT64, a.steps.data(), &fill64, {}, {}, "1",
            "RK4 steps spent on the cell's fixed-point search");
  }
  h5::sync_file(fid, name);
  if (file.close() < 0) throw RuntimeError("closing the file: " + h5::reason());
}

}  // namespace

void write_atlas(const std::string& path, const Sweep& original, const Sweep& grid, const Atlas& atlas,
                 bool dropped_apex_height, bool force) {
  h5::quiet();
  const std::string tmp = path + ".tmp";
  try {
    h5::with_path(tmp, [&] { write_file(tmp, original, grid, atlas, dropped_apex_height); });
    h5::publish(tmp, path, force);
  } catch (...) {
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
    throw;
  }
}

}  // namespace slipsweep
