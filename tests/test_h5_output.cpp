// The HDF5 result file (output.hpp): written by ResultFile, read back here with the HDF5 C API
// and compared with the values the test put in (a known function of the flat cell index) and
// with the layout docs/file-format.md documents.

#include <hdf5.h>
#include <hdf5_hl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <catch2/catch.hpp>
#include <cmath>
#include <condition_variable>
#include <csignal>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <mutex>
#include <numbers>
#include <string>
#include <thread>
#include <vector>

#include "../src/h5_result.hpp"  // the protocol layer below ResultFile (ChunkSource, sync_file)
#include "slipsweep/fields.hpp"
#include "slipsweep/output.hpp"
#include "slipsweep/sweep.hpp"
#include "support/message_of.hpp"
#include "support/synthetic.hpp"
#include "support/temp_dir.hpp"

namespace fs = std::filesystem;
using namespace slipsweep;
using TempDir = slipsweep::test::TempDir;

namespace {

// --- fixtures ---------------------------------------------------------------------------------


const std::string kPlaneJson =
    R"({"name":"h5_plane","model":{"m":80,"l0":1,"g":9.81,"k":20000,"c":0,"tau":0,)"
    R"("gamma_td_deg":22,"energy":1860,"apex_height":1},)"
    R"("axes":[{"name":"k","values":[15000,20000,25000]},)"
    R"({"name":"gamma_td_deg","values":[18,20,22,24,26]}],)"
    R"("integrator":{"dt":0.0001,"event_tol":1e-12,"stance_timeout_periods":10},)"
    R"("classify":{"max_strides":100,"max_period":8,"periodic_tol":1e-09,"max_apex_height":10}})";

/// k = 15, 20, 25 kN/m x gamma_td = 18..26 degrees (shape 3 x 5).
Sweep plane_sweep() {
  Sweep s;
  s.name = "h5_plane";
  s.axes = {Axis{"k", Param::k, 1.0, "N m-1", {15000, 20000, 25000}},
            Axis{"gamma_td_deg", Param::gamma_td, std::numbers::pi / 180, "degree", {18, 20, 22, 24, 26}}};
  s.normalized_json = kPlaneJson;
  return s;
}

/// k (2) x gamma_td_deg (3) x energy (5): chunks that span rows of a 3-D grid.
Sweep cube_sweep(const std::string& json) {
  Sweep s;
  s.name = "h5_cube";
  s.axes = {Axis{"k", Param::k, 1.0, "N m-1", {18000, 22000}},
            Axis{"gamma_td_deg", Param::gamma_td, std::numbers::pi / 180, "degree", {20, 22, 24}},
            Axis{"energy", Param::energy, 1.0, "J", {1700, 1800, 1900, 2000, 2100}}};
  s.normalized_json = json;
  return s;
}
const std::string kCubeJson =
    R"({"name":"h5_cube","model":{"m":80,"l0":1},"axes":[{"name":"k","values":[18000,22000]},)"
    R"({"name":"gamma_td_deg","values":[20,22,24]},{"name":"energy","values":[1700,1800,1900,2000,2100]}]})";

// The synthetic records of every cell (support/synthetic.hpp).
using namespace slipsweep::test;

// --- HDF5 reading (independent of h5_output.cpp) ----------------------------------------------

struct Id {
  hid_t id;
  herr_t (*closer)(hid_t);
  Id(hid_t i, herr_t (*c)(hid_t)) : id(i), closer(c) { REQUIRE(i >= 0); }
  Id(const Id&) = delete;
  Id& operator=(const Id&) = delete;
  ~Id() { closer(id); }
  operator hid_t() const { return id; }
};

Id open_ro(const std::string& path) { return {H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose}; }
Id dset(hid_t f, const std::string& name) { return {H5Dopen2(f, name.c_str(), H5P_DEFAULT), H5Dclose}; }

std::vector<hsize_t> dims_of(hid_t ds) {
  Id space(H5Dget_space(ds), H5Sclose);
  std::vector<hsize_t> d(static_cast<std::size_t>(H5Sget_simple_extent_ndims(space)));
  if (!d.empty()) H5Sget_simple_extent_dims(space, d.data(), nullptr);
  return d;
}

template <class T>
std::vector<T> read_all(hid_t f, const std::string& name, hid_t mem_type) {
  Id ds = dset(f, name);
  Id space(H5Dget_space(ds), H5Sclose);
  std::vector<T> v(static_cast<std::size_t>(H5Sget_simple_extent_npoints(space)));
  REQUIRE(H5Dread(ds, mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()) >= 0);
  return v;
}

bool has_attr(hid_t obj, const char* name) { return H5Aexists(obj, name) > 0; }

std::string str_attr(hid_t obj, const char* name) {
  INFO("attribute " << name);
  REQUIRE(has_attr(obj, name));
  Id a(H5Aopen(obj, name, H5P_DEFAULT), H5Aclose);
  Id t(H5Aget_type(a), H5Tclose);
  REQUIRE(H5Tget_class(t) == H5T_STRING);
  REQUIRE(H5Tis_variable_str(t) == 0);  // fixed-length strings
  std::string s(H5Tget_size(t), '\0');
  REQUIRE(H5Aread(a, t, s.data()) >= 0);
  s.resize(std::strlen(s.c_str()));
  return s;
}

template <class T>
std::vector<T> num_attr(hid_t obj, const char* name, hid_t mem_type, hid_t expect_file_type) {
  INFO("attribute " << name);
  REQUIRE(has_attr(obj, name));
  Id a(H5Aopen(obj, name, H5P_DEFAULT), H5Aclose);
  Id t(H5Aget_type(a), H5Tclose);
  CHECK(H5Tequal(t, expect_file_type) > 0);
  Id space(H5Aget_space(a), H5Sclose);
  std::vector<T> v(static_cast<std::size_t>(H5Sget_simple_extent_npoints(space)));
  REQUIRE(H5Aread(a, mem_type, v.data()) >= 0);
  return v;
}

/// Every field of every cell: the synthetic value where `written`, the missing value elsewhere.
/// The HDF5 native and file (little-endian) types of a stored type.
hid_t native_type_of(FieldType t) {
  return t == FieldType::u8 ? H5T_NATIVE_UINT8 : t == FieldType::u32 ? H5T_NATIVE_UINT32
                           : t == FieldType::u64 ? H5T_NATIVE_UINT64 : H5T_NATIVE_DOUBLE;
}
hid_t file_type_of(FieldType t) {
  return t == FieldType::u8 ? H5T_STD_U8LE : t == FieldType::u32 ? H5T_STD_U32LE
                           : t == FieldType::u64 ? H5T_STD_U64LE : H5T_IEEE_F64LE;
}
/// The documented missing value of a stored type: NaN, or the type's maximum.
template <class T>
T missing_value() {
  if constexpr (std::is_floating_point_v<T>) return std::numeric_limits<T>::quiet_NaN();
  else return std::numeric_limits<T>::max();
}

void check_values(hid_t f, const std::vector<bool>& written) {
  const std::size_t n = written.size();
  const auto outcome = read_all<std::uint8_t>(f, "outcome", H5T_NATIVE_UINT8);
  const auto reason = read_all<std::uint8_t>(f, "reason", H5T_NATIVE_UINT8);
  const auto period = read_all<std::uint8_t>(f, "period", H5T_NATIVE_UINT8);
  const auto strides = read_all<std::uint32_t>(f, "strides", H5T_NATIVE_UINT32);
  const auto height = read_all<double>(f, "apex_height", H5T_NATIVE_DOUBLE);
  const auto speed = read_all<double>(f, "apex_speed", H5T_NATIVE_DOUBLE);
  const auto steps = read_all<std::uint64_t>(f, "steps", H5T_NATIVE_UINT64);
  REQUIRE(outcome.size() == n);
  REQUIRE(steps.size() == n);
  // Every field of the table (the named ones again, and those added later): its stored value,
  // or the type's missing value (NaN, the maximum) in a cell not written.
  std::size_t index = 0;
  for_each_field([&](const FieldInfo& info, auto access) {
    using Stored = typename decltype(access)::Stored;
    INFO("field " << info.name);
    REQUIRE(info.name == kFields[index++].name);
    const auto values = read_all<Stored>(f, std::string(info.name).c_str(), native_type_of(info.type));
    REQUIRE(values.size() == n);
    for (std::size_t i = 0; i < n; ++i) {
      INFO("flat cell " << i);
      const Stored want = written[i] ? access.get(synthetic(i)) : missing_value<Stored>();
      CHECK(std::memcmp(&values[i], &want, sizeof want) == 0);
    }
  });
  for (std::size_t i = 0; i < n; ++i) {
    INFO("flat cell " << i << (written[i] ? " (written)" : " (not written)"));
    if (written[i]) {
      CHECK(outcome[i] == outcome_at(i));
      CHECK(reason[i] == reason_at(i));
      CHECK(period[i] == period_at(i));
      CHECK(strides[i] == strides_at(i));
      CHECK(height[i] == height_at(i));
      CHECK(speed[i] == speed_at(i));
      CHECK(steps[i] == steps_at(i));
    } else {
      CHECK(outcome[i] == 255);
      CHECK(reason[i] == 255);
      CHECK(period[i] == 255);
      CHECK(strides[i] == 4294967295u);
      CHECK(std::isnan(height[i]));
      CHECK(std::isnan(speed[i]));
      CHECK(steps[i] == 18446744073709551615ull);
    }
  }
}

std::vector<std::uint8_t> done_flags(hid_t f) {
  return read_all<std::uint8_t>(f, "progress/done", H5T_NATIVE_UINT8);
}
std::vector<std::uint64_t> checksums(hid_t f) {
  return read_all<std::uint64_t>(f, "progress/checksum", H5T_NATIVE_UINT64);
}

/// 64-bit FNV-1a of the little-endian bytes the synthetic cells [begin, end) store, field by
/// field in table order (each value's bytes from its integer bits, least significant first).
std::uint64_t expected_checksum(std::size_t begin, std::size_t end) {
  std::uint64_t h = 14695981039346656037ull;
  const auto bytes = [&](std::uint64_t v, std::size_t size) {
    for (std::size_t b = 0; b < size; ++b) h = (h ^ ((v >> (8 * b)) & 0xFF)) * 1099511628211ull;
  };
  for_each_field([&](const FieldInfo& info, auto access) {
    for (std::size_t f = begin; f < end; ++f) {
      const auto v = access.get(synthetic(f));
      std::uint64_t u = 0;
      std::memcpy(&u, &v, sizeof v);
      bytes(u, field_bytes(info.type));
    }
  });
  return h;
}

/// What is on disk now (what a kill -9 would leave): a byte copy opened on its own.
std::string disk_copy(const std::string& partial, const std::string& copy) {
  fs::copy_file(partial, copy, fs::copy_options::overwrite_existing);
  return copy;
}

using slipsweep::test::message_of;

}  // namespace

// ---------------------------------------------------------------------------------------------

TEST_CASE("h5: a finished 3 x 5 sweep has the documented layout and every value", "[h5]") {
  TempDir tmp;
  const std::string path = tmp.file("sub/dir/plane.h5");  // the directories do not exist yet
  const Sweep sweep = plane_sweep();
  {
    ResultFile file = ResultFile::create(path, sweep, false, 4);
    // Last axis (5) exceeds the target (4): chunks (1, 4), cut at each row's end.
    REQUIRE(file.layout().chunk_dims == std::vector<std::size_t>{1, 4});
    const std::vector<std::pair<std::size_t, std::size_t>> expect{{0, 4},  {4, 5},   {5, 9},
                                                                  {9, 10}, {10, 14}, {14, 15}};
    REQUIRE(file.layout().units.size() == expect.size());
    for (std::size_t u = 0; u < expect.size(); ++u) {
      CHECK(file.layout().units[u].begin == expect[u].first);
      CHECK(file.layout().units[u].end == expect[u].second);
    }
    CHECK(file.done() == std::vector<std::uint8_t>(6, 0));
    CHECK(fs::exists(path + ".partial"));
    CHECK_FALSE(fs::exists(path));
    for (std::size_t u : {3, 0, 5, 1, 4, 2}) write_unit(file, u);  // any order
    CHECK(file.done() == std::vector<std::uint8_t>(6, 1));
    file.flush();
    file.finish();
  }
  CHECK_FALSE(fs::exists(path + ".partial"));
  REQUIRE(fs::exists(path));

  const FileStatus st = read_status(path);
  CHECK(st.sweep_name == "h5_plane");
  CHECK(st.cells_total == 15);
  CHECK(st.cells_done == 15);
  CHECK(st.units_total == 6);
  CHECK(st.units_done == 6);
  CHECK(st.complete);

  Id f = open_ro(path);
  check_values(f, std::vector<bool>(15, true));

  // Root attributes.
  CHECK(str_attr(f, "title") == "h5_plane");
  CHECK(str_attr(f, "sweep") == kPlaneJson);
  CHECK(str_attr(f, "slipsweep_version") == SLIPSWEEP_VERSION);
  CHECK(str_attr(f, "Conventions") == "CF-1.8");
  CHECK(str_attr(f, "model_conventions") ==
        "SLIP point mass on a massless spring leg (docs/model.md of slipsweep " SLIPSWEEP_VERSION
        "): gamma_td from vertical with the foot ahead "
        "(+x); stance state relative to the foot; apex = vertex of the flight parabola; energy = m v^2/2 + "
        "m g y + k (l-l0)^2/2; outcome/reason as CF flags");
  {  // The summary is computed from the data: count the synthetic values independently.
    std::array<std::uint64_t, 4> counts{};
    std::uint64_t steps = 0;
    for (std::size_t c = 0; c < 15; ++c) ++counts[outcome_at(c)], steps += steps_at(c);
    const std::string expected = "{\"cells\":15,\"outcome_counts\":{\"periodic\":" + std::to_string(counts[0]) +
                                 ",\"fall\":" + std::to_string(counts[1]) + ",\"diverging\":" +
                                 std::to_string(counts[2]) + ",\"invalid\":" + std::to_string(counts[3]) +
                                 "},\"rk4_steps\":" + std::to_string(steps) + "}";
    CHECK(str_attr(f, "summary") == expected);
  }
  CHECK(num_attr<std::uint8_t>(f, "complete", H5T_NATIVE_UINT8, H5T_STD_U8LE) ==
        std::vector<std::uint8_t>{1});

  // Progress.
  CHECK(done_flags(f) == std::vector<std::uint8_t>(6, 1));
  {
    Id g(H5Gopen2(f, "progress", H5P_DEFAULT), H5Gclose);
    CHECK(num_attr<std::uint64_t>(g, "chunk_target", H5T_NATIVE_UINT64, H5T_STD_U64LE) ==
          std::vector<std::uint64_t>{4});
    Id d = dset(f, "progress/done");
    Id t(H5Dget_type(d), H5Tclose);
    CHECK(H5Tequal(t, H5T_STD_U8LE) > 0);
  }

  // Coordinates: float64 dimension scales with units and long_name.
  Id k = dset(f, "k");
  Id g = dset(f, "gamma_td_deg");
  CHECK(read_all<double>(f, "k", H5T_NATIVE_DOUBLE) == std::vector<double>{15000, 20000, 25000});
  CHECK(read_all<double>(f, "gamma_td_deg", H5T_NATIVE_DOUBLE) == std::vector<double>{18, 20, 22, 24, 26});
  for (hid_t c : {k.id, g.id}) {
    Id t(H5Dget_type(c), H5Tclose);
    CHECK(H5Tequal(t, H5T_IEEE_F64LE) > 0);
    CHECK(H5DSis_scale(c) > 0);
  }
  char scale_name[64] = {};
  REQUIRE(H5DSget_scale_name(k, scale_name, sizeof scale_name) > 0);
  CHECK(std::string(scale_name) == "k");
  REQUIRE(H5DSget_scale_name(g, scale_name, sizeof scale_name) > 0);
  CHECK(std::string(scale_name) == "gamma_td_deg");
  CHECK(str_attr(k, "units") == "N m-1");
  CHECK(str_attr(k, "long_name") == "leg stiffness");
  CHECK(str_attr(g, "units") == "degree");
  CHECK(str_attr(g, "long_name") == "touchdown leg angle from vertical (degrees)");

  // Fields: type, shape, chunks, filters, fill value, attributes, attached scales.
  // The fields of the first files keep their names, types and order (new fields are appended).
  const FieldType first_types[7] = {FieldType::u8,  FieldType::u8,  FieldType::u8, FieldType::u32,
                                    FieldType::f64, FieldType::f64, FieldType::u64};
  const char* first_names[7] = {"outcome", "reason", "period", "strides", "apex_height", "apex_speed", "steps"};
  REQUIRE(kFields.size() >= 7);
  for (std::size_t i = 0; i < 7; ++i) {
    CHECK(kFields[i].name == first_names[i]);
    CHECK(kFields[i].type == first_types[i]);
  }
  for (std::size_t i = 0; i < kFields.size(); ++i) {
    const std::string name(kFields[i].name);
    INFO("field " << name);
    Id ds = dset(f, name.c_str());
    Id t(H5Dget_type(ds), H5Tclose);
    CHECK(H5Tequal(t, file_type_of(kFields[i].type)) > 0);
    CHECK(dims_of(ds) == std::vector<hsize_t>{3, 5});
    Id dcpl(H5Dget_create_plist(ds), H5Pclose);
    REQUIRE(H5Pget_layout(dcpl) == H5D_CHUNKED);
    hsize_t chunk[2] = {};
    REQUIRE(H5Pget_chunk(dcpl, 2, chunk) == 2);
    CHECK(chunk[0] == 1);
    CHECK(chunk[1] == 4);
    REQUIRE(H5Pget_nfilters(dcpl) == 2);
    unsigned flags = 0, cd[4] = {};
    std::size_t ncd = 4;
    CHECK(H5Pget_filter2(dcpl, 0, &flags, &ncd, cd, 0, nullptr, nullptr) == H5Z_FILTER_SHUFFLE);
    ncd = 4;
    CHECK(H5Pget_filter2(dcpl, 1, &flags, &ncd, cd, 0, nullptr, nullptr) == H5Z_FILTER_DEFLATE);
    CHECK(ncd == 1);
    CHECK(cd[0] == 4);
    CHECK(str_attr(ds, "units") == kFields[i].units);
    CHECK(str_attr(ds, "long_name") == kFields[i].long_name);
    CHECK(H5DSis_attached(ds, k, 0) > 0);
    CHECK(H5DSis_attached(ds, g, 1) > 0);
    CHECK(H5DSis_attached(ds, k, 1) == 0);
    // The fill value of the dataset and the _FillValue attribute, in the dataset's own type.
    if (kFields[i].type == FieldType::u8) {
      std::uint8_t fill = 0;
      REQUIRE(H5Pget_fill_value(dcpl, H5T_NATIVE_UINT8, &fill) >= 0);
      CHECK(fill == 255);
      CHECK(num_attr<std::uint8_t>(ds, "_FillValue", H5T_NATIVE_UINT8, H5T_STD_U8LE) ==
            std::vector<std::uint8_t>{255});
    } else if (kFields[i].type == FieldType::u32) {
      std::uint32_t fill = 0;
      REQUIRE(H5Pget_fill_value(dcpl, H5T_NATIVE_UINT32, &fill) >= 0);
      CHECK(fill == 4294967295u);
      CHECK(num_attr<std::uint32_t>(ds, "_FillValue", H5T_NATIVE_UINT32, H5T_STD_U32LE) ==
            std::vector<std::uint32_t>{4294967295u});
    } else if (kFields[i].type == FieldType::u64) {
      std::uint64_t fill = 0;
      REQUIRE(H5Pget_fill_value(dcpl, H5T_NATIVE_UINT64, &fill) >= 0);
      CHECK(fill == 18446744073709551615ull);
      CHECK(num_attr<std::uint64_t>(ds, "_FillValue", H5T_NATIVE_UINT64, H5T_STD_U64LE) ==
            std::vector<std::uint64_t>{18446744073709551615ull});
    } else {
      double fill = 0;
      REQUIRE(H5Pget_fill_value(dcpl, H5T_NATIVE_DOUBLE, &fill) >= 0);
      CHECK(std::isnan(fill));
      const auto v = num_attr<double>(ds, "_FillValue", H5T_NATIVE_DOUBLE, H5T_IEEE_F64LE);
      REQUIRE(v.size() == 1);
      CHECK(std::isnan(v[0]));
    }
    if (i >= 2) {
      CHECK_FALSE(has_attr(ds, "flag_values"));
      CHECK_FALSE(has_attr(ds, "flag_meanings"));
    }
  }
  CHECK(str_attr(dset(f, "apex_speed"), "units") == "m s-1");
  CHECK(str_attr(dset(f, "apex_height"), "units") == "m");
  // CF flags.
  {
    Id o = dset(f, "outcome");
    CHECK(num_attr<std::uint8_t>(o, "flag_values", H5T_NATIVE_UINT8, H5T_STD_U8LE) ==
          std::vector<std::uint8_t>{0, 1, 2, 3});
    CHECK(str_attr(o, "flag_meanings") == "periodic fall diverging invalid");
    Id r = dset(f, "reason");
    // The reasons 0..8 as documented; reasons appended to outcome.hpp later follow them.
    const auto values = num_attr<std::uint8_t>(r, "flag_values", H5T_NATIVE_UINT8, H5T_STD_U8LE);
    REQUIRE(values.size() == kReasonNames.size());
    REQUIRE(values.size() >= 9);
    for (std::size_t k = 0; k < values.size(); ++k) CHECK(values[k] == k);
    const std::string documented = "periodic flight_ground stance_ground backward budget unbounded stance_timeout no_start converging";
    const std::string meanings = str_attr(r, "flag_meanings");
    CHECK(meanings.substr(0, documented.size()) == documented);
    CHECK((meanings.size() == documented.size() || meanings[documented.size()] == ' '));
  }
}

TEST_CASE("h5: an interrupted 3-D sweep resumes with its done flags and missing cells", "[h5]") {
  TempDir tmp;
  const std::string path = tmp.file("cube.h5");
  const Sweep sweep = cube_sweep(kCubeJson);
  // Shape (2, 3, 5), target 10: chunks (1, 2, 5); units [0,10) [10,15) [15,25) [25,30).
  {
    ResultFile file = ResultFile::create(path, sweep, false, 10);
    REQUIRE(file.layout().chunk_dims == std::vector<std::size_t>{1, 2, 5});
    REQUIRE(file.layout().units.size() == 4);
    CHECK(file.layout().units[2].begin == 15);
    CHECK(file.layout().units[2].end == 25);
    write_unit(file, 1);
    write_unit(file, 2);
    file.flush();
  }  // destroyed unfinished: the .partial stays
  REQUIRE(fs::exists(path + ".partial"));
  CHECK_FALSE(fs::exists(path));

  {
    const FileStatus st = read_status(path);  // finds the .partial
    CHECK(st.sweep_name == "h5_cube");
    CHECK(st.cells_total == 30);
    CHECK(st.units_total == 4);
    CHECK(st.units_done == 2);
    CHECK(st.cells_done == 5 + 10);
    CHECK_FALSE(st.complete);
    CHECK(read_status(path + ".partial").cells_done == 15);
  }
  {
    Id f = open_ro(path + ".partial");
    CHECK(num_attr<std::uint8_t>(f, "complete", H5T_NATIVE_UINT8, H5T_STD_U8LE) ==
          std::vector<std::uint8_t>{0});
    CHECK_FALSE(has_attr(f, "summary"));
    CHECK(dims_of(dset(f, "energy")) == std::vector<hsize_t>{5});
    check_values(f, [] {
      std::vector<bool> w(30, false);
      for (std::size_t i = 10; i < 25; ++i) w[i] = true;
      return w;
    }());
  }

  ResultFile file = ResultFile::resume(path, sweep);
  CHECK(file.layout().chunk_dims == std::vector<std::size_t>{1, 2, 5});
  REQUIRE(file.layout().units.size() == 4);
  CHECK(file.done() == std::vector<std::uint8_t>{0, 1, 1, 0});
  write_unit(file, 3);
  CHECK(file.done() == std::vector<std::uint8_t>{0, 1, 1, 1});
  file.finish();
  const FileStatus st = read_status(path);
  CHECK(st.units_done == 3);
  CHECK(st.cells_done == 20);
  CHECK(st.complete);
  Id f = open_ro(path);
  CHECK(done_flags(f) == std::vector<std::uint8_t>{0, 1, 1, 1});
  std::vector<bool> w(30, true);
  for (std::size_t i = 0; i < 10; ++i) w[i] = false;  // unit 0 never written
  check_values(f, w);
  CHECK(num_attr<std::uint8_t>(f, "complete", H5T_NATIVE_UINT8, H5T_STD_U8LE) ==
        std::vector<std::uint8_t>{1});
}

TEST_CASE("h5: done flags and checksums reach the disk only at a checkpoint, after the data", "[h5]") {
  TempDir tmp;
  const std::string path = tmp.file("ckpt.h5");
  const std::string copy = tmp.file("copy.h5");
  // 3 x 5 in chunks of 4: unit 2 = flat [5, 9), unit 4 = [10, 14).
  {
    ResultFile file = ResultFile::create(path, plane_sweep(), false, 4);
    write_unit(file, 2);
    CHECK(file.done() == std::vector<std::uint8_t>{0, 0, 1, 0, 0, 0});  // in memory at once
    CHECK(read_status(path).units_done == 0);                          // not yet in the file
    {
      Id f = open_ro(disk_copy(path + ".partial", copy));
      CHECK(done_flags(f) == std::vector<std::uint8_t>(6, 0));
      CHECK(checksums(f) == std::vector<std::uint64_t>(6, 0));
    }
    file.flush();
    CHECK(read_status(path).units_done == 1);
    {
      Id f = open_ro(disk_copy(path + ".partial", copy));
      CHECK(done_flags(f) == std::vector<std::uint8_t>{0, 0, 1, 0, 0, 0});
      CHECK(checksums(f) == std::vector<std::uint64_t>{0, 0, expected_checksum(5, 9), 0, 0, 0});
      std::vector<bool> w(15, false);
      for (std::size_t i = 5; i < 9; ++i) w[i] = true;
      check_values(f, w);
    }
    write_unit(file, 4);
  }  // destroyed unfinished without flush(): unit 4 is committed too
  {
    Id f = open_ro(path + ".partial");
    CHECK(done_flags(f) == std::vector<std::uint8_t>{0, 0, 1, 0, 1, 0});
    CHECK(checksums(f) == std::vector<std::uint64_t>{0, 0, expected_checksum(5, 9), 0, expected_checksum(10, 14), 0});
    Id d = dset(f, "progress/checksum");
    Id t(H5Dget_type(d), H5Tclose);
    CHECK(H5Tequal(t, H5T_STD_U64LE) > 0);
  }
  ResultFile file = ResultFile::resume(path, plane_sweep());
  CHECK(file.units_rejected() == 0);
  CHECK(file.done() == std::vector<std::uint8_t>{0, 0, 1, 0, 1, 0});
  // A unit written twice keeps the checksum of its last write.
  write_unit(file, 0);
  write_unit(file, 0);
  file.finish();
  Id f = open_ro(path);
  CHECK(checksums(f) ==
        std::vector<std::uint64_t>{expected_checksum(0, 4), 0, expected_checksum(5, 9), 0, expected_checksum(10, 14), 0});
}

TEST_CASE("h5: resume recomputes done units whose data fails verification", "[h5]") {
  TempDir tmp;
  const std::string path = tmp.file("bad.h5");
  const Sweep sweep = cube_sweep(kCubeJson);
  // Shape (2, 3, 5), target 10: units [0,10) [10,15) [15,25) [25,30), all done.
  {
    ResultFile file = ResultFile::create(path, sweep, false, 10);
    for (std::size_t u = 0; u < 4; ++u) write_unit(file, u);
    file.flush();
  }
  std::size_t bad = 0;
  SECTION("a changed value") {
    // apex_speed of flat cell 17 = (1, 0, 2), in unit 2.
    bad = 2;
    Id f(H5Fopen((path + ".partial").c_str(), H5F_ACC_RDWR, H5P_DEFAULT), H5Fclose);
    Id ds = dset(f, "apex_speed");
    Id space(H5Dget_space(ds), H5Sclose);
    const hsize_t at[3] = {1, 0, 2}, one[3] = {1, 1, 1};
    REQUIRE(H5Sselect_hyperslab(space, H5S_SELECT_SET, at, nullptr, one, nullptr) >= 0);
    Id mem(H5Screate_simple(3, one, nullptr), H5Sclose);
    const double wrong = 42.0;
    REQUIRE(H5Dwrite(ds, H5T_NATIVE_DOUBLE, mem, space, H5P_DEFAULT, &wrong) >= 0);
  }
  SECTION("an unreadable chunk") {
    // The compressed chunk of `steps` for unit 0 overwritten with junk: deflate fails.
    bad = 0;
    haddr_t addr = 0;
    hsize_t size = 0;
    {
      Id f = open_ro(path + ".partial");
      Id ds = dset(f, "steps");
      const hsize_t origin[3] = {0, 0, 0};
      unsigned mask = 0;
      REQUIRE(H5Dget_chunk_info_by_coord(ds, origin, &mask, &addr, &size) >= 0);
      REQUIRE(size > 8);
    }
    std::fstream io(path + ".partial", std::ios::in | std::ios::out | std::ios::binary);
    io.seekp(static_cast<std::streamoff>(addr));
    const std::string junk(static_cast<std::size_t>(size), '\xA5');
    io.write(junk.data(), static_cast<std::streamsize>(junk.size()));
    REQUIRE(io.good());
  }
  std::vector<std::uint8_t> expect(4, 1);
  expect[bad] = 0;
  {
    ResultFile file = ResultFile::resume(path, sweep);
    CHECK(file.units_rejected() == 1);
    CHECK(file.done() == expect);
    // The rejected flag is cleared on disk too: `status` no longer counts it.
    CHECK(read_status(path).units_done == 3);
    write_unit(file, bad);
    file.finish();
  }
  Id f = open_ro(path);
  CHECK(done_flags(f) == std::vector<std::uint8_t>(4, 1));
  check_values(f, std::vector<bool>(30, true));
}

TEST_CASE("h5: an apex_height axis is stored as coordinate start_apex_height", "[h5]") {
  TempDir tmp;
  const std::string path = tmp.file("apex.h5");
  Sweep sweep;
  sweep.name = "h5_apex";
  sweep.axes = {Axis{"k", Param::k, 1.0, "N m-1", {18000, 22000}},
                Axis{"apex_height", Param::apex_height, 1.0, "m", {0.9, 1.0, 1.1}}};
  sweep.normalized_json =
      R"({"name":"h5_apex","model":{"m":80},"axes":[{"name":"k","values":[18000,22000]},)"
      R"({"name":"apex_height","values":[0.9,1.0,1.1]}]})";
  CHECK(coordinate_name(sweep.axes[0]) == "k");
  CHECK(coordinate_name(sweep.axes[1]) == "start_apex_height");
  CHECK(coordinate_name(Axis{"gamma_td_deg", Param::gamma_td, 1.0, "degree", {}}) == "gamma_td_deg");
  {
    // chunk_target 0: default_chunk_target(6) = 64 cells, one unit.
    ResultFile file = ResultFile::create(path, sweep, false);
    CHECK(file.layout().chunk_dims == chunk_layout(sweep.shape(), default_chunk_target(6)).chunk_dims);
    REQUIRE(file.layout().units.size() == 1);
    write_unit(file, 0);
    file.flush();
  }
  {
    ResultFile file = ResultFile::resume(path, sweep);  // finds the renamed coordinate
    CHECK(file.done() == std::vector<std::uint8_t>{1});
    CHECK(file.units_rejected() == 0);
    file.finish();
  }
  Id f = open_ro(path);
  {
    Id g(H5Gopen2(f, "progress", H5P_DEFAULT), H5Gclose);
    CHECK(num_attr<std::uint64_t>(g, "chunk_target", H5T_NATIVE_UINT64, H5T_STD_U64LE) ==
          std::vector<std::uint64_t>{default_chunk_target(6)});
  }
  check_values(f, std::vector<bool>(6, true));
  CHECK(read_all<double>(f, "start_apex_height", H5T_NATIVE_DOUBLE) == std::vector<double>{0.9, 1.0, 1.1});
  Id k = dset(f, "k");
  Id y = dset(f, "start_apex_height");
  CHECK(H5DSis_scale(y) > 0);
  char scale_name[64] = {};
  REQUIRE(H5DSget_scale_name(y, scale_name, sizeof scale_name) > 0);
  CHECK(std::string(scale_name) == "start_apex_height");
  CHECK(str_attr(y, "units") == "m");
  CHECK(str_attr(y, "long_name") == "start apex height");
  for (const FieldInfo& info : kFields) {
    INFO("field " << info.name);
    Id ds = dset(f, std::string(info.name));
    CHECK(dims_of(ds) == std::vector<hsize_t>{2, 3});
    CHECK(H5DSis_attached(ds, k, 0) > 0);
    CHECK(H5DSis_attached(ds, y, 1) > 0);
  }
  Id field = dset(f, "apex_height");  // the output field keeps its name
  CHECK(H5DSis_scale(field) == 0);
  CHECK(str_attr(field, "long_name") == "apex height of the periodic orbit, or of the last apex reached");
}

TEST_CASE("h5: resume refuses a missing, different, foreign or damaged file", "[h5]") {
  TempDir tmp;
  const std::string path = tmp.file("r.h5");
  const Sweep sweep = cube_sweep(kCubeJson);

  CHECK(message_of<InputError>([&] { ResultFile::resume(path, sweep); }) ==
        path + ".partial: nothing to resume (no interrupted run found)");

  {
    ResultFile file = ResultFile::create(path, sweep, false, 10);
    write_unit(file, 0);
    file.flush();
  }

  SECTION("a different sweep") {
    std::string other_json = kCubeJson;
    const std::string from = R"("m":80)";
    other_json.replace(other_json.find(from), from.size(), R"("m":81)");
    const std::string msg = message_of<InputError>([&] { ResultFile::resume(path, cube_sweep(other_json)); });
    INFO(msg);
    CHECK(msg.rfind(path + ".partial: the file was written for a different sweep: ", 0) == 0);
    CHECK(msg.find("m") != std::string::npos);
    CHECK(msg.find("80") != std::string::npos);
    CHECK(msg.find("81") != std::string::npos);
    // The same sweep still resumes afterwards.
    CHECK(ResultFile::resume(path, sweep).done() == std::vector<std::uint8_t>{1, 0, 0, 0});
  }
  SECTION("a truncated copy") {
    const std::string copy = tmp.file("copy.h5");
    fs::copy_file(path + ".partial", copy + ".partial");
    const auto size = fs::file_size(copy + ".partial");
    REQUIRE(size > 1000);
    fs::resize_file(copy + ".partial", size / 2);
    const std::string msg = message_of<InputError>([&] { ResultFile::resume(copy, sweep); });
    INFO(msg);
    CHECK(msg.rfind(copy + ".partial: damaged, cannot be resumed (", 0) == 0);
    CHECK(msg.find("); delete it to start over") != std::string::npos);
    CHECK(msg.find('\n') == std::string::npos);
  }
  SECTION("a file that is not HDF5") {
    const std::string junk = tmp.file("junk.h5");
    std::ofstream(junk + ".partial") << "not an HDF5 file\n";
    const std::string msg = message_of<InputError>([&] { ResultFile::resume(junk, sweep); });
    INFO(msg);
    CHECK(msg.rfind(junk + ".partial: damaged, cannot be resumed (", 0) == 0);
  }
  SECTION("an HDF5 file that is not a slipsweep file") {
    const std::string foreign = tmp.file("foreign.h5");
    { Id f(H5Fcreate((foreign + ".partial").c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), H5Fclose); }
    const std::string msg = message_of<InputError>([&] { ResultFile::resume(foreign, sweep); });
    CHECK(msg == foreign + ".partial: not a slipsweep result file (no 'sweep' attribute)");
  }
  SECTION("a file missing a dataset") {
    {
      Id f(H5Fopen((path + ".partial").c_str(), H5F_ACC_RDWR, H5P_DEFAULT), H5Fclose);
      REQUIRE(H5Ldelete(f, "apex_speed", H5P_DEFAULT) >= 0);
    }
    const std::string msg = message_of<InputError>([&] { ResultFile::resume(path, sweep); });
    CHECK(msg == path + ".partial: not a complete slipsweep result file (no dataset 'apex_speed')");
  }
  SECTION("a file without checksums") {
    {
      Id f(H5Fopen((path + ".partial").c_str(), H5F_ACC_RDWR, H5P_DEFAULT), H5Fclose);
      REQUIRE(H5Ldelete(f, "progress/checksum", H5P_DEFAULT) >= 0);
    }
    const std::string msg = message_of<InputError>([&] { ResultFile::resume(path, sweep); });
    CHECK(msg == path + ".partial: not a slipsweep result file (no dataset '/progress/checksum')");
  }
  // Refusals leak no HDF5 handle: no file or object is left open.
  CHECK(H5Fget_obj_count(H5F_OBJ_ALL, H5F_OBJ_ALL) == 0);
}

TEST_CASE("h5: create refuses existing results unless forced", "[h5]") {
  TempDir tmp;
  const std::string path = tmp.file("plane.h5");
  Sweep first = plane_sweep();
  first.name = "first";
  {
    ResultFile file = ResultFile::create(path, first, false, 4);
    for (std::size_t u = 0; u < file.layout().units.size(); ++u) write_unit(file, u);
    file.finish();
  }
  Sweep second = plane_sweep();
  second.name = "second";
  CHECK(message_of<InputError>([&] { ResultFile::create(path, second, false, 4); }) ==
        path + ": exists; use --force to overwrite");
  CHECK_FALSE(fs::exists(path + ".partial"));
  {
    ResultFile file = ResultFile::create(path, second, true, 4);
    // The old result stays until the new one is finished.
    CHECK(read_status(path).sweep_name == "first");
    write_unit(file, 0);
    file.finish();
  }
  CHECK_FALSE(fs::exists(path + ".partial"));
  {
    const FileStatus st = read_status(path);
    CHECK(st.sweep_name == "second");
    CHECK(st.units_done == 1);
    CHECK(st.cells_done == 4);
  }

  // An interrupted run blocks a new one unless forced.
  const std::string other = tmp.file("other.h5");
  { ResultFile file = ResultFile::create(other, second, false, 4); }
  CHECK(message_of<InputError>([&] { ResultFile::create(other, second, false, 4); }) ==
        other + ".partial: an interrupted run exists; use --resume to continue it or --force to start over");
  {
    ResultFile file = ResultFile::create(other, second, true, 4);
    CHECK(file.done() == std::vector<std::uint8_t>(6, 0));
  }
  CHECK(read_status(other).units_done == 0);
  CHECK(H5Fget_obj_count(H5F_OBJ_ALL, H5F_OBJ_ALL) == 0);
}

TEST_CASE("h5: create in an unwritable place is a RuntimeError naming the path", "[h5]") {
  TempDir tmp;
  const Sweep sweep = plane_sweep();
  // The parent "directory" is a regular file.
  const std::string blocker = tmp.file("blocker");
  std::ofstream(blocker) << "x";
  const std::string under_file = blocker + "/sub/out.h5";
  const std::string msg = message_of<RuntimeError>([&] { ResultFile::create(under_file, sweep, false); });
  INFO(msg);
  CHECK(msg.find(under_file) != std::string::npos);
  CHECK(msg.find('\n') == std::string::npos);

  // An existing directory where no file can be created (even by root).
  if (fs::is_directory("/proc/self")) {
    const std::string in_proc = "/proc/self/out.h5";
    const std::string m2 = message_of<RuntimeError>([&] { ResultFile::create(in_proc, sweep, false); });
    INFO(m2);
    // The first file a command creates is the lock beside its output.
    CHECK(m2.rfind(in_proc + ".lock: cannot create the lock file: ", 0) == 0);
    CHECK(m2.find('\n') == std::string::npos);
  }
  CHECK(H5Fget_obj_count(H5F_OBJ_ALL, H5F_OBJ_ALL) == 0);
}

TEST_CASE("h5: a 0-axis sweep is one scalar cell", "[h5]") {
  TempDir tmp;
  const std::string path = tmp.file("single.h5");
  Sweep sweep;
  sweep.name = "single";
  sweep.normalized_json = R"({"name":"single","model":{"k":20000},"axes":[]})";
  {
    ResultFile file = ResultFile::create(path, sweep, false);
    CHECK(file.layout().chunk_dims.empty());
    REQUIRE(file.layout().units.size() == 1);
    const RunResult r = synthetic(13);
    file.write_unit(0, std::span<const RunResult>(&r, 1));
    file.finish();
  }
  const FileStatus st = read_status(path);
  CHECK(st.cells_total == 1);
  CHECK(st.cells_done == 1);
  CHECK(st.units_total == 1);
  CHECK(st.complete);
  Id f = open_ro(path);
  for (const char* name : {"outcome", "reason", "period", "strides", "apex_height", "apex_speed", "steps"}) {
    INFO(name);
    Id ds = dset(f, name);
    Id space(H5Dget_space(ds), H5Sclose);
    CHECK(H5Sget_simple_extent_type(space) == H5S_SCALAR);
    Id dcpl(H5Dget_create_plist(ds), H5Pclose);
    CHECK(H5Pget_layout(dcpl) == H5D_CONTIGUOUS);
    CHECK_FALSE(has_attr(ds, "DIMENSION_LIST"));
    CHECK(str_attr(ds, "long_name").size() > 5);
  }
  // The one cell holds what was written for it (the values of flat index 13 of the synthetic table).
  CHECK(read_all<std::uint8_t>(f, "outcome", H5T_NATIVE_UINT8) == std::vector<std::uint8_t>{2});  // reason 4
  CHECK(read_all<std::uint8_t>(f, "reason", H5T_NATIVE_UINT8) == std::vector<std::uint8_t>{4});
  CHECK(read_all<std::uint8_t>(f, "period", H5T_NATIVE_UINT8) == std::vector<std::uint8_t>{3});
  CHECK(read_all<std::uint32_t>(f, "strides", H5T_NATIVE_UINT32) == std::vector<std::uint32_t>{1039});
  CHECK(read_all<double>(f, "apex_height", H5T_NATIVE_DOUBLE) == std::vector<double>{height_at(13)});
  CHECK(read_all<double>(f, "apex_speed", H5T_NATIVE_DOUBLE) == std::vector<double>{1.25});
  CHECK(read_all<std::uint64_t>(f, "steps", H5T_NATIVE_UINT64) ==
        std::vector<std::uint64_t>{1099511627867ull});
  CHECK(done_flags(f) == std::vector<std::uint8_t>{1});
  CHECK(str_attr(f, "sweep") == sweep.normalized_json);
}

TEST_CASE("h5: a sweep JSON longer than 64 KiB is stored whole", "[h5]") {
  TempDir tmp;
  const std::string path = tmp.file("long.h5");
  Sweep sweep = plane_sweep();
  std::string json = R"({"name":"h5_plane","axes":[{"name":"k","values":[)";
  for (int i = 0; i < 20000; ++i) {
    if (i) json += ',';
    json += std::to_string(10000 + i);
  }
  json += "]}]}";
  REQUIRE(json.size() > 100000);
  sweep.normalized_json = json;
  {
    ResultFile file = ResultFile::create(path, sweep, false, 4);
    file.finish();
  }
  Id f = open_ro(path);
  CHECK(str_attr(f, "sweep") == json);
}

TEST_CASE("h5: a full disk is a RuntimeError, not a crash", "[h5]") {
  // A child process with a 256 KiB file size limit (EFBIG, the same path as ENOSPC) writes
  // 1.6 MB of incompressible doubles.
  TempDir tmp;
  const std::string path = tmp.file("full.h5");
  Sweep sweep;
  sweep.name = "full";
  sweep.normalized_json = std::string("{}");
  std::vector<double> ks(200), gs(500);
  for (std::size_t i = 0; i < ks.size(); ++i) ks[i] = 10000 + double(i);
  for (std::size_t i = 0; i < gs.size(); ++i) gs[i] = 10 + 0.01 * double(i);
  sweep.axes = {Axis{"k", Param::k, 1.0, "N m-1", ks},
                Axis{"gamma_td_deg", Param::gamma_td, std::numbers::pi / 180, "degree", gs}};
  const std::string log = tmp.file("child.log");
  const pid_t pid = ::fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    std::signal(SIGXFSZ, SIG_IGN);
    rlimit lim{256 * 1024, 256 * 1024};
    ::setrlimit(RLIMIT_FSIZE, &lim);
    int code = 3;  // no error at all
    std::string msg;
    try {
      ResultFile file = ResultFile::create(path, sweep, false, 4096);
      std::uint64_t x = 88172645463325252ull;
      for (std::size_t u = 0; u < file.layout().units.size(); ++u) {
        const WorkUnit w = file.layout().units[u];
        std::vector<RunResult> rs(w.end - w.begin);
        for (RunResult& r : rs) {  // xorshift: deflate cannot shrink these
          x ^= x << 13, x ^= x >> 7, x ^= x << 17;
          r.apex_height = double(x >> 11) * 0x1.0p-53;
          x ^= x << 13, x ^= x >> 7, x ^= x << 17;
          r.apex_speed = double(x >> 11) * 0x1.0p-53;
          r.steps = x;
        }
        file.write_unit(u, rs);
      }
      file.flush();
      file.finish();
    } catch (const RuntimeError& e) {
      msg = e.what();
      code = 0;
    } catch (const std::exception& e) {
      msg = e.what();
      code = 4;
    }
    // Raise the limit again to write the log.
    rlimit big{RLIM_INFINITY, RLIM_INFINITY};
    ::setrlimit(RLIMIT_FSIZE, &big);
    std::ofstream(log) << msg;
    ::_exit(code);
  }
  int status = 0;
  REQUIRE(::waitpid(pid, &status, 0) == pid);
  std::string msg;
  std::getline(std::ifstream(log), msg);
  INFO("child message: " << msg);
  REQUIRE(WIFEXITED(status));
  CHECK(WEXITSTATUS(status) == 0);
  CHECK(msg.rfind(path + ".partial: ", 0) == 0);
  CHECK(msg.find("File too large") != std::string::npos);
  CHECK_FALSE(fs::exists(path));
}

TEST_CASE("h5: file for the xarray check (tests/xarray_open.py)", "[h5][xarray-fixture]") {
  // The 3 x 5 plane in chunks of 4 with unit 3 (flat cells 9) never written; xarray_open.py
  // checks dims, coordinates, attributes, values and that cell (1, 4) is missing. Written under a
  // unique name and renamed, so that parallel runs of this case never see a half-written file.
  const fs::path fixture = SLIPSWEEP_XARRAY_FIXTURE;
  const std::string tmp_path = fixture.string() + "." + std::to_string(::getpid()) + ".h5";
  {
    ResultFile file = ResultFile::create(tmp_path, plane_sweep(), true, 4);
    REQUIRE(file.layout().units.size() == 6);
    REQUIRE(file.layout().units[3].begin == 9);
    REQUIRE(file.layout().units[3].end == 10);
    for (std::size_t u : {0, 1, 2, 4, 5}) write_unit(file, u);
    file.finish();
  }
  fs::create_directories(fixture.parent_path());
  fs::rename(tmp_path, fixture);
  REQUIRE(read_status(fixture.string()).cells_done == 14);
}

TEST_CASE("h5: while another process writes, status reads it and resume is refused", "[h5]") {
  TempDir tmp;
  const std::string path = tmp.file("busy.h5");
  int ready[2], release[2];
  REQUIRE(::pipe(ready) == 0);
  REQUIRE(::pipe(release) == 0);
  const pid_t pid = ::fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    // Only the parent writes `release`: a parent that fails ends the child's wait (EOF).
    ::close(release[1]);
    ::close(ready[0]);
    int code = 0;
    try {
      ResultFile file = ResultFile::create(path, plane_sweep(), false, 4);
      write_unit(file, 2);
      file.flush();
      char c = 1;
      (void)!::write(ready[1], &c, 1);
      (void)!::read(release[0], &c, 1);  // keep the file open until the parent is done
    } catch (...) {
      code = 1;
      char c = 0;
      (void)!::write(ready[1], &c, 1);
    }
    ::_exit(code);
  }
  char c = 0;
  REQUIRE(::read(ready[0], &c, 1) == 1);
  REQUIRE(c == 1);
  const FileStatus st = read_status(path);
  CHECK(st.units_done == 1);
  CHECK(st.cells_done == 4);  // unit 2 = flat cells [5, 9)
  CHECK_FALSE(st.complete);
  const std::string msg = message_of<InputError>([&] { ResultFile::resume(path, plane_sweep()); });
  INFO(msg);
  // Refused on the output's lock, naming the writer, before anything is opened.
  CHECK(msg == "another slipsweep is writing " + path + " (pid " + std::to_string(pid) + "); " + path +
                   ".lock is its lock");
  (void)!::write(release[1], &c, 1);
  int status = 0;
  REQUIRE(::waitpid(pid, &status, 0) == pid);
  CHECK(WIFEXITED(status));
  CHECK(WEXITSTATUS(status) == 0);
  for (int fd : {ready[0], ready[1], release[0], release[1]}) ::close(fd);
  // Once the writer is gone the run resumes.
  CHECK(ResultFile::resume(path, plane_sweep()).done() == std::vector<std::uint8_t>{0, 0, 1, 0, 0, 0});
}

// --- the field table ---------------------------------------------------------------------------

TEST_CASE("h5: the field table drives sizes and CF flags (names from outcome.hpp)", "[h5][fields]") {
  // The first seven fields: 3 uint8 + uint32 + 2 float64 + uint64, counted by hand.
  std::size_t first_bytes = 0;
  for (std::size_t i = 0; i < 7; ++i) first_bytes += field_bytes(kFields[i].type);
  CHECK(first_bytes == 3 * 1 + 4 + 2 * 8 + 8);
  CHECK(output_bytes_per_cell() == kResultBytesPerCell);
  std::size_t visited = 0, bytes = 0;
  for_each_field([&](const FieldInfo& info, auto access) {
    using Stored = typename decltype(access)::Stored;
    CHECK(sizeof(Stored) == field_bytes(info.type));
    CHECK(info.name == kFields[visited].name);
    ++visited;
    bytes += sizeof(Stored);
  });
  CHECK(visited == kFields.size());
  CHECK(bytes == kResultBytesPerCell);
  // The flag fields name their values with the arrays of outcome.hpp, whatever their length.
  CHECK(kFields[static_cast<std::size_t>(FieldId::outcome)].flags.data() == kOutcomeNames.data());
  CHECK(kFields[static_cast<std::size_t>(FieldId::outcome)].flags.size() == kOutcomeNames.size());
  CHECK(kFields[static_cast<std::size_t>(FieldId::reason)].flags.data() == kReasonNames.data());
  CHECK(kFields[static_cast<std::size_t>(FieldId::reason)].flags.size() == kReasonNames.size());
  CHECK(kFields[static_cast<std::size_t>(FieldId::steps)].flags.empty());

  TempDir tmp;
  const std::string path = tmp.file("flags.h5");
  { ResultFile::create(path, plane_sweep(), false, 4).finish(); }
  Id f = open_ro(path);
  Id r = dset(f, "reason");
  const auto values = num_attr<std::uint8_t>(r, "flag_values", H5T_NATIVE_UINT8, H5T_STD_U8LE);
  REQUIRE(values.size() == kReasonNames.size());
  std::string meanings;
  for (std::size_t k = 0; k < kReasonNames.size(); ++k) {
    CHECK(values[k] == k);
    if (k) meanings += ' ';
    meanings += kReasonNames[k];
  }
  CHECK(str_attr(r, "flag_meanings") == meanings);
}

TEST_CASE("h5: integer fields are stored exactly, also above 2^53", "[h5]") {
  TempDir tmp;
  const std::string path = tmp.file("exact.h5");
  Sweep sweep;
  sweep.name = "exact";
  sweep.normalized_json = R"({"name":"exact","axes":[]})";
  RunResult r = synthetic(3);
  r.steps = (std::uint64_t{1} << 53) + 1;  // a double would round it to 2^53
  r.strides = 4294967294u;
  r.period = 254;
  {
    ResultFile file = ResultFile::create(path, sweep, false);
    file.write_unit(0, std::span<const RunResult>(&r, 1));
    file.finish();
  }
  Id f = open_ro(path);
  CHECK(read_all<std::uint64_t>(f, "steps", H5T_NATIVE_UINT64) == std::vector<std::uint64_t>{9007199254740993ull});
  CHECK(read_all<std::uint32_t>(f, "strides", H5T_NATIVE_UINT32) == std::vector<std::uint32_t>{4294967294u});
  CHECK(read_all<std::uint8_t>(f, "period", H5T_NATIVE_UINT8) == std::vector<std::uint8_t>{254});
  CHECK(str_attr(f, "summary").find("\"rk4_steps\":9007199254740993}") != std::string::npos);
}

// --- the protocol: canonical copy from a chunk source -------------------------------------------

namespace {
/// The synthetic values for a chosen subset of units (as one shard of a sweep would hold).
struct SyntheticSource final : h5::ChunkSource {
  const ChunkLayout& layout;
  std::vector<bool> have;
  std::vector<std::size_t> asked;
  SyntheticSource(const ChunkLayout& l, std::vector<bool> h) : layout(l), have(std::move(h)) {}
  bool has_unit(std::size_t u) const override { return have.at(u); }
  void read_unit(std::size_t u, Columns& out) override {
    asked.push_back(u);
    std::vector<RunResult> rs;
    for (std::size_t c = layout.units[u].begin; c < layout.units[u].end; ++c) rs.push_back(synthetic(c));
    out = basin_columns(rs);
  }
};
}  // namespace

TEST_CASE("h5: write_canonical takes the chunks a source has, in grid order", "[h5]") {
  TempDir tmp;
  const Sweep sweep = cube_sweep(kCubeJson);
  // Shape (2, 3, 5), target 10: units [0,10) [10,15) [15,25) [25,30).
  const h5::Grid grid = h5::grid_of(sweep, 10);
  REQUIRE(grid.layout.units.size() == 4);
  SyntheticSource source(grid.layout, {true, false, true, true});
  const std::string path = tmp.file("canon.h5");
  h5::write_canonical(path, sweep, grid, basin_schema(), source);
  CHECK(source.asked == std::vector<std::size_t>{0, 2, 3});
  Id f = open_ro(path);
  std::vector<bool> w(30, true);
  for (std::size_t i = 10; i < 15; ++i) w[i] = false;
  check_values(f, w);
  CHECK(done_flags(f) == std::vector<std::uint8_t>{1, 0, 1, 1});
  CHECK(checksums(f) ==
        std::vector<std::uint64_t>{expected_checksum(0, 10), 0, expected_checksum(15, 25), expected_checksum(25, 30)});
  CHECK(num_attr<std::uint8_t>(f, "complete", H5T_NATIVE_UINT8, H5T_STD_U8LE) == std::vector<std::uint8_t>{1});
  std::array<std::uint64_t, 4> counts{};
  std::uint64_t steps = 0, cells = 0;
  for (std::size_t c = 0; c < 30; ++c)
    if (w[c]) ++counts[outcome_at(c)], steps += steps_at(c), ++cells;
  CHECK(str_attr(f, "summary") == "{\"cells\":" + std::to_string(cells) + ",\"outcome_counts\":{\"periodic\":" +
                                      std::to_string(counts[0]) + ",\"fall\":" + std::to_string(counts[1]) +
                                      ",\"diverging\":" + std::to_string(counts[2]) + ",\"invalid\":" +
                                      std::to_string(counts[3]) + "},\"rk4_steps\":" + std::to_string(steps) + "}");

  // The same chunks through ResultFile (written in another order, with a resume) give the same bytes.
  const std::string via = tmp.file("via.h5");
  {
    ResultFile file = ResultFile::create(via, sweep, false, 10);
    write_unit(file, 3);
    file.flush();
  }
  {
    ResultFile file = ResultFile::resume(via, sweep);
    write_unit(file, 2);
    write_unit(file, 0);
    file.finish();
  }
  const auto bytes = [](const std::string& p) {
    std::ifstream in(p, std::ios::binary);
    return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  };
  CHECK(bytes(via) == bytes(path));

  // A source that fails leaves no file behind.
  struct Failing final : h5::ChunkSource {
    bool has_unit(std::size_t) const override { return true; }
    void read_unit(std::size_t u, Columns&) override {
      throw RuntimeError("unit " + std::to_string(u) + " unreadable");
    }
  } failing;
  const std::string bad = tmp.file("bad.h5");
  CHECK(message_of<RuntimeError>([&] { h5::write_canonical(bad, sweep, grid, basin_schema(), failing); }) ==
        "unit 0 unreadable");
  CHECK_FALSE(fs::exists(bad));
  CHECK(H5Fget_obj_count(H5F_OBJ_ALL, H5F_OBJ_ALL) == 1);  // only `f`
}

namespace {
/// The stored-chunk round trip over `schema` for `sweep` in chunks of `target` cells: every unit
/// written through HDF5 (write_chunk, with the checksum `expected(unit)`), then read as stored:
/// encode_stored of the same columns gives HDF5's bytes, decode_stored gives the columns back, a
/// flipped bit in field `flip` is caught; a unit that no longer matches its checksum stops the
/// canonical copy, which leaves no file.
void check_stored_chunks(const TempDir& tmp, const Sweep& sweep, const RecordSchema& schema, std::size_t target,
                         const std::function<Columns(const WorkUnit&)>& columns_of,
                         const std::function<std::uint64_t(const WorkUnit&)>& expected, std::size_t flip) {
  const h5::Grid grid = h5::grid_of(sweep, target);
  const std::size_t units = grid.layout.units.size();
  const std::string path = tmp.file("stored.h5");
  h5::ResultObjects objects = h5::create_result(path, sweep, grid, schema);
  std::vector<unsigned char> buf;
  std::vector<std::uint64_t> sums(units);
  for (std::size_t u = 0; u < units; ++u) {
    sums[u] = h5::write_chunk(objects, schema, h5::unit_slab(grid, u), columns_of(grid.layout.units[u]));
    REQUIRE(sums[u] == expected(grid.layout.units[u]));
  }
  REQUIRE(H5Fflush(objects.file.get(), H5F_SCOPE_GLOBAL) >= 0);
  for (std::size_t u = 0; u < units; ++u) {
    INFO("unit " << u);
    const h5::Slab slab = h5::unit_slab(grid, u);
    const Columns cells = columns_of(grid.layout.units[u]);
    h5::StoredChunk written, encoded;
    h5::read_stored(objects, schema, slab, written);
    CHECK(h5::encode_stored(schema, grid, slab, cells, encoded, buf) == sums[u]);
    REQUIRE(written.bytes.size() == schema.fields.size());
    for (std::size_t i = 0; i < schema.fields.size(); ++i) {
      INFO("field " << schema.fields[i].name);
      CHECK(written.filter_mask[i] == 0);
      CHECK(encoded.bytes[i] == written.bytes[i]);  // the same bytes as HDF5's shuffle + deflate
    }
    Columns back;
    CHECK(h5::decode_stored(schema, grid, slab, written, back, buf) == sums[u]);
    CHECK(back.cells == cells.cells);
    CHECK(back.data == cells.data);
    // One flipped bit: either the stream no longer inflates or the checksum differs.
    h5::StoredChunk flipped = written;
    flipped.bytes[flip][flipped.bytes[flip].size() / 2] ^= 0x10;
    bool caught = false;
    try {
      caught = h5::decode_stored(schema, grid, slab, flipped, back, buf) != sums[u];
    } catch (const RuntimeError& e) {
      caught = std::string(e.what()).find("'" + schema.fields[flip].name + "' does not decode") != std::string::npos;
    }
    CHECK(caught);
  }
  // A chunk that no longer matches its checkpointed checksum stops the copy; no target is left.
  std::vector<std::uint8_t> done(units, 1);
  std::vector<std::uint64_t> wrong = sums;
  wrong[2] ^= 1;
  h5::PartialFileSource source(objects, schema, grid, done, wrong);
  const std::string copy = tmp.file("target.h5");
  CHECK(message_of<RuntimeError>([&] { h5::write_canonical(copy, sweep, grid, schema, source); }) ==
        "work unit 2 no longer matches its checksum");
  CHECK_FALSE(fs::exists(copy));
}

Columns basin_unit_columns(const WorkUnit& u) {
  std::vector<RunResult> cells;
  for (std::size_t c = u.begin; c < u.end; ++c) cells.push_back(synthetic(c));
  return basin_columns(cells);
}
}  // namespace

TEST_CASE("h5: stored chunks: encode_stored gives HDF5's bytes, decode_stored inverts them", "[h5]") {
  TempDir tmp;
  const Sweep sweep = cube_sweep(kCubeJson);
  // Shape (2, 3, 5), target 10: chunk dims (1, 2, 5); unit 1 = [10, 15) is an edge chunk (1 of 2 rows).
  REQUIRE(h5::grid_of(sweep, 10).layout.chunk_dims == std::vector<std::size_t>{1, 2, 5});
  check_stored_chunks(tmp, sweep, basin_schema(), 10, basin_unit_columns,
                      [](const WorkUnit& u) { return expected_checksum(u.begin, u.end); },
                      4 /* apex_height */);
}

TEST_CASE("h5: the canonical file written while the sweep runs has the bytes of the copy at finish", "[h5]") {
  TempDir tmp;
  const Sweep sweep = cube_sweep(kCubeJson);  // 4 units of target 10, unit 1 an edge chunk
  const auto bytes = [](const std::string& p) {
    std::ifstream in(p, std::ios::binary);
    return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  };
  // In order in one session: each unit goes to "<path>.tmp" as soon as it is written.
  const std::string early = tmp.file("early.h5");
  {
    ResultFile file = ResultFile::create(early, sweep, false, 10);
    write_unit(file, 0);
    CHECK(fs::exists(early + ".tmp"));
    for (std::size_t u = 1; u < 4; ++u) write_unit(file, u);
    FinishTimes times;
    CHECK(file.finish(&times).cells == 30);
    CHECK(times.commit == 0.0);  // the early copy is published without a last checkpoint
  }
  CHECK_FALSE(fs::exists(early + ".tmp"));
  CHECK_FALSE(fs::exists(early + ".partial"));
  {
    Id f = open_ro(early);
    check_values(f, std::vector<bool>(30, true));
  }
  // A unit written again after it went to the early copy: finish() copies the partial file.
  const std::string again = tmp.file("again.h5");
  {
    ResultFile file = ResultFile::create(again, sweep, false, 10);
    for (std::size_t u = 0; u < 4; ++u) write_unit(file, u);
    write_unit(file, 1);
    file.finish();
  }
  CHECK(bytes(again) == bytes(early));
  // Out of order, interrupted (no temporary file stays), then resumed: the units of the first
  // session come from the partial file.
  const std::string resumed = tmp.file("resumed.h5");
  {
    ResultFile file = ResultFile::create(resumed, sweep, false, 10);
    write_unit(file, 2);
    write_unit(file, 0);
    file.flush();
  }
  CHECK_FALSE(fs::exists(resumed + ".tmp"));
  {
    ResultFile file = ResultFile::resume(resumed, sweep);
    write_unit(file, 3);
    write_unit(file, 1);
    file.finish();
  }
  CHECK(bytes(resumed) == bytes(early));
}

// --- the protocol: finish and existing outputs --------------------------------------------------

TEST_CASE("h5: an output that appears while an unforced sweep runs is never replaced", "[h5]") {
  TempDir tmp;
  const std::string path = tmp.file("late.h5");
  const Sweep sweep = plane_sweep();
  const auto someone_elses = [&] { std::ofstream(path) << "someone else's result\n"; };
  const auto content = [&] {
    std::ifstream in(path);
    std::string line;
    std::getline(in, line);
    return line;
  };
  {
    ResultFile file = ResultFile::create(path, sweep, false, 4);
    for (std::size_t u = 0; u < 6; ++u) write_unit(file, u);
    someone_elses();
    const std::string msg = message_of<InputError>([&] { file.finish(); });
    CHECK(msg == path + ": appeared while the sweep ran and the run was not started with --force; the results stay in " +
                     path + ".partial: move " + path + " away, then run again with --resume");
  }
  CHECK(content() == "someone else's result");
  CHECK_FALSE(fs::exists(path + ".tmp"));
  CHECK(read_status(path + ".partial").units_done == 6);  // every chunk kept, flags on disk
  // Resuming refuses too, before any work, while the file is there.
  CHECK(message_of<InputError>([&] { ResultFile::resume(path, sweep); }) ==
        path + ": exists and the run was not started with --force; the results stay in " + path +
            ".partial: move " + path + " away, then run again with --resume");
  fs::remove(path);
  {
    ResultFile file = ResultFile::resume(path, sweep);
    CHECK(file.done() == std::vector<std::uint8_t>(6, 1));
    file.finish();
  }
  Id f = open_ro(path);
  check_values(f, std::vector<bool>(15, true));
  CHECK(H5Fget_obj_count(H5F_OBJ_ALL, H5F_OBJ_ALL) == 1);
}

TEST_CASE("h5: a forced run remembers --force across a resume and replaces the old result", "[h5]") {
  TempDir tmp;
  const std::string path = tmp.file("forced.h5");
  Sweep first = plane_sweep(), second = plane_sweep();
  first.name = "first";
  second.name = "second";
  {
    ResultFile file = ResultFile::create(path, first, false, 4);
    file.finish();
  }
  {
    ResultFile file = ResultFile::create(path, second, true, 4);
    write_unit(file, 1);
    file.flush();
  }  // interrupted
  {
    ResultFile file = ResultFile::resume(path, second);  // path exists: allowed, the run was forced
    CHECK(read_status(path).sweep_name == "first");      // the old result stays until the new one is done
    write_unit(file, 4);
    file.finish();
  }
  const FileStatus st = read_status(path);
  CHECK(st.sweep_name == "second");
  CHECK(st.units_done == 2);
  CHECK_FALSE(fs::exists(path + ".partial"));
  CHECK_FALSE(fs::exists(path + ".tmp"));
}

TEST_CASE("h5: a failed final copy keeps the partial file and leaves no temporary file", "[h5]") {
  TempDir tmp;
  const std::string path = tmp.file("copy.h5");
  const Sweep sweep = plane_sweep();
  {
    ResultFile file = ResultFile::create(path, sweep, false, 4);
    fs::create_directory(path + ".tmp");  // nothing can be created under the temporary name
    for (std::size_t u = 0; u < 6; ++u) write_unit(file, u);
    const std::string msg = message_of<RuntimeError>([&] { file.finish(); });
    INFO(msg);
    CHECK(msg.rfind(path + ".tmp: cannot create the file: ", 0) == 0);
    CHECK(msg.find('\n') == std::string::npos);
  }
  CHECK(fs::is_directory(path + ".tmp"));  // not ours: not removed
  CHECK_FALSE(fs::exists(path));
  {
    Id f = open_ro(path + ".partial");
    CHECK(done_flags(f) == std::vector<std::uint8_t>(6, 1));
    check_values(f, std::vector<bool>(15, true));
  }
  fs::remove(path + ".tmp");
  {
    ResultFile file = ResultFile::resume(path, sweep);
    CHECK(file.units_rejected() == 0);
    file.finish();
  }
  Id f = open_ro(path);
  check_values(f, std::vector<bool>(15, true));
  CHECK_FALSE(fs::exists(path + ".partial"));
}

TEST_CASE("h5: check_output_fits asks for room for the partial file and the final copy", "[h5]") {
  TempDir tmp;
  const std::string out = tmp.file("big.h5");
  const std::uint64_t free_bytes = fs::space(tmp.dir).available;
  // A square grid whose raw output is `fraction` of the free space.
  const auto sweep_of = [&](double fraction) {
    const auto n = static_cast<std::size_t>(std::sqrt(fraction * double(free_bytes) / double(kResultBytesPerCell)));
    std::vector<double> values(n);
    for (std::size_t i = 0; i < n; ++i) values[i] = 10000 + double(i);
    Sweep s = plane_sweep();
    s.axes = {Axis{"k", Param::k, 1.0, "N m-1", values}, Axis{"c", Param::c, 1.0, "N s m-1", values}};
    return s;
  };
  INFO("free bytes " << free_bytes);
  CHECK_NOTHROW(check_output_fits(sweep_of(0.40), out));
  const std::string msg = message_of<InputError>([&] { check_output_fits(sweep_of(0.70), out); });
  CHECK(msg.rfind(out + ": the output needs about ", 0) == 0);
  CHECK(msg.find("room for it twice") != std::string::npos);
}

TEST_CASE("h5: finish needs room for a copy of the partial file plus 16 MiB", "[h5]") {
  TempDir tmp;
  const std::string path = tmp.file("room.h5");
  { ResultFile file = ResultFile::create(path, plane_sweep(), false, 4); }
  const std::uint64_t size = fs::file_size(path + ".partial");
  REQUIRE(size > 1000);
  const std::uint64_t need = size + (16u << 20);
  CHECK_NOTHROW(h5::check_room_for_copy(path, path + ".partial", need));
  const std::string msg = message_of<RuntimeError>([&] { h5::check_room_for_copy(path, path + ".partial", need - 1); });
  CHECK(msg == path + ": not enough free space for the final copy (needs about " +
                   std::to_string((need + (1u << 20) - 1) >> 20) + " MiB, " + std::to_string((need - 1 + (1u << 20) - 1) >> 20) +
                   " MiB free); the results stay in " + path + ".partial: free space, then run again with --resume");
}

TEST_CASE("h5: publish renames in one step, replacing only when asked", "[h5]") {
  TempDir tmp;
  const std::string from = tmp.file("new.h5.tmp"), to = tmp.file("new.h5");
  const auto put = [](const std::string& p, const char* text) { std::ofstream(p) << text; };
  const auto get = [](const std::string& p) {
    std::string line;
    std::getline(std::ifstream(p), line);
    return line;
  };
  put(from, "new");
  put(to, "old");
  CHECK(message_of<InputError>([&] { h5::publish(from, to, false); }) == to + ": exists; use --force to overwrite");
  CHECK(get(from) == "new");
  CHECK(get(to) == "old");
  h5::publish(from, to, true);
  CHECK_FALSE(fs::exists(from));
  CHECK(get(to) == "new");
  put(from, "newer");
  fs::remove(to);
  h5::publish(from, to, false);
  CHECK_FALSE(fs::exists(from));
  CHECK(get(to) == "newer");
}

TEST_CASE("h5: sync_file gets the descriptor from the driver it checked", "[h5]") {
  TempDir tmp;
  h5::quiet();
  const auto sync_with = [&](const std::string& name, auto set_driver) {
    const std::string p = tmp.file(name);
    Id fapl(H5Pcreate(H5P_FILE_ACCESS), H5Pclose);
    REQUIRE(set_driver(fapl.id) >= 0);
    Id f(H5Fcreate(p.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl), H5Fclose);
    h5::write_attr_u8(f, "x", 7);
    h5::sync_file(f, p);  // throws on failure
    return p;
  };
  CHECK_NOTHROW(sync_with("sec2.h5", [](hid_t p) { return H5Pset_fapl_sec2(p); }));
  // The stdio driver's handle is a FILE*, not an int*: synced through the path instead.
  CHECK_NOTHROW(sync_with("stdio.h5", [](hid_t p) { return H5Pset_fapl_stdio(p); }));
  // A core (in-memory) file has no file to sync at its path: an error naming the cause.
  Id fapl(H5Pcreate(H5P_FILE_ACCESS), H5Pclose);
  REQUIRE(H5Pset_fapl_core(fapl, 1 << 16, false) >= 0);
  const std::string mem = tmp.file("core.h5");
  Id f(H5Fcreate(mem.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl), H5Fclose);
  CHECK(message_of<RuntimeError>([&] { h5::sync_file(f, mem); }) == "opening for fsync: No such file or directory");
}

// --- the atlas schema ---------------------------------------------------------------------------

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// The stored values of synthetic cell f (support/synthetic.hpp), written out here from its
/// definition rather than through Atlas::set: fixed point i < min(f % 5, 3) at
/// 0.9 + 0.001 f + 0.1 i, speed 5 - 0.01 f, multiplier m = re -+ 0.1 i j, re = 0.5 - 0.2 i - 0.3 (f % 3),
/// the second NaN (real and imaginary) on the 1-D map (even f).
struct AtlasCell {
  std::uint8_t count, map_dimension, undecided;
  std::uint64_t steps;
  double height[3], speed[3], radius[3], re[3][2], im[3][2];
  std::uint8_t stable[3];
};
AtlasCell atlas_cell(std::size_t f) {
  AtlasCell c{};
  c.count = static_cast<std::uint8_t>(f % 5);
  c.map_dimension = f % 2 == 1 ? 2 : 1;
  c.steps = (std::uint64_t{1} << 40) + 11 * f;
  c.undecided = f % 4 == 2 ? 1 : 0;
  for (int i = 0; i < 3; ++i) {
    const bool there = i < c.count;
    const double re = 0.5 - 0.2 * i - 0.3 * double(f % 3);
    c.height[i] = there ? 0.9 + 0.001 * double(f) + 0.1 * i : kNaN;
    c.speed[i] = there ? 5.0 - 0.01 * double(f) : kNaN;
    c.radius[i] = there ? std::hypot(re, 0.1 * i) : kNaN;
    c.stable[i] = there ? (c.radius[i] < 1 ? 1 : 0) : 255;
    c.re[i][0] = there ? re : kNaN;
    c.im[i][0] = there ? 0.1 * i : kNaN;
    c.re[i][1] = there && c.map_dimension == 2 ? re : kNaN;
    c.im[i][1] = there && c.map_dimension == 2 ? -0.1 * i : kNaN;
  }
  return c;
}
bool same_double(double a, double b) { return std::memcmp(&a, &b, 8) == 0 || (std::isnan(a) && std::isnan(b)); }

/// The atlas fields written out by hand above (AtlasCell); every later row of the table is
/// checked from the table: a gait row holds synthetic_gait() at the fixed points found (NaN
/// past them), any other row its fill value (Atlas::set does not know it).
constexpr std::size_t kHandAtlasFields = 10;
constexpr std::string_view kGaitNames[] = {
#define SLIPSWEEP_GAIT_NAME(name, ...) #name,
    SLIPSWEEP_ATLAS_GAIT_FIELDS(SLIPSWEEP_GAIT_NAME)
#undef SLIPSWEEP_GAIT_NAME
};
/// Value j (of atlas_values(shape, 3)) of later field k in synthetic cell f, as a double.
double later_atlas_value(std::size_t k, std::size_t f, std::size_t j) {
  const AtlasFieldInfo& info = kAtlasFields.at(k);
  for (std::size_t g = 0; g < std::size(kGaitNames); ++g)
    if (kGaitNames[g] == info.name) return j < std::min<std::size_t>(f % 5, 3) ? synthetic_gait(g, f, j) : kNaN;
  return info.fill;
}

/// FNV-1a of cells [begin, end) as the atlas stores them, field by field in the schema's order.
std::uint64_t expected_atlas_checksum(std::size_t begin, std::size_t end) {
  std::uint64_t h = 14695981039346656037ull;
  const auto put = [&](std::uint64_t v, int size) {
    for (int b = 0; b < size; ++b) h = (h ^ ((v >> (8 * b)) & 0xFF)) * 1099511628211ull;
  };
  const auto d = [&](double x) {
    std::uint64_t u;
    if (std::isnan(x)) x = kNaN;  // the library's NaN: the quiet NaN of std::numeric_limits
    std::memcpy(&u, &x, 8);
    put(u, 8);
  };
  std::vector<AtlasCell> cells;
  for (std::size_t f = begin; f < end; ++f) cells.push_back(atlas_cell(f));
  for (const AtlasCell& c : cells) put(c.count, 1);
  for (const AtlasCell& c : cells) for (double x : c.height) d(x);
  for (const AtlasCell& c : cells) for (double x : c.speed) d(x);
  for (const AtlasCell& c : cells) for (auto& m : c.re) d(m[0]), d(m[1]);
  for (const AtlasCell& c : cells) for (auto& m : c.im) d(m[0]), d(m[1]);
  for (const AtlasCell& c : cells) for (double x : c.radius) d(x);
  for (const AtlasCell& c : cells) for (std::uint8_t s : c.stable) put(s, 1);
  for (const AtlasCell& c : cells) put(c.map_dimension, 1);
  for (const AtlasCell& c : cells) put(c.undecided, 1);
  for (const AtlasCell& c : cells) put(c.steps, 8);
  for (std::size_t k = kHandAtlasFields; k < kAtlasFields.size(); ++k)
    for (std::size_t f = begin; f < end; ++f)
      for (std::size_t j = 0; j < atlas_values(kAtlasFields[k].shape, 3); ++j) {
        const double v = later_atlas_value(k, f, j);
        if (kAtlasFields[k].type == FieldType::f64) d(v);
        else put(static_cast<std::uint64_t>(v), int(field_bytes(kAtlasFields[k].type)));
      }
  return h;
}
}  // namespace

TEST_CASE("h5: an atlas file: trailing dimensions, index scales, values, checksums, resume", "[h5]") {
  TempDir tmp;
  Sweep sweep = plane_sweep();  // 3 x 5 in chunks of 4: units [0,4) [4,5) [5,9) [9,10) [10,14) [14,15)
  sweep.fixed_points.max_fixed_points = 3;
  const RecordSchema schema = atlas_schema(sweep, false);
  const std::string path = tmp.file("atlas.h5");
  {
    ResultFile file = ResultFile::create(path, sweep, false, 4, {}, schema);
    REQUIRE(file.layout().units.size() == 6);
    CHECK_THROWS_AS(write_unit(file, 0), std::logic_error);  // basin records into an atlas
    for (std::size_t u : {3, 0, 5}) write_atlas_unit(file, u, 3);
    file.flush();
  }
  // A basin run does not continue it; the atlas does, with the flushed units verified.
  CHECK(message_of<InputError>([&] { ResultFile::resume(path, sweep); }) ==
        path + ".partial: holds a stability atlas, not basin results; resume it with slipsweep fixedpoints SWEEP "
               "--resume");
  {
    const FileStatus st = read_status(path);
    CHECK(st.command == "fixedpoints");
    CHECK(st.sweep_name == "h5_plane");
    CHECK(st.units_done == 3);
    CHECK(st.cells_done == 6);
    ResultFile file = ResultFile::resume(path, sweep, {}, schema);
    CHECK(file.done() == std::vector<std::uint8_t>{1, 0, 0, 1, 0, 1});
    CHECK(file.units_rejected() == 0);
    write_atlas_unit(file, 1, 3);
    write_atlas_unit(file, 4, 3);  // unit 2 (cells 5 .. 8) never written
    const auto totals = file.finish_records();
    REQUIRE(dynamic_cast<const AtlasTotals*>(totals.get()) != nullptr);
  }
  Id f = open_ro(path);
  CHECK(str_attr(f, "title") == "h5_plane (stability atlas)");
  CHECK(str_attr(f, "kind") == "slipsweep fixedpoints");
  CHECK(str_attr(f, "dropped_axes").empty());
  CHECK(dims_of(dset(f, "fixed_point_count")) == std::vector<hsize_t>{3, 5});
  CHECK(dims_of(dset(f, "fixed_point_apex_height")) == std::vector<hsize_t>{3, 5, 3});
  CHECK(dims_of(dset(f, "fixed_point_multiplier_imag")) == std::vector<hsize_t>{3, 5, 3, 2});
  CHECK(read_all<std::int32_t>(f, "fixed_point", H5T_NATIVE_INT32) == std::vector<std::int32_t>{0, 1, 2});
  CHECK(read_all<std::int32_t>(f, "multiplier", H5T_NATIVE_INT32) == std::vector<std::int32_t>{0, 1});
  {  // the scales sit at their dimensions
    Id ds = dset(f, "fixed_point_multiplier_real");
    Id k = dset(f, "k"), fp = dset(f, "fixed_point"), mu = dset(f, "multiplier");
    CHECK(H5DSis_attached(ds, k, 0) > 0);
    CHECK(H5DSis_attached(ds, fp, 2) > 0);
    CHECK(H5DSis_attached(ds, mu, 3) > 0);
    CHECK(H5DSis_attached(dset(f, "fixed_point_stable"), fp, 2) > 0);
  }
  const auto count = read_all<std::uint8_t>(f, "fixed_point_count", H5T_NATIVE_UINT8);
  const auto dim = read_all<std::uint8_t>(f, "fixed_point_map_dimension", H5T_NATIVE_UINT8);
  const auto steps = read_all<std::uint64_t>(f, "steps", H5T_NATIVE_UINT64);
  const auto undecided = read_all<std::uint8_t>(f, "fixed_point_undecided", H5T_NATIVE_UINT8);
  const auto height = read_all<double>(f, "fixed_point_apex_height", H5T_NATIVE_DOUBLE);
  const auto speed = read_all<double>(f, "fixed_point_apex_speed", H5T_NATIVE_DOUBLE);
  const auto radius = read_all<double>(f, "fixed_point_spectral_radius", H5T_NATIVE_DOUBLE);
  const auto stable = read_all<std::uint8_t>(f, "fixed_point_stable", H5T_NATIVE_UINT8);
  const auto re = read_all<double>(f, "fixed_point_multiplier_real", H5T_NATIVE_DOUBLE);
  const auto im = read_all<double>(f, "fixed_point_multiplier_imag", H5T_NATIVE_DOUBLE);
  std::uint64_t with_stable = 0, only_unstable = 0, none = 0, map_2d = 0, rk4 = 0, cells = 0;
  for (std::size_t c = 0; c < 15; ++c) {
    INFO("cell " << c);
    if (c >= 5 && c < 9) {  // unit 2: missing everywhere
      CHECK(count[c] == 255);
      CHECK(dim[c] == 255);
      CHECK(undecided[c] == 255);
      CHECK(steps[c] == 18446744073709551615ull);
      for (std::size_t i = 0; i < 3; ++i) CHECK((std::isnan(height[3 * c + i]) && stable[3 * c + i] == 255));
      continue;
    }
    const AtlasCell e = atlas_cell(c);
    CHECK(count[c] == e.count);
    CHECK(dim[c] == e.map_dimension);
    CHECK(undecided[c] == e.undecided);
    CHECK(steps[c] == e.steps);
    bool any_stable = false;
    for (std::size_t i = 0; i < 3; ++i) {
      CHECK(same_double(height[3 * c + i], e.height[i]));
      CHECK(same_double(speed[3 * c + i], e.speed[i]));
      CHECK(same_double(radius[3 * c + i], e.radius[i]));
      CHECK(stable[3 * c + i] == e.stable[i]);
      any_stable = any_stable || e.stable[i] == 1;
      for (std::size_t m = 0; m < 2; ++m) {
        CHECK(same_double(re[6 * c + 2 * i + m], e.re[i][m]));
        CHECK(same_double(im[6 * c + 2 * i + m], e.im[i][m]));
      }
    }
    for (std::size_t k = kHandAtlasFields; k < kAtlasFields.size(); ++k) {
      INFO("field " << kAtlasFields[k].name);
      const auto v = read_all<double>(f, std::string(kAtlasFields[k].name), H5T_NATIVE_DOUBLE);
      const std::size_t per = atlas_values(kAtlasFields[k].shape, 3);
      REQUIRE(v.size() == 15 * per);
      for (std::size_t j = 0; j < per; ++j) CHECK(same_double(v[per * c + j], later_atlas_value(k, c, j)));
    }
    ++cells, rk4 += e.steps, map_2d += e.map_dimension == 2;
    (any_stable ? with_stable : e.count > 0 ? only_unstable : none)++;
  }
  CHECK(done_flags(f) == std::vector<std::uint8_t>{1, 1, 0, 1, 1, 1});
  CHECK(checksums(f) == std::vector<std::uint64_t>{expected_atlas_checksum(0, 4), expected_atlas_checksum(4, 5), 0,
                                                   expected_atlas_checksum(9, 10), expected_atlas_checksum(10, 14),
                                                   expected_atlas_checksum(14, 15)});
  CHECK(str_attr(f, "summary") ==
        "{\"cells\":" + std::to_string(cells) + ",\"with_stable_fixed_point\":" + std::to_string(with_stable) +
            ",\"only_unstable_fixed_points\":" + std::to_string(only_unstable) + ",\"without_fixed_point\":" +
            std::to_string(none) + ",\"map_1d_cells\":" + std::to_string(cells - map_2d) + ",\"map_2d_cells\":" +
            std::to_string(map_2d) + ",\"rk4_steps\":" + std::to_string(rk4) + "}");

  // The same units in another order, without a resume: the same bytes.
  const std::string again = tmp.file("again.h5");
  {
    ResultFile file = ResultFile::create(again, sweep, false, 4, {}, schema);
    for (std::size_t u : {5, 4, 3, 1, 0}) write_atlas_unit(file, u, 3);
    file.finish_records();
  }
  CHECK(file_bytes(again) == file_bytes(path));

  // A done chunk changed behind the file's back (one multiplier of cell 11, the second of its
  // trailing dimensions, in unit 4) fails its checksum on resume and is recomputed.
  const std::string damaged = tmp.file("damaged.h5");
  {
    ResultFile file = ResultFile::create(damaged, sweep, false, 4, {}, schema);
    for (std::size_t u : {0, 1, 3, 4, 5}) write_atlas_unit(file, u, 3);
    file.flush();
  }
  {
    Id f2(H5Fopen((damaged + ".partial").c_str(), H5F_ACC_RDWR, H5P_DEFAULT), H5Fclose);
    Id ds = dset(f2, "fixed_point_multiplier_imag");
    Id space(H5Dget_space(ds), H5Sclose);
    const hsize_t start[4] = {2, 1, 1, 1}, count[4] = {1, 1, 1, 1};  // cell (2, 1) = flat 11
    REQUIRE(H5Sselect_hyperslab(space, H5S_SELECT_SET, start, nullptr, count, nullptr) >= 0);
    Id mem(H5Screate_simple(1, count, nullptr), H5Sclose);
    const double v = 42.0;
    REQUIRE(H5Dwrite(ds, H5T_NATIVE_DOUBLE, mem, space, H5P_DEFAULT, &v) >= 0);
  }
  {
    ResultFile file = ResultFile::resume(damaged, sweep, {}, schema);
    CHECK(file.units_rejected() == 1);
    CHECK(file.done() == std::vector<std::uint8_t>{1, 1, 0, 1, 0, 1});
    write_atlas_unit(file, 4, 3);
    file.finish_records();
  }
  CHECK(file_bytes(damaged) == file_bytes(path));
}

TEST_CASE("h5: atlas stored chunks: encode_stored gives HDF5's bytes over the trailing dimensions", "[h5]") {
  TempDir tmp;
  Sweep sweep = plane_sweep();  // 3 x 5 in chunks of 4: units 1, 3 and 5 are edge chunks
  sweep.fixed_points.max_fixed_points = 3;
  const RecordSchema schema = atlas_schema(sweep, false);
  const auto columns_of = [](const WorkUnit& u) {
    std::vector<FixedPointResult> rs;
    for (std::size_t c = u.begin; c < u.end; ++c) rs.push_back(synthetic_fixed_points(c));
    return atlas_columns(rs, 3);
  };
  check_stored_chunks(tmp, sweep, schema, 4, columns_of,
                      [](const WorkUnit& u) { return expected_atlas_checksum(u.begin, u.end); },
                      3 /* fixed_point_multiplier_real, over both trailing dimensions */);
}

TEST_CASE("h5: the atlas's canonical file written while it runs has the bytes of the copy at finish", "[h5]") {
  TempDir tmp;
  Sweep sweep = plane_sweep();
  sweep.fixed_points.max_fixed_points = 3;
  const RecordSchema schema = atlas_schema(sweep, false);
  // In order in one session: the early copy, published by finish_records().
  const std::string early = tmp.file("early.h5");
  {
    ResultFile file = ResultFile::create(early, sweep, false, 4, {}, schema);
    write_atlas_unit(file, 0, 3);
    CHECK(fs::exists(early + ".tmp"));
    for (std::size_t u = 1; u < 6; ++u) write_atlas_unit(file, u, 3);
    FinishTimes times;
    const auto totals = file.finish_records(&times);
    const auto* atlas = dynamic_cast<const AtlasTotals*>(totals.get());
    REQUIRE(atlas != nullptr);
    CHECK(atlas->totals.cells == 15);
    CHECK(times.commit == 0.0);  // published without a last checkpoint of the partial file
  }
  CHECK_FALSE(fs::exists(early + ".tmp"));
  CHECK_FALSE(fs::exists(early + ".partial"));
  {
    Id f = open_ro(early);
    CHECK(done_flags(f) == std::vector<std::uint8_t>(6, 1));
    CHECK(checksums(f)[1] == expected_atlas_checksum(4, 5));
  }
  // A unit written again after its early copy: the copy of the partial file at finish.
  const std::string again = tmp.file("again.h5");
  {
    ResultFile file = ResultFile::create(again, sweep, false, 4, {}, schema);
    for (std::size_t u = 0; u < 6; ++u) write_atlas_unit(file, u, 3);
    write_atlas_unit(file, 2, 3);
    file.finish_records();
  }
  CHECK(file_bytes(again) == file_bytes(early));
  // Out of order, interrupted, resumed: the first session's units come from the partial file.
  const std::string resumed = tmp.file("resumed.h5");
  {
    ResultFile file = ResultFile::create(resumed, sweep, false, 4, {}, schema);
    for (std::size_t u : {4, 0, 2}) write_atlas_unit(file, u, 3);
    file.flush();
  }
  CHECK_FALSE(fs::exists(resumed + ".tmp"));
  {
    ResultFile file = ResultFile::resume(resumed, sweep, {}, schema);
    for (std::size_t u : {5, 1, 3}) write_atlas_unit(file, u, 3);
    file.finish_records();
  }
  CHECK(file_bytes(resumed) == file_bytes(early));
}

TEST_CASE("ResultFile: chunks encoded on several threads while another writes them give the bytes of write_unit",
          "[h5]") {
  // encode_unit() is what runner_parallel.cpp calls outside its writer lock: here four threads
  // encode the units of a 3-D grid while this thread writes each as it arrives (write_encoded);
  // the file must be the one that write_unit() in unit order makes, byte for byte.
  TempDir tmp;
  const Sweep sweep = cube_sweep(kCubeJson);
  const std::string serial = tmp.file("serial.h5"), threaded = tmp.file("threaded.h5");
  {
    ResultFile file = ResultFile::create(serial, sweep, false, 4);
    for (std::size_t u = 0; u < file.layout().units.size(); ++u) write_unit(file, u);
    file.finish();
  }
  {
    ResultFile file = ResultFile::create(threaded, sweep, false, 4);
    const std::size_t units = file.layout().units.size();
    REQUIRE(units > 8);
    std::mutex m;
    std::condition_variable ready;
    std::vector<EncodedUnit> arrived;
    std::atomic<std::size_t> next{0};
    std::vector<std::thread> workers;
    for (int t = 0; t < 4; ++t)
      workers.emplace_back([&] {
        // Units from the back: they arrive out of order.
        for (std::size_t k; (k = next++) < units;) {
          const std::size_t unit = units - 1 - k;
          const WorkUnit u = file.layout().units[unit];
          std::vector<RunResult> rs;
          for (std::size_t f = u.begin; f < u.end; ++f) rs.push_back(synthetic(f));
          EncodedUnit e = file.encode_unit(unit, basin_columns(rs));
          CHECK(e.unit() == unit);
          const std::lock_guard<std::mutex> lock(m);
          arrived.push_back(std::move(e));
          ready.notify_one();
        }
      });
    for (std::size_t written = 0; written < units; ++written) {
      std::unique_lock<std::mutex> lock(m);
      ready.wait(lock, [&] { return !arrived.empty(); });
      EncodedUnit e = std::move(arrived.back());
      arrived.pop_back();
      lock.unlock();
      file.write_encoded(std::move(e));
    }
    for (std::thread& w : workers) w.join();
    CHECK(file.done() == std::vector<std::uint8_t>(units, 1));
    CHECK_THROWS_AS(file.encode_unit(units, Columns{}), std::out_of_range);
    file.finish();
  }
  CHECK(file_bytes(threaded) == file_bytes(serial));
}
