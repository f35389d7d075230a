/// @file h5_output.cpp
/// The HDF5 result file of output.hpp (the only file that includes hdf5.h).
///
/// Layout (the README and analysis/ follow it):
///   /<field>            one dataset per row of kFields, the grid's shape (C order), chunked like
///                       chunk_layout(), shuffle + deflate 4, fill value = _FillValue = "missing"
///                       (255, UINT32_MAX, UINT64_MAX, NaN); scalar and contiguous for 0 axes
///   /<coordinate>       float64 coordinate per axis (axis units), an H5DS dimension scale
///                       attached to every field at the axis's dimension; named coordinate_name()
///   /progress/done      uint8 flag per work unit; attribute chunk_target (uint64)
///   /progress/checksum  uint64 FNV-1a per work unit of its stored field bytes (0: none)
///   root attributes     title, sweep, slipsweep_version, model_conventions, Conventions,
///                       complete (0/1), summary (at finish)
/// Crash safety: write_unit only writes data; flush() flushes it, then writes the flags and
/// checksums of those units and flushes again. resume() re-reads every done unit and recomputes
/// those whose bytes do not match their checksum (after a kill -9, metadata that HDF5 wrote out
/// of order can leave a chunk index pointing at the wrong bytes).
/// Every failing HDF5 call becomes a one-line RuntimeError; HDF5's own error printing is off.

#include <hdf5.h>
#include <hdf5_hl.h>
#include <unistd.h>

#include <cerrno>

#include <algorithm>
#include <array>
#include <bit>
#include <cstring>
#include <filesystem>
#include <limits>
#include <stdexcept>
#include <string_view>
#include <system_error>
#include <utility>

#include "slipsweep/fields.hpp"
#include "slipsweep/model.hpp"
#include "slipsweep/output.hpp"

namespace slipsweep {
namespace {

namespace fs = std::filesystem;

constexpr const char* kModelConventions =
    "SLIP point mass on a massless spring leg (MODEL.md): gamma_td from vertical with the foot "
    "ahead (+x); stance state relative to the foot; apex = vertex of the flight parabola; "
    "energy = m v^2/2 + m g y + k (l-l0)^2/2; outcome/reason as CF flags";
constexpr const char* kProgressGroup = "progress";
constexpr const char* kDoneName = "done";
constexpr const char* kChecksumName = "checksum";
constexpr int kDeflateLevel = 4;

// ---------------------------------------------------------------------------------------------
// Errors

/// The current HDF5 error stack, reduced to one line.
struct H5Failure {
  std::string reason;  ///< the system error text when a low-level call reports one (prefixed by
                       ///< what failed), otherwise the innermost description
  bool lock = false;   ///< the file could not be locked (another process has it open)
};

H5Failure h5_failure() {
  struct Walk {
    std::string innermost;
    std::string with_errno;
    bool lock = false;
  } walk;
  auto visit = [](unsigned n, const H5E_error2_t* e, void* data) -> herr_t {
    auto* w = static_cast<Walk*>(data);
    const std::string desc = (e && e->desc) ? e->desc : "";
    if (n == 0) w->innermost = desc;
    if (w->with_errno.empty() && desc.find("error message = '") != std::string::npos) w->with_errno = desc;
    if (e && e->min_num == H5E_CANTLOCKFILE) w->lock = true;
    return 0;
  };
  H5Ewalk2(H5E_DEFAULT, H5E_WALK_UPWARD, visit, &walk);
  H5Failure out;
  out.lock = walk.lock;
  if (!walk.with_errno.empty()) {
    // e.g. "unable to open file: name = '...', errno = 13, error message = 'Permission denied', ..."
    const std::string& d = walk.with_errno;
    const std::size_t start = d.find("error message = '") + 17;
    const std::size_t end = d.find('\'', start);
    const std::size_t what_end = std::min(d.find(':'), d.find(", errno"));
    out.reason =
        (what_end != std::string::npos && what_end < start ? d.substr(0, what_end) + ": " : std::string()) +
        d.substr(start, end == std::string::npos ? std::string::npos : end - start);
  } else {
    out.reason = walk.innermost;
  }
  if (out.reason.empty()) out.reason = "unknown HDF5 error";
  std::replace(out.reason.begin(), out.reason.end(), '\n', ' ');
  return out;
}

std::string h5_reason() { return h5_failure().reason; }

/// Internal failures name the operation; the public functions prefix the file path.
[[noreturn]] void fail(const std::string& what) { throw RuntimeError(what + ": " + h5_reason()); }

hid_t check_id(hid_t id, const std::string& what) {
  if (id < 0) fail(what);
  return id;
}
void check(herr_t status, const std::string& what) {
  if (status < 0) fail(what);
}
bool check_tri(htri_t t, const std::string& what) {
  if (t < 0) fail(what);
  return t > 0;
}

/// Turn off HDF5's automatic printing of error stacks (we report them ourselves).
void quiet_hdf5() { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); }

/// Run `body`, prefixing the file name to internal RuntimeErrors.
template <class F>
auto with_path(const std::string& file, F&& body) {
  try {
    return body();
  } catch (const RuntimeError& e) {
    throw RuntimeError(file + ": " + e.what());
  }
}

// ---------------------------------------------------------------------------------------------
// RAII handles

class H5Obj {
 public:
  using Closer = herr_t (*)(hid_t);
  H5Obj() = default;
  H5Obj(hid_t id, Closer closer) : id_(id), closer_(closer) {}
  H5Obj(H5Obj&& o) noexcept : id_(std::exchange(o.id_, H5I_INVALID_HID)), closer_(o.closer_) {}
  H5Obj& operator=(H5Obj&& o) noexcept {
    if (this != &o) {
      reset();
      id_ = std::exchange(o.id_, H5I_INVALID_HID);
      closer_ = o.closer_;
    }
    return *this;
  }
  H5Obj(const H5Obj&) = delete;
  H5Obj& operator=(const H5Obj&) = delete;
  ~H5Obj() { reset(); }

  hid_t get() const { return id_; }
  explicit operator bool() const { return id_ >= 0; }
  /// Close, ignoring failure (destructors, error paths).
  void reset() noexcept { (void)close(); }
  /// Close and return HDF5's status (checked where a failed close matters: the file at finish).
  herr_t close() noexcept {
    herr_t status = 0;
    if (id_ >= 0 && closer_) status = closer_(id_);
    id_ = H5I_INVALID_HID;
    return status;
  }

 private:
  hid_t id_ = H5I_INVALID_HID;
  Closer closer_ = nullptr;
};

H5Obj plist(hid_t cls, const char* what) { return {check_id(H5Pcreate(cls), what), H5Pclose}; }
H5Obj scalar_space() { return {check_id(H5Screate(H5S_SCALAR), "creating a dataspace"), H5Sclose}; }
H5Obj simple_space(const std::vector<hsize_t>& dims) {
  if (dims.empty()) return scalar_space();
  return {
      check_id(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr), "creating a dataspace"),
      H5Sclose};
}
H5Obj open_dataset(hid_t loc, const std::string& name) {
  return {check_id(H5Dopen2(loc, name.c_str(), H5P_DEFAULT), "opening dataset '" + name + "'"), H5Dclose};
}
H5Obj dataset_space(hid_t ds, const std::string& name) {
  return {check_id(H5Dget_space(ds), "getting the dataspace of '" + name + "'"), H5Sclose};
}

// ---------------------------------------------------------------------------------------------
// Types and fill values

struct TypeSpec {
  hid_t file_type;
  hid_t mem_type;
  std::size_t size;
  H5T_class_t cls;
  H5T_sign_t sign;
};

TypeSpec type_spec(FieldType t) {
  switch (t) {
    case FieldType::u8:
      return {H5T_STD_U8LE, H5T_NATIVE_UINT8, 1, H5T_INTEGER, H5T_SGN_NONE};
    case FieldType::u32:
      return {H5T_STD_U32LE, H5T_NATIVE_UINT32, 4, H5T_INTEGER, H5T_SGN_NONE};
    case FieldType::u64:
      return {H5T_STD_U64LE, H5T_NATIVE_UINT64, 8, H5T_INTEGER, H5T_SGN_NONE};
    case FieldType::f64:
      break;
  }
  return {H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 8, H5T_FLOAT, H5T_SGN_ERROR};
}

/// Store `v` (an exact integer for the integer types; steps are exact below 2^53) as type `t`.
void store(FieldType t, double v, unsigned char* dst) {
  switch (t) {
    case FieldType::u8: {
      const auto x = static_cast<std::uint8_t>(v);
      std::memcpy(dst, &x, sizeof x);
      return;
    }
    case FieldType::u32: {
      const auto x = static_cast<std::uint32_t>(v);
      std::memcpy(dst, &x, sizeof x);
      return;
    }
    case FieldType::u64: {
      const auto x = static_cast<std::uint64_t>(v);
      std::memcpy(dst, &x, sizeof x);
      return;
    }
    case FieldType::f64:
      std::memcpy(dst, &v, sizeof v);
      return;
  }
}

/// The "missing" value of a type, in native byte order.
std::array<unsigned char, 8> fill_bytes(FieldType t) {
  std::array<unsigned char, 8> b{};
  switch (t) {
    case FieldType::u8:
      b[0] = 0xFF;
      break;
    case FieldType::u32: {
      const std::uint32_t x = std::numeric_limits<std::uint32_t>::max();
      std::memcpy(b.data(), &x, sizeof x);
      break;
    }
    case FieldType::u64: {
      const std::uint64_t x = std::numeric_limits<std::uint64_t>::max();
      std::memcpy(b.data(), &x, sizeof x);
      break;
    }
    case FieldType::f64: {
      const double x = std::numeric_limits<double>::quiet_NaN();
      std::memcpy(b.data(), &x, sizeof x);
      break;
    }
  }
  return b;
}

std::size_t word_count(std::string_view s) {
  std::size_t n = 0;
  bool in_word = false;
  for (char c : s) {
    const bool space = c == ' ';
    if (!space && !in_word) ++n;
    in_word = !space;
  }
  return n;
}

// ---------------------------------------------------------------------------------------------
// Checksums

constexpr std::uint64_t kFnvOffset = 14695981039346656037ull;
constexpr std::uint64_t kFnvPrime = 1099511628211ull;

/// Continue FNV-1a hash `h` over `n` values of `size` bytes held in native order, taking each
/// value's bytes as stored in the file (little-endian).
std::uint64_t fnv1a_stored(std::uint64_t h, const unsigned char* p, std::size_t n, std::size_t size) {
  for (std::size_t i = 0; i < n; ++i, p += size)
    for (std::size_t b = 0; b < size; ++b) {
      const std::size_t k = std::endian::native == std::endian::little ? b : size - 1 - b;
      h = (h ^ p[k]) * kFnvPrime;
    }
  return h;
}

// ---------------------------------------------------------------------------------------------
// Attributes

bool has_attr(hid_t obj, const char* name) {
  return check_tri(H5Aexists(obj, name), std::string("looking up attribute '") + name + "'");
}

void delete_attr_if_present(hid_t obj, const char* name) {
  if (has_attr(obj, name)) check(H5Adelete(obj, name), std::string("deleting attribute '") + name + "'");
}

/// Create (or replace) attribute `name`: `n` elements (0: scalar) of `file_type` from `data`.
void write_attr(hid_t obj, const char* name, hid_t file_type, hid_t mem_type, const void* data,
                std::size_t n = 0) {
  const std::string what = std::string("writing attribute '") + name + "'";
  delete_attr_if_present(obj, name);
  H5Obj space = n == 0 ? scalar_space() : simple_space({static_cast<hsize_t>(n)});
  H5Obj attr{check_id(H5Acreate2(obj, name, file_type, space.get(), H5P_DEFAULT, H5P_DEFAULT), what),
             H5Aclose};
  check(H5Awrite(attr.get(), mem_type, data), what);
}

/// A fixed-length, null-padded UTF-8 string attribute holding exactly `value`.
void write_attr_string(hid_t obj, const char* name, std::string_view value) {
  const std::string what = std::string("writing attribute '") + name + "'";
  const std::size_t size = std::max<std::size_t>(value.size(), 1);
  H5Obj type{check_id(H5Tcopy(H5T_C_S1), what), H5Tclose};
  check(H5Tset_size(type.get(), size), what);
  check(H5Tset_strpad(type.get(), H5T_STR_NULLPAD), what);
  check(H5Tset_cset(type.get(), H5T_CSET_UTF8), what);
  std::string buf(value);
  buf.resize(size, '\0');
  write_attr(obj, name, type.get(), type.get(), buf.data());
}

void write_attr_u8(hid_t obj, const char* name, std::uint8_t v) {
  write_attr(obj, name, H5T_STD_U8LE, H5T_NATIVE_UINT8, &v);
}

/// An open attribute holding one value of an HDF5 type class, with its file type.
struct SingleAttr {
  H5Obj attr;
  H5Obj type;
};

/// Open attribute `name` of `obj`; a one-line error "<what>: not <kind>" unless it is of type
/// class `cls`, "<what>: not <single>" unless it holds exactly one value.
SingleAttr open_single_attr(hid_t obj, const char* name, H5T_class_t cls, const char* kind, const char* single,
                            const std::string& what) {
  H5Obj attr{check_id(H5Aopen(obj, name, H5P_DEFAULT), what), H5Aclose};
  H5Obj type{check_id(H5Aget_type(attr.get()), what), H5Tclose};
  if (H5Tget_class(type.get()) != cls) throw RuntimeError(what + ": not " + kind);
  H5Obj space{check_id(H5Aget_space(attr.get()), what), H5Sclose};
  if (H5Sget_simple_extent_npoints(space.get()) != 1) throw RuntimeError(what + ": not " + single);
  return {std::move(attr), std::move(type)};
}

/// A string attribute (fixed-length or variable-length).
std::string read_attr_string(hid_t obj, const char* name) {
  const std::string what = std::string("reading attribute '") + name + "'";
  const SingleAttr a = open_single_attr(obj, name, H5T_STRING, "a string attribute", "a single string", what);
  if (check_tri(H5Tis_variable_str(a.type.get()), what)) {
    H5Obj mem{check_id(H5Tcopy(H5T_C_S1), what), H5Tclose};
    check(H5Tset_size(mem.get(), H5T_VARIABLE), what);
    check(H5Tset_cset(mem.get(), H5Tget_cset(a.type.get())), what);
    char* p = nullptr;
    check(H5Aread(a.attr.get(), mem.get(), &p), what);
    std::string s = p ? p : "";
    H5free_memory(p);
    return s;
  }
  const std::size_t size = H5Tget_size(a.type.get());
  if (size == 0) fail(what);
  H5Obj mem{check_id(H5Tget_native_type(a.type.get(), H5T_DIR_DEFAULT), what), H5Tclose};
  std::string buf(size, '\0');
  check(H5Aread(a.attr.get(), mem.get(), buf.data()), what);
  buf.resize(strnlen(buf.data(), size));
  return buf;
}

/// A scalar (or one-element) integer attribute, converted to uint64.
std::uint64_t read_attr_u64(hid_t obj, const char* name) {
  const std::string what = std::string("reading attribute '") + name + "'";
  const SingleAttr a = open_single_attr(obj, name, H5T_INTEGER, "an integer", "a single value", what);
  std::uint64_t v = 0;
  check(H5Aread(a.attr.get(), H5T_NATIVE_UINT64, &v), what);
  return v;
}

// ---------------------------------------------------------------------------------------------
// Files

/// File access: 1.8 object format (large attributes such as a long `sweep` go to dense storage;
/// readable by HDF5 >= 1.8 and netCDF-4), "semi" close degree (closing the file with an object
/// still open is an error, so a leak cannot silently keep it open), file locking as configured.
H5Obj file_access(bool use_locking) {
  H5Obj fapl = plist(H5P_FILE_ACCESS, "creating a file access property list");
  check(H5Pset_libver_bounds(fapl.get(), H5F_LIBVER_V18, H5F_LIBVER_V18), "setting the file format");
  check(H5Pset_fclose_degree(fapl.get(), H5F_CLOSE_SEMI), "setting the close degree");
#if H5_VERSION_GE(1, 10, 7)
  check(H5Pset_file_locking(fapl.get(), use_locking, true), "setting file locking");
#else
  (void)use_locking;
#endif
  return fapl;
}

std::vector<hsize_t> to_hsize(const std::vector<std::size_t>& v) {
  return std::vector<hsize_t>(v.begin(), v.end());
}

std::string shape_text(const std::vector<hsize_t>& dims) {
  std::string s = "[";
  for (std::size_t i = 0; i < dims.size(); ++i) s += (i ? ", " : "") + std::to_string(dims[i]);
  return s + "]";
}

/// Dimensions of a dataset (empty for a scalar dataset).
std::vector<hsize_t> dataset_dims(hid_t ds, const std::string& name) {
  H5Obj space = dataset_space(ds, name);
  const int rank = H5Sget_simple_extent_ndims(space.get());
  if (rank < 0) fail("reading the shape of '" + name + "'");
  std::vector<hsize_t> dims(static_cast<std::size_t>(rank));
  if (rank > 0)
    check(H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr),
          "reading the shape of '" + name + "'");
  return dims;
}

bool link_exists(hid_t loc, const char* name) {
  return check_tri(H5Lexists(loc, name, H5P_DEFAULT), std::string("looking up '") + name + "'");
}

bool is_field_name(std::string_view name) {
  return std::any_of(kFields.begin(), kFields.end(), [&](const FieldInfo& f) { return f.name == name; });
}

/// Coordinates become datasets next to the fields: they must not clash.
void check_names(const std::string& path, const Sweep& sweep) {
  for (std::size_t a = 0; a < sweep.axes.size(); ++a) {
    const std::string& name = sweep.axes[a].name;
    for (std::size_t b = 0; b < a; ++b)
      if (sweep.axes[b].name == name) throw InputError(path + ": axis '" + name + "' appears twice");
    const std::string coord = coordinate_name(sweep.axes[a]);
    bool taken = is_field_name(coord) || coord == kProgressGroup;
    for (std::size_t b = 0; b < a; ++b) taken = taken || coordinate_name(sweep.axes[b]) == coord;
    if (taken || name.empty() || name.find('/') != std::string::npos)
      throw InputError(path + ": axis '" + name +
                       "' cannot be stored: its name is taken by an output dataset of the file");
  }
  if (sweep.cell_count() == 0) throw InputError(path + ": the sweep has no cells (an axis without values)");
}

struct DoneInfo {
  std::uint64_t chunk_target = 0;
  ChunkLayout layout;
  std::vector<std::uint8_t> done;
  std::vector<std::uint64_t> checksum;  ///< read only when asked for
};

/// Read /progress (chunk_target, done; with `checksum_ds_out` also the checksums, required then)
/// of an open file whose grid has shape `shape`. Structural problems throw InputError naming `file`.
DoneInfo read_progress(hid_t f, const std::string& file, const std::vector<hsize_t>& shape,
                       H5Obj* done_ds_out, H5Obj* checksum_ds_out = nullptr) {
  if (!link_exists(f, kProgressGroup))
    throw InputError(file + ": not a slipsweep result file (no group '/progress')");
  H5Obj group{check_id(H5Gopen2(f, kProgressGroup, H5P_DEFAULT), "opening group '/progress'"), H5Gclose};
  if (!link_exists(group.get(), kDoneName))
    throw InputError(file + ": not a slipsweep result file (no dataset '/progress/done')");
  if (!has_attr(group.get(), "chunk_target"))
    throw InputError(file + ": not a slipsweep result file (no attribute '/progress/chunk_target')");
  DoneInfo info;
  info.chunk_target = read_attr_u64(group.get(), "chunk_target");
  info.layout = chunk_layout(std::vector<std::size_t>(shape.begin(), shape.end()),
                             static_cast<std::size_t>(info.chunk_target));
  H5Obj ds = open_dataset(group.get(), kDoneName);
  const std::vector<hsize_t> dims = dataset_dims(ds.get(), "progress/done");
  if (dims.size() != 1 || dims[0] != info.layout.units.size())
    throw InputError(file + ": '/progress/done' has shape " + shape_text(dims) + ", but the grid " +
                     shape_text(shape) + " in chunks of " + std::to_string(info.chunk_target) +
                     " cells has " + std::to_string(info.layout.units.size()) + " work units");
  info.done.assign(info.layout.units.size(), 0);
  if (!info.done.empty())
    check(H5Dread(ds.get(), H5T_NATIVE_UINT8, H5S_ALL, H5S_ALL, H5P_DEFAULT, info.done.data()),
          "reading '/progress/done'");
  for (std::uint8_t& d : info.done) d = d != 0;
  if (checksum_ds_out) {
    if (!link_exists(group.get(), kChecksumName))
      throw InputError(file + ": not a slipsweep result file (no dataset '/progress/checksum')");
    H5Obj sums = open_dataset(group.get(), kChecksumName);
    const std::vector<hsize_t> sdims = dataset_dims(sums.get(), "progress/checksum");
    if (sdims != dims)
      throw InputError(file + ": '/progress/checksum' has shape " + shape_text(sdims) +
                       ", '/progress/done' " + shape_text(dims));
    info.checksum.assign(info.layout.units.size(), 0);
    if (!info.checksum.empty())
      check(H5Dread(sums.get(), H5T_NATIVE_UINT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, info.checksum.data()),
            "reading '/progress/checksum'");
    *checksum_ds_out = std::move(sums);
  }
  if (done_ds_out) *done_ds_out = std::move(ds);
  return info;
}

/// Write `data` (one `mem_type` value per index) to the elements `at` of 1-D dataset `ds`.
void write_points(hid_t ds, const std::string& name, hid_t mem_type, const std::vector<hsize_t>& at,
                  const void* data) {
  if (at.empty()) return;
  const std::string what = "writing '/" + name + "'";
  H5Obj mem = simple_space({static_cast<hsize_t>(at.size())});
  H5Obj space = dataset_space(ds, name);
  check(H5Sselect_elements(space.get(), H5S_SELECT_SET, at.size(), at.data()), what);
  check(H5Dwrite(ds, mem_type, mem.get(), space.get(), H5P_DEFAULT, data), what);
}

/// Write done = 0 and checksum = 0 for `units`.
void clear_progress(hid_t done_ds, hid_t checksum_ds, const std::vector<hsize_t>& units) {
  const std::vector<std::uint64_t> zeros(units.size(), 0);
  write_points(done_ds, "progress/done", H5T_NATIVE_UINT64, units, zeros.data());
  write_points(checksum_ds, "progress/checksum", H5T_NATIVE_UINT64, units, zeros.data());
}

/// The part of the grid that work unit `unit` covers: one chunk, a hyperslab (nothing for 0 axes).
struct Slab {
  std::vector<hsize_t> start, count;
  std::size_t cells = 1;
};

Slab unit_slab(const std::vector<hsize_t>& shape, const ChunkLayout& layout, std::size_t unit) {
  const WorkUnit& u = layout.units[unit];
  const std::size_t rank = shape.size();
  Slab slab;
  slab.start.resize(rank);
  slab.count.resize(rank);
  std::size_t flat = u.begin;
  for (std::size_t d = rank; d-- > 0;) {
    slab.start[d] = flat % shape[d];
    flat /= shape[d];
  }
  for (std::size_t d = 0; d < rank; ++d) {
    slab.count[d] = std::min<hsize_t>(layout.chunk_dims[d], shape[d] - slab.start[d]);
    slab.cells *= static_cast<std::size_t>(slab.count[d]);
  }
  if (slab.cells != u.end - u.begin) throw std::logic_error("work unit is not one chunk of the layout");
  return slab;
}

/// Write (or read) `slab` of dataset `ds` from (into) `buf`, as `mem_type`.
void transfer_slab(bool write, hid_t ds, const std::string& name, hid_t mem_type, const Slab& slab, void* buf,
                   const std::string& what) {
  if (slab.start.empty()) {
    check(write ? H5Dwrite(ds, mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf)
                : H5Dread(ds, mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf),
          what);
    return;
  }
  H5Obj mem_space = simple_space(slab.count);
  H5Obj file_space = dataset_space(ds, name);
  check(H5Sselect_hyperslab(file_space.get(), H5S_SELECT_SET, slab.start.data(), nullptr, slab.count.data(),
                            nullptr),
        what);
  check(write ? H5Dwrite(ds, mem_type, mem_space.get(), file_space.get(), H5P_DEFAULT, buf)
              : H5Dread(ds, mem_type, mem_space.get(), file_space.get(), H5P_DEFAULT, buf),
        what);
}

/// Read `slab` of every field (kFields order, `fields`) back and return the FNV-1a of the bytes.
std::uint64_t read_back_checksum(const hid_t* fields, const Slab& slab, std::vector<unsigned char>& buf) {
  buf.resize(slab.cells * 8);
  std::uint64_t h = kFnvOffset;
  for (std::size_t i = 0; i < kFields.size(); ++i) {
    const std::string name(kFields[i].name);
    const TypeSpec spec = type_spec(kFields[i].type);
    transfer_slab(false, fields[i], name, spec.mem_type, slab, buf.data(), "reading back '" + name + "'");
    h = fnv1a_stored(h, buf.data(), slab.cells, spec.size);
  }
  return h;
}

/// Open field `info` of an open file and check its shape and type; InputError naming `file`.
H5Obj open_field(hid_t f, const std::string& file, const FieldInfo& info, const std::vector<hsize_t>& shape) {
  const std::string name(info.name);
  if (!link_exists(f, name.c_str()))
    throw InputError(file + ": not a complete slipsweep result file (no dataset '" + name + "')");
  H5Obj ds = open_dataset(f, name);
  const std::vector<hsize_t> dims = dataset_dims(ds.get(), name);
  if (dims != shape)
    throw InputError(file + ": dataset '" + name + "' has shape " + shape_text(dims) +
                     ", the sweep's grid is " + shape_text(shape));
  const TypeSpec spec = type_spec(info.type);
  H5Obj type{check_id(H5Dget_type(ds.get()), "reading the type of '" + name + "'"), H5Tclose};
  if (H5Tget_class(type.get()) != spec.cls || H5Tget_size(type.get()) != spec.size ||
      (spec.cls == H5T_INTEGER && H5Tget_sign(type.get()) != spec.sign))
    throw InputError(file + ": dataset '" + name + "' does not have the type of a slipsweep file");
  return ds;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// ResultFile

struct ResultFile::Impl {
  std::string path;
  std::string partial;
  Sweep sweep;                    ///< what the file is for (finish writes the canonical file)
  std::size_t chunk_target = 0;
  bool replace_existing = false;  ///< finish() may replace an existing `path`
  std::vector<hsize_t> shape;
  ChunkLayout layout;
  std::vector<std::uint8_t> done;  ///< in memory: committed or pending
  std::vector<std::pair<std::size_t, std::uint64_t>> pending;  ///< (unit, checksum) not yet committed
  std::size_t rejected = 0;
  bool finished = false;
  // Handles: destroyed in reverse order, so the datasets close before the file.
  H5Obj file;
  std::array<H5Obj, kFields.size()> fields;
  H5Obj done_ds;
  H5Obj checksum_ds;

  void build(const std::string& name);

  /// An unfinished file keeps the units written since the last checkpoint.
  ~Impl() {
    if (finished || !file || pending.empty()) return;
    try {
      commit();
    } catch (...) {  // the data may not be on disk: those units are recomputed on resume
    }
  }
  void close_objects() noexcept {
    checksum_ds.reset();
    done_ds.reset();
    for (H5Obj& f : fields) f.reset();
  }
  void open_check() const {
    if (finished || !file) throw std::logic_error(partial + ": the result file is already finished");
  }
  /// Flush HDF5's caches and fsync the file, so that what was written survives a power cut.
  void sync() {
    check(H5Fflush(file.get(), H5F_SCOPE_GLOBAL), "flushing (checkpoint)");
    void* handle = nullptr;
    check(H5Fget_vfd_handle(file.get(), H5P_DEFAULT, &handle), "getting the file descriptor");
    if (handle != nullptr && ::fsync(*static_cast<int*>(handle)) != 0)
      throw RuntimeError(std::string("fsync (checkpoint): ") + std::strerror(errno));
  }
  /// Sync the data, then write the pending units' checksums and flags, then sync again: a flag
  /// on disk always follows its data on disk.
  void commit() {
    if (pending.empty()) {
      check(H5Fflush(file.get(), H5F_SCOPE_GLOBAL), "flushing (checkpoint)");
      return;
    }
    sync();
    // One entry per unit, the last write winning.
    std::stable_sort(pending.begin(), pending.end(),
                     [](const auto& a, const auto& b) { return a.first < b.first; });
    std::vector<hsize_t> at;
    std::vector<std::uint64_t> sums;
    for (std::size_t i = 0; i < pending.size(); ++i)
      if (i + 1 == pending.size() || pending[i + 1].first != pending[i].first) {
        at.push_back(pending[i].first);
        sums.push_back(pending[i].second);
      }
    const std::vector<std::uint8_t> ones(at.size(), 1);
    write_points(checksum_ds.get(), "progress/checksum", H5T_NATIVE_UINT64, at, sums.data());
    write_points(done_ds.get(), "progress/done", H5T_NATIVE_UINT8, at, ones.data());
    sync();
    pending.clear();
  }
};

std::string coordinate_name(const Axis& axis) {
  return is_field_name(axis.name) ? "start_" + axis.name : axis.name;
}

/// Create the file `name` with the whole layout of the sweep (attributes, coordinates,
/// fields, progress; no object times, so that the same calls give the same bytes) and keep
/// its handles.
void ResultFile::Impl::build(const std::string& name) {
  if (H5Zfilter_avail(H5Z_FILTER_DEFLATE) <= 0 || H5Zfilter_avail(H5Z_FILTER_SHUFFLE) <= 0)
    throw RuntimeError("the HDF5 library has no deflate/shuffle filter");
  H5Obj fcpl = plist(H5P_FILE_CREATE, "creating a file creation property list");
  check(H5Pset_obj_track_times(fcpl.get(), false), "turning off object times");
  check(H5Pset_link_creation_order(fcpl.get(), H5P_CRT_ORDER_TRACKED | H5P_CRT_ORDER_INDEXED),
        "setting link creation order");
  check(H5Pset_attr_creation_order(fcpl.get(), H5P_CRT_ORDER_TRACKED | H5P_CRT_ORDER_INDEXED),
        "setting attribute creation order");
  H5Obj fapl = file_access(true);
  const hid_t fid = H5Fcreate(name.c_str(), H5F_ACC_TRUNC, fcpl.get(), fapl.get());
  if (fid < 0) throw RuntimeError("cannot create the file: " + h5_reason());
  file = H5Obj(fid, H5Fclose);
  const hid_t f = file.get();

  // Root attributes.
  write_attr_string(f, "title", sweep.name);
  write_attr_string(f, "sweep", sweep.normalized_json);
  write_attr_string(f, "slipsweep_version", SLIPSWEEP_VERSION);
  write_attr_string(f, "model_conventions", kModelConventions);
  write_attr_string(f, "Conventions", "CF-1.8");
  write_attr_u8(f, "complete", 0);

  H5Obj attr_order = plist(H5P_DATASET_CREATE, "creating a dataset creation property list");
  check(H5Pset_attr_creation_order(attr_order.get(), H5P_CRT_ORDER_TRACKED | H5P_CRT_ORDER_INDEXED),
        "setting attribute creation order");
  check(H5Pset_obj_track_times(attr_order.get(), false), "turning off object times");

  // Coordinates: one float64 dimension scale per axis.
  std::vector<H5Obj> coords;
  for (const Axis& axis : sweep.axes) {
    const std::string coord = coordinate_name(axis);
    const std::string what = "creating coordinate '" + coord + "'";
    H5Obj space = simple_space({static_cast<hsize_t>(axis.values.size())});
    H5Obj ds{check_id(H5Dcreate2(f, coord.c_str(), H5T_IEEE_F64LE, space.get(), H5P_DEFAULT,
                                 attr_order.get(), H5P_DEFAULT),
                      what),
             H5Dclose};
    check(H5Dwrite(ds.get(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, axis.values.data()),
          "writing coordinate '" + coord + "'");
    check(H5DSset_scale(ds.get(), coord.c_str()), "making '" + coord + "' a dimension scale");
    std::string long_name(param_info(axis.param).long_name);
    if (axis.name == "gamma_td_deg") long_name += " (degrees)";
    write_attr_string(ds.get(), "units", axis.units);
    write_attr_string(ds.get(), "long_name", long_name);
    coords.push_back(std::move(ds));
  }

  // Fields.
  const bool scalar = shape.empty();
  const std::vector<hsize_t> chunk = to_hsize(layout.chunk_dims);
  for (std::size_t i = 0; i < kFields.size(); ++i) {
    const FieldInfo& info = kFields[i];
    const std::string name(info.name);
    const std::string what = "creating dataset '" + name + "'";
    const TypeSpec spec = type_spec(info.type);
    const std::array<unsigned char, 8> fill = fill_bytes(info.type);
    H5Obj dcpl = plist(H5P_DATASET_CREATE, "creating a dataset creation property list");
    check(H5Pset_attr_creation_order(dcpl.get(), H5P_CRT_ORDER_TRACKED | H5P_CRT_ORDER_INDEXED), what);
    check(H5Pset_obj_track_times(dcpl.get(), false), what);
    if (!scalar) {
      check(H5Pset_chunk(dcpl.get(), static_cast<int>(chunk.size()), chunk.data()), what);
      check(H5Pset_shuffle(dcpl.get()), what);
      check(H5Pset_deflate(dcpl.get(), kDeflateLevel), what);
    }
    check(H5Pset_fill_value(dcpl.get(), spec.mem_type, fill.data()), what);
    H5Obj space = simple_space(shape);
    H5Obj ds{check_id(H5Dcreate2(f, name.c_str(), spec.file_type, space.get(), H5P_DEFAULT, dcpl.get(),
                                 H5P_DEFAULT),
                      what),
             H5Dclose};
    write_attr_string(ds.get(), "units", info.units);
    write_attr_string(ds.get(), "long_name", info.long_name);
    write_attr(ds.get(), "_FillValue", spec.file_type, spec.mem_type, fill.data());
    if (!info.flag_meanings.empty()) {
      std::vector<std::uint8_t> flags(word_count(info.flag_meanings));
      for (std::size_t k = 0; k < flags.size(); ++k) flags[k] = static_cast<std::uint8_t>(k);
      write_attr(ds.get(), "flag_values", H5T_STD_U8LE, H5T_NATIVE_UINT8, flags.data(), flags.size());
      write_attr_string(ds.get(), "flag_meanings", info.flag_meanings);
    }
    for (std::size_t a = 0; a < coords.size(); ++a)
      check(H5DSattach_scale(ds.get(), coords[a].get(), static_cast<unsigned>(a)),
            "attaching scale '" + coordinate_name(sweep.axes[a]) + "' to '" + name + "'");
    fields[i] = std::move(ds);
  }
  coords.clear();

  // Progress.
  H5Obj gcpl = plist(H5P_GROUP_CREATE, "creating a group creation property list");
  check(H5Pset_link_creation_order(gcpl.get(), H5P_CRT_ORDER_TRACKED | H5P_CRT_ORDER_INDEXED),
        "setting link creation order");
  check(H5Pset_obj_track_times(gcpl.get(), false), "turning off object times");
  H5Obj group{check_id(H5Gcreate2(f, kProgressGroup, H5P_DEFAULT, gcpl.get(), H5P_DEFAULT),
                       "creating group '/progress'"),
              H5Gclose};
  const std::uint64_t target = chunk_target;
  write_attr(group.get(), "chunk_target", H5T_STD_U64LE, H5T_NATIVE_UINT64, &target);
  H5Obj dcpl = plist(H5P_DATASET_CREATE, "creating a dataset creation property list");
  const std::uint8_t zero = 0;
  check(H5Pset_fill_value(dcpl.get(), H5T_NATIVE_UINT8, &zero), "creating '/progress/done'");
  check(H5Pset_obj_track_times(dcpl.get(), false), "creating '/progress/done'");
  H5Obj space = simple_space({static_cast<hsize_t>(layout.units.size())});
  done_ds = H5Obj(check_id(H5Dcreate2(group.get(), kDoneName, H5T_STD_U8LE, space.get(),
                                            H5P_DEFAULT, dcpl.get(), H5P_DEFAULT),
                                 "creating '/progress/done'"),
                        H5Dclose);
  check(H5Dwrite(done_ds.get(), H5T_NATIVE_UINT8, H5S_ALL, H5S_ALL, H5P_DEFAULT, done.data()),
        "writing '/progress/done'");
  write_attr_string(done_ds.get(), "long_name",
                    "1 when the results of the work unit (one chunk) are on disk");
  H5Obj sum_dcpl = plist(H5P_DATASET_CREATE, "creating a dataset creation property list");
  const std::uint64_t no_sum = 0;
  check(H5Pset_fill_value(sum_dcpl.get(), H5T_NATIVE_UINT64, &no_sum), "creating '/progress/checksum'");
  check(H5Pset_obj_track_times(sum_dcpl.get(), false), "creating '/progress/checksum'");
  checksum_ds = H5Obj(check_id(H5Dcreate2(group.get(), kChecksumName, H5T_STD_U64LE, space.get(),
                                                H5P_DEFAULT, sum_dcpl.get(), H5P_DEFAULT),
                                     "creating '/progress/checksum'"),
                            H5Dclose);
  const std::vector<std::uint64_t> no_sums(layout.units.size(), 0);
  check(H5Dwrite(checksum_ds.get(), H5T_NATIVE_UINT64, H5S_ALL, H5S_ALL, H5P_DEFAULT,
                 no_sums.data()),
        "writing '/progress/checksum'");
  write_attr_string(checksum_ds.get(), "long_name",
                    "64-bit FNV-1a of the work unit's stored bytes of every field in order (0: none)");
  check(H5Fflush(f, H5F_SCOPE_GLOBAL), "flushing the new file");
}

ResultFile::ResultFile(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
ResultFile::ResultFile(ResultFile&&) noexcept = default;
ResultFile& ResultFile::operator=(ResultFile&&) noexcept = default;
ResultFile::~ResultFile() = default;

const ChunkLayout& ResultFile::layout() const { return impl_->layout; }
const std::vector<std::uint8_t>& ResultFile::done() const { return impl_->done; }
std::size_t ResultFile::units_rejected() const { return impl_->rejected; }
std::uint64_t ResultFile::free_bytes() const {
  std::error_code ec;
  const fs::space_info info = fs::space(impl_->partial, ec);
  return ec ? std::numeric_limits<std::uint64_t>::max() : info.available;
}

ResultFile ResultFile::create(const std::string& path, const Sweep& sweep, bool force,
                              std::size_t chunk_target) {
  quiet_hdf5();
  const std::string partial = path + ".partial";
  std::error_code ec;
  if (!force && fs::exists(path, ec)) throw InputError(path + ": exists; use --force to overwrite");
  if (!force && fs::exists(partial, ec))
    throw InputError(partial +
                     ": an interrupted run exists; use --resume to continue it or --force to start over");
  check_names(path, sweep);

  const fs::path parent = fs::path(path).parent_path();
  if (!parent.empty() && !fs::is_directory(parent, ec)) {
    fs::create_directories(parent, ec);
    if (ec)
      throw RuntimeError(path + ": cannot create the directory '" + parent.string() + "': " + ec.message());
  }

  auto impl = std::make_unique<Impl>();
  impl->path = path;
  impl->partial = partial;
  impl->replace_existing = force;
  impl->shape = to_hsize(sweep.shape());
  if (chunk_target == 0) chunk_target = default_chunk_target(sweep.cell_count());
  impl->layout = chunk_layout(sweep.shape(), chunk_target);
  impl->done.assign(impl->layout.units.size(), 0);

  impl->sweep = sweep;
  impl->chunk_target = chunk_target;

  try {
    with_path(partial, [&] { impl->build(partial); });
  } catch (...) {
    impl.reset();  // close every handle first
    fs::remove(partial, ec);
    throw;
  }
  return ResultFile(std::move(impl));
}

ResultFile ResultFile::resume(const std::string& path, const Sweep& sweep) {
  quiet_hdf5();
  const std::string partial = path + ".partial";
  std::error_code ec;
  if (!fs::exists(partial, ec)) throw InputError(partial + ": nothing to resume (no interrupted run found)");
  check_names(path, sweep);

  auto impl = std::make_unique<Impl>();
  impl->path = path;
  impl->partial = partial;
  // create() refused an existing `path` unless forced, so one that exists now was forced over.
  impl->replace_existing = true;
  impl->shape = to_hsize(sweep.shape());

  const auto damaged = [&](const std::string& reason) {
    return InputError(partial + ": damaged, cannot be resumed (" + reason + "); delete it to start over");
  };
  try {
    H5Obj fapl = file_access(true);
    const hid_t fid = H5Fopen(partial.c_str(), H5F_ACC_RDWR, fapl.get());
    if (fid < 0) {
      const H5Failure why = h5_failure();
      if (why.lock)
        throw InputError(partial + ": cannot be opened for writing (" + why.reason +
                         "); is another slipsweep run still writing it?");
      throw damaged(why.reason);
    }
    impl->file = H5Obj(fid, H5Fclose);
    const hid_t f = impl->file.get();
    if (!has_attr(f, "sweep"))
      throw InputError(partial + ": not a slipsweep result file (no 'sweep' attribute)");
    const std::string stored = read_attr_string(f, "sweep");
    const std::string diff = describe_difference(stored, sweep.normalized_json);
    if (!diff.empty()) throw InputError(partial + ": the file was written for a different sweep: " + diff);
    for (std::size_t i = 0; i < kFields.size(); ++i)
      impl->fields[i] = open_field(f, partial, kFields[i], impl->shape);
    for (const Axis& axis : sweep.axes) {
      const std::string coord = coordinate_name(axis);
      if (!link_exists(f, coord.c_str()))
        throw InputError(partial + ": not a complete slipsweep result file (no coordinate '" + coord + "')");
    }
    DoneInfo progress = read_progress(f, partial, impl->shape, &impl->done_ds, &impl->checksum_ds);
    impl->layout = std::move(progress.layout);
    impl->done = std::move(progress.done);
    impl->sweep = sweep;
    impl->chunk_target = static_cast<std::size_t>(progress.chunk_target);
    // Every done unit must read back with its checksum; the others are recomputed and their
    // flags cleared on disk (so `status` does not count them).
    std::array<hid_t, kFields.size()> fields{};
    for (std::size_t i = 0; i < kFields.size(); ++i) fields[i] = impl->fields[i].get();
    std::vector<hsize_t> rejected;
    std::vector<unsigned char> buf;
    for (std::size_t u = 0; u < impl->done.size(); ++u) {
      if (!impl->done[u]) continue;
      bool ok = false;
      try {
        const Slab slab = unit_slab(impl->shape, impl->layout, u);
        ok = read_back_checksum(fields.data(), slab, buf) == progress.checksum[u];
      } catch (const RuntimeError&) {  // unreadable: as good as wrong
      }
      if (!ok) {
        impl->done[u] = 0;
        rejected.push_back(u);
      }
    }
    impl->rejected = rejected.size();
    clear_progress(impl->done_ds.get(), impl->checksum_ds.get(), rejected);
    // Running again: not complete until finish().
    write_attr_u8(f, "complete", 0);
    delete_attr_if_present(f, "summary");
    check(H5Fflush(f, H5F_SCOPE_GLOBAL), "flushing");
  } catch (const RuntimeError& e) {
    throw damaged(e.what());
  }
  return ResultFile(std::move(impl));
}

void ResultFile::write_unit(std::size_t unit, std::span<const RunResult> results) {
  Impl& m = *impl_;
  m.open_check();
  if (unit >= m.layout.units.size())
    throw std::out_of_range("write_unit: unit " + std::to_string(unit) + " of " +
                            std::to_string(m.layout.units.size()));
  const WorkUnit& u = m.layout.units[unit];
  const std::size_t n = u.end - u.begin;
  if (results.size() != n)
    throw std::invalid_argument("write_unit: unit " + std::to_string(unit) + " has " + std::to_string(n) +
                                " cells, got " + std::to_string(results.size()) + " results");
  with_path(m.partial, [&] {
    const Slab slab = unit_slab(m.shape, m.layout, unit);
    std::vector<unsigned char> buf(n * 8);
    std::uint64_t sum = kFnvOffset;
    for (std::size_t i = 0; i < kFields.size(); ++i) {
      const FieldInfo& info = kFields[i];
      const TypeSpec spec = type_spec(info.type);
      for (std::size_t j = 0; j < n; ++j) store(info.type, field_value(results[j], i), &buf[j * spec.size]);
      transfer_slab(true, m.fields[i].get(), std::string(info.name), spec.mem_type, slab, buf.data(),
                    "writing '" + std::string(info.name) + "' of work unit " + std::to_string(unit));
      sum = fnv1a_stored(sum, buf.data(), n, spec.size);
    }
    // The flag and checksum go to disk at the next checkpoint, after the data.
    m.pending.emplace_back(unit, sum);
  });
  m.done[unit] = 1;
}

void ResultFile::flush() {
  Impl& m = *impl_;
  m.open_check();
  with_path(m.partial, [&] { m.commit(); });
}

void ResultFile::finish() {
  Impl& m = *impl_;
  m.open_check();
  const std::string tmp = m.path + ".tmp";
  std::error_code ec;
  try {
    with_path(m.partial, [&] {
      m.commit();
      Impl out;
      out.sweep = m.sweep;
      out.chunk_target = m.chunk_target;
      out.shape = m.shape;
      out.layout = m.layout;
      out.done.assign(m.layout.units.size(), 0);
      out.build(tmp);
      // Copy every done unit in order, field by field; count outcomes and steps on the way.
      std::array<std::uint64_t, kOutcomeNames.size()> counts{};
      std::uint64_t cells = 0, steps = 0;
      std::vector<std::uint64_t> sums(m.layout.units.size(), 0);
      std::vector<unsigned char> buf;
      for (std::size_t u = 0; u < m.layout.units.size(); ++u) {
        if (!m.done[u]) continue;
        const Slab slab = unit_slab(m.shape, m.layout, u);
        std::uint64_t h = kFnvOffset;
        for (std::size_t i = 0; i < kFields.size(); ++i) {
          const FieldInfo& info = kFields[i];
          const std::string name(info.name);
          const TypeSpec spec = type_spec(info.type);
          buf.resize(slab.cells * spec.size);
          transfer_slab(false, m.fields[i].get(), name, spec.mem_type, slab, buf.data(), "reading '" + name + "'");
          transfer_slab(true, out.fields[i].get(), name, spec.mem_type, slab, buf.data(),
                        "writing '" + name + "' of the result");
          h = fnv1a_stored(h, buf.data(), slab.cells, spec.size);
          for (std::size_t j = 0; j < slab.cells; ++j) {
            if (info.name == "outcome" && buf[j] < counts.size()) ++counts[buf[j]];
            if (info.name == "steps") {
              std::uint64_t v;
              std::memcpy(&v, &buf[j * 8], 8);
              steps += v;
            }
          }
        }
        sums[u] = h;
        out.done[u] = 1;
        cells += slab.cells;
      }
      check(H5Dwrite(out.done_ds.get(), H5T_NATIVE_UINT8, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.done.data()),
            "writing '/progress/done'");
      check(H5Dwrite(out.checksum_ds.get(), H5T_NATIVE_UINT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, sums.data()),
            "writing '/progress/checksum'");
      std::string summary = "{\"cells\": " + std::to_string(cells) + ", \"outcome_counts\": {";
      for (std::size_t k = 0; k < counts.size(); ++k)
        summary += (k ? ", \"" : "\"") + std::string(kOutcomeNames[k]) + "\": " + std::to_string(counts[k]);
      summary += "}, \"rk4_steps\": " + std::to_string(steps) + "}";
      write_attr_string(out.file.get(), "summary", summary);
      write_attr_u8(out.file.get(), "complete", 1);
      out.close_objects();
      if (out.file.close() < 0) fail("closing " + tmp);
      m.close_objects();
      if (m.file.close() < 0) fail("closing the file");
    });
  } catch (...) {
    fs::remove(tmp, ec);
    throw;
  }
  m.finished = true;
  if (fs::exists(m.path, ec)) {
    if (!m.replace_existing)
      throw RuntimeError(m.path + ": appeared while the sweep ran; the result stays in " + m.partial);
    fs::remove(m.path, ec);
    if (ec) throw RuntimeError(m.path + ": cannot remove the old result: " + ec.message());
  }
  fs::rename(tmp, m.path, ec);
  if (ec) throw RuntimeError(tmp + ": cannot rename to " + m.path + ": " + ec.message());
  fs::remove(m.partial, ec);
}

// ---------------------------------------------------------------------------------------------
// Status

FileStatus read_status(const std::string& file) {
  quiet_hdf5();
  std::error_code ec;
  std::string name = file;
  if (!fs::exists(name, ec)) {
    if (fs::exists(file + ".partial", ec))
      name = file + ".partial";
    else
      throw InputError(file + ": no such result file (nor " + file + ".partial)");
  }
  return with_path(name, [&] {
    // No file lock: `status` may look at a file a running sweep is writing (it sees the last
    // checkpoint).
    H5Obj fapl = file_access(false);
    hid_t fid = H5Fopen(name.c_str(), H5F_ACC_RDONLY, fapl.get());
    if (fid < 0) {
      std::string reason = h5_reason();
      // Already open in this process by a ResultFile: HDF5 shares the file only when the access
      // properties match.
      H5Obj same_as_writer = file_access(true);
      fid = H5Fopen(name.c_str(), H5F_ACC_RDONLY, same_as_writer.get());
      if (fid < 0) throw InputError(name + ": cannot be read (" + reason + ")");
    }
    H5Obj f(fid, H5Fclose);
    if (!has_attr(f.get(), "sweep") || !has_attr(f.get(), "title"))
      throw InputError(name + ": not a slipsweep result file (no 'sweep' attribute)");
    FileStatus st;
    st.sweep_name = read_attr_string(f.get(), "title");
    const std::string first(kFields[0].name);
    if (!link_exists(f.get(), first.c_str()))
      throw InputError(name + ": not a complete slipsweep result file (no dataset '" + first + "')");
    std::vector<hsize_t> shape;
    {
      H5Obj ds = open_dataset(f.get(), first);
      shape = dataset_dims(ds.get(), first);
    }
    const DoneInfo progress = read_progress(f.get(), name, shape, nullptr);
    st.cells_total = 1;
    for (hsize_t n : shape) st.cells_total *= static_cast<std::size_t>(n);
    st.units_total = progress.layout.units.size();
    for (std::size_t u = 0; u < progress.done.size(); ++u)
      if (progress.done[u]) {
        ++st.units_done;
        st.cells_done += progress.layout.units[u].end - progress.layout.units[u].begin;
      }
    st.complete = has_attr(f.get(), "complete") && read_attr_u64(f.get(), "complete") == 1;
    return st;
  });
}

}  // namespace slipsweep
