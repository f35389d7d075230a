#pragma once
/// @file h5_util.hpp
/// The HDF5 utility layer shared by h5_output.cpp, h5_schema.cpp and h5_series.cpp: errors that
/// keep HDF5's own reason on one line, RAII handles, attributes, typed dataset and hyperslab
/// helpers, file access and a checked fsync. Knows nothing of sweeps or result fields.

#include <hdf5.h>

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "slipsweep/output.hpp"

namespace slipsweep::h5 {

// --- errors ----------------------------------------------------------------------------------

/// The current HDF5 error stack, reduced to one line.
struct Failure {
  std::string reason;  ///< the system error text when a low-level call reports one (prefixed by
                       ///< what failed), otherwise the innermost description
  bool lock = false;   ///< the file could not be locked (another process has it open)
};
Failure failure();
inline std::string reason() { return failure().reason; }

/// Throw RuntimeError("<what>: <HDF5's reason>"). Internal failures name the operation; the
/// public functions prefix the file path (with_path).
[[noreturn]] void fail(const std::string& what);
inline hid_t check_id(hid_t id, const std::string& what) {
  if (id < 0) fail(what);
  return id;
}
inline void check(herr_t status, const std::string& what) {
  if (status < 0) fail(what);
}
inline bool check_tri(htri_t t, const std::string& what) {
  if (t < 0) fail(what);
  return t > 0;
}

/// Turn off HDF5's automatic printing of error stacks (we report them ourselves) for the
/// calling thread: a thread-safe HDF5 keeps one error stack, and its setting, per thread, so every
/// thread that calls HDF5 does this first (with_path does it).
void quiet();

/// Run `body`, prefixing `file` to the RuntimeErrors it throws (and quiet() first).
template <class F>
auto with_path(const std::string& file, F&& body) {
  quiet();
  try {
    return body();
  } catch (const RuntimeError& e) {
    throw RuntimeError(file + ": " + e.what());
  }
}

// --- handles ---------------------------------------------------------------------------------

/// An owned HDF5 identifier, closed by its closer.
class Obj {
 public:
  using Closer = herr_t (*)(hid_t);
  Obj() = default;
  Obj(hid_t id, Closer closer) : id_(id), closer_(closer) {}
  Obj(Obj&& o) noexcept;
  Obj& operator=(Obj&& o) noexcept;
  Obj(const Obj&) = delete;
  Obj& operator=(const Obj&) = delete;
  ~Obj() { reset(); }

  hid_t get() const { return id_; }
  explicit operator bool() const { return id_ >= 0; }
  /// Close, ignoring failure (destructors, error paths).
  void reset() noexcept { (void)close(); }
  /// Close and return HDF5's status (checked where a failed close matters: a file being finished).
  herr_t close() noexcept;

 private:
  hid_t id_ = H5I_INVALID_HID;
  Closer closer_ = nullptr;
};

Obj plist(hid_t cls, const char* what);
/// A scalar dataspace for empty `dims`, else a simple one.
Obj simple_space(const std::vector<hsize_t>& dims);
Obj open_dataset(hid_t loc, const std::string& name);
Obj open_group(hid_t loc, const std::string& name);
Obj dataset_space(hid_t ds, const std::string& name);
/// Dimensions of a dataset (empty for a scalar dataset).
std::vector<hsize_t> dataset_dims(hid_t ds, const std::string& name);
bool link_exists(hid_t loc, const char* name);
std::string shape_text(const std::vector<hsize_t>& dims);

// --- files -----------------------------------------------------------------------------------

/// File access: 1.8 object format (large attributes go to dense storage; readable by HDF5 >= 1.8
/// and netCDF-4), "semi" close degree (closing a file with an object still open is an error, so a
/// leak cannot silently keep it open), sec2 driver, file locking as asked.
Obj file_access(bool use_locking);
/// Flush HDF5's caches of `file` and fsync its descriptor (sec2 driver; any other driver: the
/// path is opened and that descriptor synced), so that what was written survives a power cut.
void sync_file(hid_t file, const std::string& path);

// --- attributes ------------------------------------------------------------------------------

bool has_attr(hid_t obj, const char* name);
void delete_attr_if_present(hid_t obj, const char* name);
/// Create (or replace) attribute `name`: `n` elements (0: scalar) of `file_type` from `data`.
void write_attr(hid_t obj, const char* name, hid_t file_type, hid_t mem_type, const void* data, std::size_t n = 0);
/// A fixed-length, null-padded UTF-8 string attribute holding exactly `value`.
void write_attr_string(hid_t obj, const char* name, std::string_view value);
/// A fixed-length string attribute in HDF5's default (ASCII, null-terminated) string type.
void write_attr_cstring(hid_t obj, const char* name, std::string_view value);
void write_attr_u8(hid_t obj, const char* name, std::uint8_t v);
void write_attr_u64(hid_t obj, const char* name, std::uint64_t v);
void write_attr_f64(hid_t obj, const char* name, double v);
/// A string attribute (fixed-length or variable-length).
std::string read_attr_string(hid_t obj, const char* name);
/// A scalar (or one-element) integer attribute, converted to uint64.
std::uint64_t read_attr_u64(hid_t obj, const char* name);

// --- datasets --------------------------------------------------------------------------------

/// A box of an N-D dataset (nothing selected: the whole dataset, e.g. a scalar one).
struct Slab {
  std::vector<hsize_t> start, count;
  std::size_t cells = 1;
};
/// Write (`write`) or read `slab` of dataset `ds` from / into `buf`, as `mem_type`.
void transfer_slab(bool write, hid_t ds, const std::string& name, hid_t mem_type, const Slab& slab, void* buf,
                   const std::string& what);
/// Write `data` (one `mem_type` value per index) to the elements `at` of 1-D dataset `ds`.
void write_points(hid_t ds, const std::string& name, hid_t mem_type, const std::vector<hsize_t>& at,
                  const void* data);
/// Read (write) all of dataset `ds` as `mem_type`.
void read_all(hid_t ds, hid_t mem_type, void* buf, const std::string& what);
void write_all(hid_t ds, hid_t mem_type, const void* buf, const std::string& what);

}  // namespace slipsweep::h5
