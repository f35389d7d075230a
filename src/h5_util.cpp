/// @file h5_util.cpp
/// The HDF5 utility layer of h5_util.hpp.

#include "h5_util.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <utility>

namespace slipsweep::h5 {

// --- errors ----------------------------------------------------------------------------------

Failure failure() {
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
  Failure out;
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

void fail(const std::string& what) { throw RuntimeError(what + ": " + reason()); }

void quiet() {
  thread_local bool done = false;
  if (!done) done = H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr) >= 0;
}

// --- handles ---------------------------------------------------------------------------------

Obj::Obj(Obj&& o) noexcept : id_(std::exchange(o.id_, H5I_INVALID_HID)), closer_(o.closer_) {}
Obj& Obj::operator=(Obj&& o) noexcept {
  if (this != &o) {
    reset();
    id_ = std::exchange(o.id_, H5I_INVALID_HID);
    closer_ = o.closer_;
  }
  return *this;
}
herr_t Obj::close() noexcept {
  herr_t status = 0;
  if (id_ >= 0 && closer_) status = closer_(id_);
  id_ = H5I_INVALID_HID;
  return status;
}

Obj plist(hid_t cls, const char* what) { return {check_id(H5Pcreate(cls), what), H5Pclose}; }
Obj simple_space(const std::vector<hsize_t>& dims) {
  if (dims.empty()) return {check_id(H5Screate(H5S_SCALAR), "creating a dataspace"), H5Sclose};
  return {
      check_id(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr), "creating a dataspace"),
      H5Sclose};
}
Obj open_dataset(hid_t loc, const std::string& name) {
  return {check_id(H5Dopen2(loc, name.c_str(), H5P_DEFAULT), "opening dataset '" + name + "'"), H5Dclose};
}
Obj open_group(hid_t loc, const std::string& name) {
  return {check_id(H5Gopen2(loc, name.c_str(), H5P_DEFAULT), "opening group '/" + name + "'"), H5Gclose};
}
Obj dataset_space(hid_t ds, const std::string& name) {
  return {check_id(H5Dget_space(ds), "getting the dataspace of '" + name + "'"), H5Sclose};
}

std::vector<hsize_t> dataset_dims(hid_t ds, const std::string& name) {
  Obj space = dataset_space(ds, name);
  const int rank = H5Sget_simple_extent_ndims(space.get());
  if (rank < 0) fail("reading the shape of '" + name + "'");
  std::vector<hsize_t> dims(static_cast<std::size_t>(rank));
  if (rank > 0)
    check(H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr), "reading the shape of '" + name + "'");
  return dims;
}

bool link_exists(hid_t loc, const char* name) {
  return check_tri(H5Lexists(loc, name, H5P_DEFAULT), std::string("looking up '") + name + "'");
}

std::string shape_text(const std::vector<hsize_t>& dims) {
  std::string s = "[";
  for (std::size_t i = 0; i < dims.size(); ++i) s += (i ? ", " : "") + std::to_string(dims[i]);
  return s + "]";
}

// --- files -----------------------------------------------------------------------------------

Obj file_access(bool use_locking) {
  Obj fapl = plist(H5P_FILE_ACCESS, "creating a file access property list");
  check(H5Pset_fapl_sec2(fapl.get()), "selecting the sec2 file driver");
  check(H5Pset_libver_bounds(fapl.get(), H5F_LIBVER_V18, H5F_LIBVER_V18), "setting the file format");
  check(H5Pset_fclose_degree(fapl.get(), H5F_CLOSE_SEMI), "setting the close degree");
#if H5_VERSION_GE(1, 10, 7)
  check(H5Pset_file_locking(fapl.get(), use_locking, true), "setting file locking");
#else
  (void)use_locking;
#endif
  return fapl;
}

void sync_file(hid_t file, const std::string& path) {
  check(H5Fflush(file, H5F_SCOPE_GLOBAL), "flushing (checkpoint)");
  Obj fapl{check_id(H5Fget_access_plist(file), "getting the file access properties"), H5Pclose};
  const hid_t driver = check_id(H5Pget_driver(fapl.get()), "getting the file driver");
  int fd = -1;
  bool own = false;
  if (driver == H5FD_SEC2) {  // the sec2 driver's handle is a pointer to its POSIX descriptor
    void* handle = nullptr;
    check(H5Fget_vfd_handle(file, H5P_DEFAULT, &handle), "getting the file descriptor");
    if (handle == nullptr) throw RuntimeError("getting the file descriptor: the driver returned none");
    fd = *static_cast<const int*>(handle);
  } else {  // another driver: sync the file through a descriptor of our own
    fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) throw RuntimeError(std::string("opening for fsync: ") + std::strerror(errno));
    own = true;
  }
  const int rc = ::fsync(fd);
  const int err = errno;
  if (own) ::close(fd);
  if (rc != 0) throw RuntimeError(std::string("fsync (checkpoint): ") + std::strerror(err));
}

// --- attributes ------------------------------------------------------------------------------

bool has_attr(hid_t obj, const char* name) {
  return check_tri(H5Aexists(obj, name), std::string("looking up attribute '") + name + "'");
}

void delete_attr_if_present(hid_t obj, const char* name) {
  if (has_attr(obj, name)) check(H5Adelete(obj, name), std::string("deleting attribute '") + name + "'");
}

void write_attr(hid_t obj, const char* name, hid_t file_type, hid_t mem_type, const void* data, std::size_t n) {
  const std::string what = std::string("writing attribute '") + name + "'";
  delete_attr_if_present(obj, name);
  Obj space = simple_space(n == 0 ? std::vector<hsize_t>{} : std::vector<hsize_t>{static_cast<hsize_t>(n)});
  Obj attr{check_id(H5Acreate2(obj, name, file_type, space.get(), H5P_DEFAULT, H5P_DEFAULT), what), H5Aclose};
  check(H5Awrite(attr.get(), mem_type, data), what);
}

namespace {
void write_fixed_string(hid_t obj, const char* name, std::string_view value, bool utf8_nullpad) {
  const std::string what = std::string("writing attribute '") + name + "'";
  const std::size_t size = std::max<std::size_t>(value.size(), 1);
  Obj type{check_id(H5Tcopy(H5T_C_S1), what), H5Tclose};
  check(H5Tset_size(type.get(), size), what);
  if (utf8_nullpad) {
    check(H5Tset_strpad(type.get(), H5T_STR_NULLPAD), what);
    check(H5Tset_cset(type.get(), H5T_CSET_UTF8), what);
  }
  std::string buf(value);
  buf.resize(size, '\0');
  write_attr(obj, name, type.get(), type.get(), buf.data());
}
}  // namespace

void write_attr_string(hid_t obj, const char* name, std::string_view value) {
  write_fixed_string(obj, name, value, true);
}
void write_attr_cstring(hid_t obj, const char* name, std::string_view value) {
  write_fixed_string(obj, name, value, false);
}
void write_attr_u8(hid_t obj, const char* name, std::uint8_t v) {
  write_attr(obj, name, H5T_STD_U8LE, H5T_NATIVE_UINT8, &v);
}
void write_attr_u64(hid_t obj, const char* name, std::uint64_t v) {
  write_attr(obj, name, H5T_STD_U64LE, H5T_NATIVE_UINT64, &v);
}
void write_attr_f64(hid_t obj, const char* name, double v) {
  write_attr(obj, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, &v);
}

namespace {
/// An open attribute holding one value of an HDF5 type class, with its file type.
struct SingleAttr {
  Obj attr;
  Obj type;
};

/// Open attribute `name` of `obj`; a one-line error "<what>: not <kind>" unless it is of type
/// class `cls`, "<what>: not <single>" unless it holds exactly one value.
SingleAttr open_single_attr(hid_t obj, const char* name, H5T_class_t cls, const char* kind, const char* single,
                            const std::string& what) {
  Obj attr{check_id(H5Aopen(obj, name, H5P_DEFAULT), what), H5Aclose};
  Obj type{check_id(H5Aget_type(attr.get()), what), H5Tclose};
  if (H5Tget_class(type.get()) != cls) throw RuntimeError(what + ": not " + kind);
  Obj space{check_id(H5Aget_space(attr.get()), what), H5Sclose};
  if (H5Sget_simple_extent_npoints(space.get()) != 1) throw RuntimeError(what + ": not " + single);
  return {std::move(attr), std::move(type)};
}
}  // namespace

std::string read_attr_string(hid_t obj, const char* name) {
  const std::string what = std::string("reading attribute '") + name + "'";
  const SingleAttr a = open_single_attr(obj, name, H5T_STRING, "a string attribute", "a single string", what);
  if (check_tri(H5Tis_variable_str(a.type.get()), what)) {
    Obj mem{check_id(H5Tcopy(H5T_C_S1), what), H5Tclose};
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
  Obj mem{check_id(H5Tget_native_type(a.type.get(), H5T_DIR_DEFAULT), what), H5Tclose};
  std::string buf(size, '\0');
  check(H5Aread(a.attr.get(), mem.get(), buf.data()), what);
  buf.resize(strnlen(buf.data(), size));
  return buf;
}

std::uint64_t read_attr_u64(hid_t obj, const char* name) {
  const std::string what = std::string("reading attribute '") + name + "'";
  const SingleAttr a = open_single_attr(obj, name, H5T_INTEGER, "an integer", "a single value", what);
  std::uint64_t v = 0;
  check(H5Aread(a.attr.get(), H5T_NATIVE_UINT64, &v), what);
  return v;
}

// --- datasets --------------------------------------------------------------------------------

void transfer_slab(bool write, hid_t ds, const std::string& name, hid_t mem_type, const Slab& slab, void* buf,
                   const std::string& what) {
  if (slab.start.empty()) {
    check(write ? H5Dwrite(ds, mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf)
                : H5Dread(ds, mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf),
          what);
    return;
  }
  Obj mem_space = simple_space(slab.count);
  Obj file_space = dataset_space(ds, name);
  check(H5Sselect_hyperslab(file_space.get(), H5S_SELECT_SET, slab.start.data(), nullptr, slab.count.data(),
                            nullptr),
        what);
  check(write ? H5Dwrite(ds, mem_type, mem_space.get(), file_space.get(), H5P_DEFAULT, buf)
              : H5Dread(ds, mem_type, mem_space.get(), file_space.get(), H5P_DEFAULT, buf),
        what);
}

void write_points(hid_t ds, const std::string& name, hid_t mem_type, const std::vector<hsize_t>& at,
                  const void* data) {
  if (at.empty()) return;
  const std::string what = "writing '/" + name + "'";
  Obj mem = simple_space({static_cast<hsize_t>(at.size())});
  Obj space = dataset_space(ds, name);
  check(H5Sselect_elements(space.get(), H5S_SELECT_SET, at.size(), at.data()), what);
  check(H5Dwrite(ds, mem_type, mem.get(), space.get(), H5P_DEFAULT, data), what);
}

void read_all(hid_t ds, hid_t mem_type, void* buf, const std::string& what) {
  check(H5Dread(ds, mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf), what);
}
void write_all(hid_t ds, hid_t mem_type, const void* buf, const std::string& what) {
  check(H5Dwrite(ds, mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf), what);
}

}  // namespace slipsweep::h5
