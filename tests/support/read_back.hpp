#pragma once
// Reading result files back in tests: a whole dataset through the HDF5 C API (the HDF5 the
// product links), and a file's bytes.
#include <hdf5.h>

#include <catch2/catch.hpp>

#include <fstream>
#include <iterator>
#include <string>
#include <vector>

namespace slipsweep::test {

/// The `n` values of dataset `name` of `file`, read as `mem_type`.
template <class T>
std::vector<T> read_dataset(const std::string& file, const std::string& name, hid_t mem_type, std::size_t n) {
  const hid_t f = H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  REQUIRE(f >= 0);
  const hid_t ds = H5Dopen2(f, name.c_str(), H5P_DEFAULT);
  REQUIRE(ds >= 0);
  std::vector<T> v(n);
  REQUIRE(H5Dread(ds, mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()) >= 0);
  H5Dclose(ds);
  H5Fclose(f);
  return v;
}

/// The bytes of the file at `path` (which must be readable).
inline std::string bytes_of(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  REQUIRE(in);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

}  // namespace slipsweep::test
