/// @file h5_schema.cpp
/// The objects of a result file (h5_schema.hpp): attributes, coordinates, fields and the chunk
/// transfer, all driven by a record schema (records.hpp).

#include "h5_schema.hpp"

#include <hdf5_hl.h>
#include <zlib.h>

#include <algorithm>
#include <bit>
#include <cstring>
#include <limits>
#include <stdexcept>

#include "slipsweep/model.hpp"
#include "slipsweep/output.hpp"

namespace slipsweep {

namespace {
bool is_field_name(std::string_view name) {
  return std::any_of(kFields.begin(), kFields.end(), [&](const FieldInfo& f) { return f.name == name; });
}
}  // namespace

std::string coordinate_name(const Axis& axis) {
  return is_field_name(axis.name) ? "start_" + axis.name : axis.name;
}

namespace h5 {
namespace {

constexpr unsigned kCreationOrder = H5P_CRT_ORDER_TRACKED | H5P_CRT_ORDER_INDEXED;

/// HDF5 view of a stored type.
struct TypeSpec {
  hid_t file_type;
  hid_t mem_type;
  H5T_class_t cls;
  H5T_sign_t sign;
};

TypeSpec type_spec(FieldType t) {
  switch (t) {
    case FieldType::u8: return {H5T_STD_U8LE, H5T_NATIVE_UINT8, H5T_INTEGER, H5T_SGN_NONE};
    case FieldType::u32: return {H5T_STD_U32LE, H5T_NATIVE_UINT32, H5T_INTEGER, H5T_SGN_NONE};
    case FieldType::u64: return {H5T_STD_U64LE, H5T_NATIVE_UINT64, H5T_INTEGER, H5T_SGN_NONE};
    case FieldType::f64: break;
  }
  return {H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, H5T_FLOAT, H5T_SGN_ERROR};
}

std::string join(const std::vector<std::string>& words) {
  std::string s;
  for (const std::string& w : words) {
    if (!s.empty()) s += ' ';
    s += w;
  }
  return s;
}

Obj creation_plist(hid_t cls, const std::string& what) {
  Obj p = plist(cls, what.c_str());
  check(H5Pset_obj_track_times(p.get(), false), what + ": turning off object times");
  return p;
}

/// One field dataset with its CF attributes.
Obj create_field(hid_t f, const RecordField& info, const std::vector<hsize_t>& shape,
                 const std::vector<hsize_t>& chunk) {
  const std::string& name = info.name;
  const std::string what = "creating dataset '" + name + "'";
  const TypeSpec spec = type_spec(info.type);
  const Missing fill = missing_of(info.type);
  Obj dcpl = plist(H5P_DATASET_CREATE, "creating a dataset creation property list");
  check(H5Pset_attr_creation_order(dcpl.get(), kCreationOrder), what);
  check(H5Pset_obj_track_times(dcpl.get(), false), what);
  if (!shape.empty()) {
    check(H5Pset_chunk(dcpl.get(), static_cast<int>(chunk.size()), chunk.data()), what);
    check(H5Pset_shuffle(dcpl.get()), what);
    check(H5Pset_deflate(dcpl.get(), kDeflateLevel), what);
  }
  check(H5Pset_fill_value(dcpl.get(), spec.mem_type, fill.bytes), what);
  Obj space = simple_space(shape);
  Obj ds{check_id(H5Dcreate2(f, name.c_str(), spec.file_type, space.get(), H5P_DEFAULT, dcpl.get(), H5P_DEFAULT),
                  what),
         H5Dclose};
  write_attr_string(ds.get(), "units", info.units);
  write_attr_string(ds.get(), "long_name", info.long_name);
  write_attr(ds.get(), "_FillValue", spec.file_type, spec.mem_type, fill.bytes);
  if (!info.flags.empty()) {
    std::vector<std::uint8_t> values(info.flags.size());
    for (std::size_t k = 0; k < values.size(); ++k) values[k] = static_cast<std::uint8_t>(k);
    write_attr(ds.get(), "flag_values", H5T_STD_U8LE, H5T_NATIVE_UINT8, values.data(), values.size());
    write_attr_string(ds.get(), "flag_meanings", join(info.flags));
  }
  return ds;
}

Obj create_zeroed_1d(hid_t group, const char* name, hid_t file_type, hid_t mem_type, std::size_t n,
                     const void* zero, const void* zeros, std::string_view long_name) {
  const std::string what = std::string("creating '/progress/") + name + "'";
  Obj dcpl = creation_plist(H5P_DATASET_CREATE, what);
  check(H5Pset_fill_value(dcpl.get(), mem_type, zero), what);
  Obj space = simple_space({static_cast<hsize_t>(n)});
  Obj ds{check_id(H5Dcreate2(group, name, file_type, space.get(), H5P_DEFAULT, dcpl.get(), H5P_DEFAULT), what),
         H5Dclose};
  write_all(ds.get(), mem_type, zeros, std::string("writing '/progress/") + name + "'");
  write_attr_string(ds.get(), "long_name", long_name);
  return ds;
}

/// The grid's shape plus the trailing dimensions of field `f`.
std::vector<hsize_t> field_shape(const std::vector<hsize_t>& grid_shape, const RecordSchema& schema, std::size_t f) {
  std::vector<hsize_t> shape = grid_shape;
  for (std::size_t d : schema.fields[f].dims) shape.push_back(schema.dimensions[d].size);
  return shape;
}

/// `slab` of the grid extended over the whole trailing dimensions of field `f` (for 0 axes
/// and no trailing dimension: the whole scalar dataset).
Slab field_slab(const Slab& slab, const RecordSchema& schema, std::size_t f) {
  Slab s = slab;
  if (schema.fields[f].dims.empty()) return s;
  for (std::size_t d : schema.fields[f].dims) {
    s.start.push_back(0);
    s.count.push_back(schema.dimensions[d].size);
    s.cells *= schema.dimensions[d].size;
  }
  return s;
}

}  // namespace

/// The "missing" value of a stored type: its maximum, NaN for floating point.
template <class T>
constexpr T missing_value() {
  if constexpr (std::is_floating_point_v<T>) return std::numeric_limits<T>::quiet_NaN();
  else return std::numeric_limits<T>::max();
}

/// The missing value of a stored type, in native byte order (8 bytes, the first field_bytes used).
Missing missing_of(FieldType t) {
  Missing m{};
  const auto put = [&](auto v) { std::memcpy(m.bytes, &v, sizeof v); };
  switch (t) {
    case FieldType::u8: put(missing_value<std::uint8_t>()); break;
    case FieldType::u32: put(missing_value<std::uint32_t>()); break;
    case FieldType::u64: put(missing_value<std::uint64_t>()); break;
    case FieldType::f64: put(missing_value<double>()); break;
  }
  return m;
}

/// Continue FNV-1a hash `h` over `n` values of `size` bytes held in native order, taking each
/// value's bytes as stored in the file (little-endian).
std::uint64_t fnv1a_stored(std::uint64_t h, const unsigned char* p, std::size_t n, std::size_t size) {
  constexpr std::uint64_t kFnvPrime = 1099511628211ull;
  for (std::size_t i = 0; i < n; ++i, p += size)
    for (std::size_t b = 0; b < size; ++b) {
      const std::size_t k = std::endian::native == std::endian::little ? b : size - 1 - b;
      h = (h ^ p[k]) * kFnvPrime;
    }
  return h;
}


void check_names(const std::string& path, const Sweep& sweep, const RecordSchema& schema) {
  for (std::size_t a = 0; a < sweep.axes.size(); ++a) {
    const std::string& name = sweep.axes[a].name;
    for (std::size_t b = 0; b < a; ++b)
      if (sweep.axes[b].name == name) throw InputError(path + ": axis '" + name + "' appears twice");
    const std::string coord = coordinate_name(sweep.axes[a]);
    bool taken = is_field_name(coord) || schema.has_field(coord) || coord == kProgressGroup;
    for (const IndexDimension& d : schema.dimensions) taken = taken || d.name == coord;
    for (std::size_t b = 0; b < a; ++b) taken = taken || coordinate_name(sweep.axes[b]) == coord;
    if (taken || name.empty() || name.find('/') != std::string::npos)
      throw InputError(path + ": axis '" + name +
                       "' cannot be stored: its name is taken by an output dataset of the file");
  }
  if (sweep.cell_count() == 0) throw InputError(path + ": the sweep has no cells (an axis without values)");
}

void ResultObjects::close_objects() noexcept {
  checksum_ds.reset();
  done_ds.reset();
  for (Obj& f : fields) f.reset();
}

Grid grid_of(const Sweep& sweep, std::size_t chunk_target) {
  Grid g;
  const std::vector<std::size_t> shape = sweep.shape();
  g.shape.assign(shape.begin(), shape.end());
  g.chunk_target = chunk_target == 0 ? default_chunk_target(sweep.cell_count()) : chunk_target;
  g.layout = chunk_layout(shape, g.chunk_target);
  return g;
}

std::string file_kind(hid_t f) { return has_attr(f, "kind") ? read_attr_string(f, "kind") : std::string(); }

ResultObjects create_result(const std::string& name, const Sweep& sweep, const Grid& grid,
                            const RecordSchema& schema) {
  if (H5Zfilter_avail(H5Z_FILTER_DEFLATE) <= 0 || H5Zfilter_avail(H5Z_FILTER_SHUFFLE) <= 0)
    throw RuntimeError("the HDF5 library has no deflate/shuffle filter");
  Obj fcpl = creation_plist(H5P_FILE_CREATE, "creating a file creation property list");
  check(H5Pset_link_creation_order(fcpl.get(), kCreationOrder), "setting link creation order");
  check(H5Pset_attr_creation_order(fcpl.get(), kCreationOrder), "setting attribute creation order");
  Obj fapl = file_access(true);
  // Created new (sec2: O_CREAT | O_EXCL): never through a link, never over another file.
  const hid_t fid = H5Fcreate(name.c_str(), H5F_ACC_EXCL, fcpl.get(), fapl.get());
  if (fid < 0) throw RuntimeError("cannot create the file: " + reason());
  ResultObjects out;
  out.file = Obj(fid, H5Fclose);
  const hid_t f = fid;

  // Root attributes.
  write_attr_string(f, "title", sweep.name + schema.title_suffix);
  write_attr_string(f, "sweep", sweep.normalized_json);
  write_attr_string(f, "slipsweep_version", SLIPSWEEP_VERSION);
  write_attr_string(f, "model_conventions", schema.model_conventions);
  write_attr_string(f, "Conventions", "CF-1.8");
  for (const auto& [attr, value] : schema.attributes) write_attr_string(f, attr.c_str(), value);
  write_attr_u8(f, "complete", 0);

  // Coordinates: one float64 dimension scale per axis.
  Obj coord_dcpl = creation_plist(H5P_DATASET_CREATE, "creating a dataset creation property list");
  check(H5Pset_attr_creation_order(coord_dcpl.get(), kCreationOrder), "setting attribute creation order");
  std::vector<Obj> coords;
  for (const Axis& axis : sweep.axes) {
    const std::string coord = coordinate_name(axis);
    Obj space = simple_space({static_cast<hsize_t>(axis.values.size())});
    Obj ds{check_id(H5Dcreate2(f, coord.c_str(), H5T_IEEE_F64LE, space.get(), H5P_DEFAULT, coord_dcpl.get(),
                               H5P_DEFAULT),
                    "creating coordinate '" + coord + "'"),
           H5Dclose};
    write_all(ds.get(), H5T_NATIVE_DOUBLE, axis.values.data(), "writing coordinate '" + coord + "'");
    check(H5DSset_scale(ds.get(), coord.c_str()), "making '" + coord + "' a dimension scale");
    const ParamForm* form = find_param_form(axis.name);
    const std::string long_name(form != nullptr ? form->long_name : param_info(axis.param).long_name);
    write_attr_string(ds.get(), "units", axis.units);
    write_attr_string(ds.get(), "long_name", long_name);
    coords.push_back(std::move(ds));
  }

  // Index dimensions: int32 0 .. n-1, dimension scales.
  std::vector<Obj> indices;
  for (const IndexDimension& dim : schema.dimensions) {
    Obj space = simple_space({static_cast<hsize_t>(dim.size)});
    const std::string what = "creating index dimension '" + dim.name + "'";
    Obj ds{check_id(H5Dcreate2(f, dim.name.c_str(), H5T_STD_I32LE, space.get(), H5P_DEFAULT, coord_dcpl.get(),
                               H5P_DEFAULT),
                    what),
           H5Dclose};
    std::vector<std::int32_t> index(dim.size);
    for (std::size_t k = 0; k < dim.size; ++k) index[k] = static_cast<std::int32_t>(k);
    write_all(ds.get(), H5T_NATIVE_INT32, index.data(), what);
    check(H5DSset_scale(ds.get(), dim.name.c_str()), "making '" + dim.name + "' a dimension scale");
    write_attr_string(ds.get(), "units", dim.units);
    write_attr_string(ds.get(), "long_name", dim.long_name);
    indices.push_back(std::move(ds));
  }

  // Fields, each with the scales attached.
  const std::vector<hsize_t> grid_chunk(grid.layout.chunk_dims.begin(), grid.layout.chunk_dims.end());
  out.fields.clear();
  for (std::size_t i = 0; i < schema.fields.size(); ++i) {
    const RecordField& info = schema.fields[i];
    std::vector<hsize_t> chunk = grid_chunk;
    for (std::size_t d : info.dims) chunk.push_back(schema.dimensions[d].size);
    Obj ds = create_field(f, info, field_shape(grid.shape, schema, i), chunk);
    for (std::size_t a = 0; a < coords.size(); ++a)
      check(H5DSattach_scale(ds.get(), coords[a].get(), static_cast<unsigned>(a)),
            "attaching scale '" + coordinate_name(sweep.axes[a]) + "' to '" + info.name + "'");
    for (std::size_t e = 0; e < info.dims.size(); ++e)
      check(H5DSattach_scale(ds.get(), indices[info.dims[e]].get(), static_cast<unsigned>(coords.size() + e)),
            "attaching scale '" + schema.dimensions[info.dims[e]].name + "' to '" + info.name + "'");
    out.fields.push_back(std::move(ds));
  }
  indices.clear();
  coords.clear();

  // Progress.
  Obj gcpl = creation_plist(H5P_GROUP_CREATE, "creating a group creation property list");
  check(H5Pset_link_creation_order(gcpl.get(), kCreationOrder), "setting link creation order");
  Obj group{check_id(H5Gcreate2(f, kProgressGroup, H5P_DEFAULT, gcpl.get(), H5P_DEFAULT), "creating group '/progress'"),
            H5Gclose};
  write_attr_u64(group.get(), "chunk_target", grid.chunk_target);
  const std::size_t units = grid.layout.units.size();
  const std::uint8_t zero8 = 0;
  const std::uint64_t zero64 = 0;
  out.done_ds = create_zeroed_1d(group.get(), kDoneName, H5T_STD_U8LE, H5T_NATIVE_UINT8, units, &zero8,
                                 std::vector<std::uint8_t>(units, 0).data(),
                                 "1 when the results of the work unit (one chunk) are on disk");
  out.checksum_ds = create_zeroed_1d(group.get(), kChecksumName, H5T_STD_U64LE, H5T_NATIVE_UINT64, units, &zero64,
                                     std::vector<std::uint64_t>(units, 0).data(),
                                     "64-bit FNV-1a of the work unit's stored bytes of every field in order (0: none)");
  check(H5Fflush(f, H5F_SCOPE_GLOBAL), "flushing the new file");
  return out;
}

void open_fields(ResultObjects& objects, const std::string& file, const Sweep& sweep,
                 const std::vector<hsize_t>& shape, const RecordSchema& schema) {
  const hid_t f = objects.file.get();
  objects.fields.clear();
  objects.fields.resize(schema.fields.size());
  for (std::size_t i = 0; i < schema.fields.size(); ++i) {
    const RecordField& info = schema.fields[i];
    const std::string& name = info.name;
    if (!link_exists(f, name.c_str()))
      throw InputError(file + ": not a complete slipsweep result file (no dataset '" + name + "')");
    Obj ds = open_dataset(f, name);
    const std::vector<hsize_t> dims = dataset_dims(ds.get(), name);
    const std::vector<hsize_t> want = field_shape(shape, schema, i);
    if (dims != want)
      throw InputError(file + ": dataset '" + name + "' has shape " + shape_text(dims) + ", the sweep's grid" +
                       (info.dims.empty() ? std::string(" is ") : std::string(" and its dimensions make ")) +
                       shape_text(want));
    const TypeSpec spec = type_spec(info.type);
    Obj type{check_id(H5Dget_type(ds.get()), "reading the type of '" + name + "'"), H5Tclose};
    if (H5Tget_class(type.get()) != spec.cls || H5Tget_size(type.get()) != field_bytes(info.type) ||
        (spec.cls == H5T_INTEGER && H5Tget_sign(type.get()) != spec.sign))
      throw InputError(file + ": dataset '" + name + "' does not have the type of a slipsweep file");
    objects.fields[i] = std::move(ds);
  }
  for (const Axis& axis : sweep.axes) {
    const std::string coord = coordinate_name(axis);
    if (!link_exists(f, coord.c_str()))
      throw InputError(file + ": not a complete slipsweep result file (no coordinate '" + coord + "')");
  }
}

Progress read_progress(hid_t f, const std::string& file, const std::vector<hsize_t>& shape, ResultObjects* objects) {
  if (!link_exists(f, kProgressGroup)) throw InputError(file + ": not a slipsweep result file (no group '/progress')");
  Obj group = open_group(f, kProgressGroup);
  if (!link_exists(group.get(), kDoneName))
    throw InputError(file + ": not a slipsweep result file (no dataset '/progress/done')");
  if (!has_attr(group.get(), "chunk_target"))
    throw InputError(file + ": not a slipsweep result file (no attribute '/progress/chunk_target')");
  Progress info;
  info.chunk_target = read_attr_u64(group.get(), "chunk_target");
  info.layout = chunk_layout(std::vector<std::size_t>(shape.begin(), shape.end()),
                             static_cast<std::size_t>(info.chunk_target));
  Obj ds = open_dataset(group.get(), kDoneName);
  const std::vector<hsize_t> dims = dataset_dims(ds.get(), "progress/done");
  if (dims.size() != 1 || dims[0] != info.layout.units.size())
    throw InputError(file + ": '/progress/done' has shape " + shape_text(dims) + ", but the grid " +
                     shape_text(shape) + " in chunks of " + std::to_string(info.chunk_target) + " cells has " +
                     std::to_string(info.layout.units.size()) + " work units");
  info.done.assign(info.layout.units.size(), 0);
  if (!info.done.empty()) read_all(ds.get(), H5T_NATIVE_UINT8, info.done.data(), "reading '/progress/done'");
  for (std::uint8_t& d : info.done) d = d != 0;
  if (objects) {
    if (!link_exists(group.get(), kChecksumName))
      throw InputError(file + ": not a slipsweep result file (no dataset '/progress/checksum')");
    Obj sums = open_dataset(group.get(), kChecksumName);
    const std::vector<hsize_t> sdims = dataset_dims(sums.get(), "progress/checksum");
    if (sdims != dims)
      throw InputError(file + ": '/progress/checksum' has shape " + shape_text(sdims) + ", '/progress/done' " +
                       shape_text(dims));
    info.checksum.assign(info.layout.units.size(), 0);
    if (!info.checksum.empty())
      read_all(sums.get(), H5T_NATIVE_UINT64, info.checksum.data(), "reading '/progress/checksum'");
    objects->checksum_ds = std::move(sums);
    objects->done_ds = std::move(ds);
  }
  return info;
}

void write_progress(const ResultObjects& objects, const std::vector<std::uint8_t>& done,
                    const std::vector<std::uint64_t>& checksum) {
  write_all(objects.done_ds.get(), H5T_NATIVE_UINT8, done.data(), "writing '/progress/done'");
  write_all(objects.checksum_ds.get(), H5T_NATIVE_UINT64, checksum.data(), "writing '/progress/checksum'");
}

void write_progress_points(const ResultObjects& objects, const std::vector<hsize_t>& at,
                           const std::vector<std::uint64_t>& sums, std::uint8_t flag) {
  const std::vector<std::uint8_t> flags(at.size(), flag);
  // The checksums first: a flag on disk never comes before its checksum.
  write_points(objects.checksum_ds.get(), "progress/checksum", H5T_NATIVE_UINT64, at, sums.data());
  write_points(objects.done_ds.get(), "progress/done", H5T_NATIVE_UINT8, at, flags.data());
}

void write_shard(hid_t f, const ShardSpec& spec) {
  Obj group = open_group(f, kProgressGroup);
  write_attr_u64(group.get(), "shard_index", spec.index);
  write_attr_u64(group.get(), "shard_count", spec.count);
  write_attr_string(group.get(), "shard_rule", kShardRule);
}

ShardSpec read_shard(hid_t f, const std::string& file) {
  if (!link_exists(f, kProgressGroup)) return {};
  Obj group = open_group(f, kProgressGroup);
  if (!has_attr(group.get(), "shard_count")) return {};
  ShardSpec spec;
  spec.count = static_cast<std::size_t>(read_attr_u64(group.get(), "shard_count"));
  spec.index = has_attr(group.get(), "shard_index")
                   ? static_cast<std::size_t>(read_attr_u64(group.get(), "shard_index"))
                   : spec.count;
  if (spec.count == 0 || spec.index >= spec.count)
    throw InputError(file + ": damaged shard attributes (shard_index " + std::to_string(spec.index) +
                     ", shard_count " + std::to_string(spec.count) + ")");
  const std::string rule = has_attr(group.get(), "shard_rule") ? read_attr_string(group.get(), "shard_rule") : "";
  if (rule != kShardRule)
    throw InputError(file + ": shard assignment rule '" + rule + "' is not this slipsweep's ('" + kShardRule + "')");
  return spec;
}

Slab unit_slab(const Grid& grid, std::size_t unit) {
  const WorkUnit& u = grid.layout.units[unit];
  const std::size_t rank = grid.shape.size();
  Slab slab;
  slab.start.resize(rank);
  slab.count.resize(rank);
  unravel_flat(rank, [&](std::size_t d) { return grid.shape[d]; }, u.begin,
               [&](std::size_t d, std::size_t j) { slab.start[d] = j; });
  for (std::size_t d = 0; d < rank; ++d) {
    slab.count[d] = std::min<hsize_t>(grid.layout.chunk_dims[d], grid.shape[d] - slab.start[d]);
    slab.cells *= static_cast<std::size_t>(slab.count[d]);
  }
  if (slab.cells != u.end - u.begin) throw std::logic_error("work unit is not one chunk of the layout");
  return slab;
}

// --- chunk transfer ----------------------------------------------------------------------------

std::uint64_t write_chunk(const ResultObjects& objects, const RecordSchema& schema, const Slab& slab,
                          const Columns& columns) {
  if (columns.cells != slab.cells || columns.data.size() != schema.fields.size())
    throw std::logic_error("write_chunk: the columns do not match the chunk's cells or the schema's fields");
  std::uint64_t h = kFnvOffset;
  for (std::size_t i = 0; i < schema.fields.size(); ++i) {
    const RecordField& info = schema.fields[i];
    const std::size_t size = field_bytes(info.type), n = slab.cells * schema.values_per_cell(i);
    if (columns.data[i].size() != n * size) throw std::logic_error("write_chunk: column '" + info.name + "' size");
    // HDF5 takes a non-const buffer for both directions; writing does not modify it.
    void* data = const_cast<unsigned char*>(columns.data[i].data());
    transfer_slab(true, objects.fields[i].get(), info.name, type_spec(info.type).mem_type,
                  field_slab(slab, schema, i), data, "writing '" + info.name + "'");
    h = fnv1a_stored(h, columns.data[i].data(), n, size);
  }
  return h;
}

std::uint64_t read_chunk(const ResultObjects& objects, const RecordSchema& schema, const Slab& slab,
                         Columns& columns) {
  columns.cells = slab.cells;
  columns.data.resize(schema.fields.size());
  std::uint64_t h = kFnvOffset;
  for (std::size_t i = 0; i < schema.fields.size(); ++i) {
    const RecordField& info = schema.fields[i];
    const std::size_t size = field_bytes(info.type), n = slab.cells * schema.values_per_cell(i);
    columns.data[i].resize(n * size);
    transfer_slab(false, objects.fields[i].get(), info.name, type_spec(info.type).mem_type,
                  field_slab(slab, schema, i), columns.data[i].data(), "reading '" + info.name + "'");
    h = fnv1a_stored(h, columns.data[i].data(), n, size);
  }
  return h;
}

std::uint64_t stored_checksum(const ResultObjects& objects, const RecordSchema& schema, const Slab& slab,
                              std::vector<unsigned char>& buf) {
  std::uint64_t h = kFnvOffset;
  for (std::size_t i = 0; i < schema.fields.size(); ++i) {
    const RecordField& info = schema.fields[i];
    const std::size_t size = field_bytes(info.type), n = slab.cells * schema.values_per_cell(i);
    buf.resize(n * size);
    transfer_slab(false, objects.fields[i].get(), info.name, type_spec(info.type).mem_type,
                  field_slab(slab, schema, i), buf.data(), "reading back '" + info.name + "'");
    h = fnv1a_stored(h, buf.data(), n, size);
  }
  return h;
}

}  // namespace h5
}  // namespace slipsweep
