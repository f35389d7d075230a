cmake_minimum_required(VERSION 3.25)
project(slipsweep VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(SLIPSWEEP_PORTABLE "Build for a generic x86-64 target instead of -march=native" OFF)
option(SLIPSWEEP_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(SLIPSWEEP_TESTS "Build the test suite" ON)
set(SLIPSWEEP_LANE_REGISTERS 2 CACHE STRING "SIMD registers per quantity in the batch engine (lanes = width x this)")

# Numerics flags, applied to every target of the project:
#  -fno-math-errno  lets GCC inline vector sqrt (7-8x on the stance kernel);
#  -ffp-contract=off keeps scalar and SIMD lanes bit-identical (no FMA contraction
#                   that one path would do and the other not); never -ffast-math,
#                   which would break the NaN checks of the classifier.
add_compile_options(-fno-math-errno -ffp-contract=off -Wall -Wextra)
if(CMAKE_BUILD_TYPE STREQUAL "Release" OR CMAKE_BUILD_TYPE STREQUAL "RelWithDebInfo")
  if(SLIPSWEEP_PORTABLE)
    add_compile_options(-O3)
  else()
    add_compile_options(-O3 -march=native)
  endif()
endif()
if(SLIPSWEEP_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

# A test build: one more row in the basin and the atlas field tables (fields.hpp, atlas.hpp)
# that no code but the tables knows, to check that a new row needs no other edit
# (docs/architecture.md, "Add a result field"). Its files are not a product's.
option(SLIPSWEEP_TEST_EXTRA_FIELD "Test build: one extra basin field and one extra atlas field" OFF)
if(SLIPSWEEP_TEST_EXTRA_FIELD)
  add_compile_definitions(SLIPSWEEP_TEST_EXTRA_FIELD)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(HDF5 REQUIRED COMPONENTS C HL)
find_package(ZLIB REQUIRED)  # the canonical copy decodes stored chunks (h5_schema.cpp)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 CONFIG REQUIRED)

# The numerical core: engine, sweep model, JSON, HDF5 and the OpenMP runner.
add_library(slipsweep_core
  src/model.cpp
  src/text_format.cpp
  src/engine.cpp
  src/sweep.cpp
  src/h5_util.cpp
  src/h5_schema.cpp
  src/h5_output.cpp
  src/h5_merge.cpp
  src/h5_canonical.cpp
  src/h5_stored.cpp
  src/h5_status.cpp
  src/shard.cpp
  src/summary_json.cpp
  src/sweep_json.cpp
  src/json_reader.cpp
  src/sweep_checks.cpp
  src/sweep_file.cpp
  src/cell_choice.cpp
  src/batch.cpp
  src/trace.cpp
  src/series_products.cpp
  src/h5_series.cpp
  src/progress.cpp
  src/runner_parallel.cpp
  src/fixedpoints.cpp
  src/search_1d.cpp
  src/atlas.cpp
  src/boundaries.cpp
  src/boundaries_2d.cpp
  src/boundaries_existence.cpp
  src/boundaries_records.cpp
  src/boundaries_run.cpp
  src/h5_boundaries.cpp
  src/records.cpp
  src/files.cpp
  src/result_kinds.cpp
  src/atlas_json.cpp
  src/commands.cpp
)
target_include_directories(slipsweep_core PUBLIC include PRIVATE ${HDF5_INCLUDE_DIRS})
# HDF5 linked statically where its -dev package ships the static libraries: the shared
# libhdf5 loads about 35 more libraries (curl, gnutls, krb5, ...) at every start, about 20 ms
# of CPU per process before main (docs/performance.md).
option(SLIPSWEEP_STATIC_HDF5 "Link HDF5 statically when its static libraries are installed" ON)
set(SLIPSWEEP_HDF5_LINK ${HDF5_LIBRARIES} ${HDF5_HL_LIBRARIES})
if(SLIPSWEEP_STATIC_HDF5 AND HDF5_C_LIBRARY_hdf5 AND HDF5_C_LIBRARY_hdf5_hl)
  string(REGEX REPLACE "\\.so$" ".a" hdf5_static "${HDF5_C_LIBRARY_hdf5}")
  string(REGEX REPLACE "\\.so$" ".a" hdf5_hl_static "${HDF5_C_LIBRARY_hdf5_hl}")
  find_library(SLIPSWEEP_SZ_LIBRARY sz)
  if(EXISTS "${hdf5_static}" AND EXISTS "${hdf5_hl_static}" AND SLIPSWEEP_SZ_LIBRARY)
    set(SLIPSWEEP_HDF5_LINK "${hdf5_hl_static}" "${hdf5_static}" ZLIB::ZLIB ${SLIPSWEEP_SZ_LIBRARY} m dl)
    message(STATUS "slipsweep: HDF5 linked statically (${hdf5_static})")
  endif()
endif()
# A shared module (the Python core) cannot take the non-PIC static libraries: a target with
# the property SLIPSWEEP_SHARED_HDF5 links the core with the shared HDF5.
set(SLIPSWEEP_HDF5_SHARED_LINK ${HDF5_LIBRARIES} ${HDF5_HL_LIBRARIES})
target_link_libraries(slipsweep_core PUBLIC Eigen3::Eigen OpenMP::OpenMP_CXX nlohmann_json::nlohmann_json
  PRIVATE "$<$<NOT:$<BOOL:$<TARGET_PROPERTY:SLIPSWEEP_SHARED_HDF5>>>:${SLIPSWEEP_HDF5_LINK}>"
          "$<$<BOOL:$<TARGET_PROPERTY:SLIPSWEEP_SHARED_HDF5>>:${SLIPSWEEP_HDF5_SHARED_LINK}>" ZLIB::ZLIB)
# EIGEN_FAST_MATH=0: Eigen's AVX-512 psqrt otherwise uses rsqrt14 plus Newton steps, which is
# not correctly rounded and made SIMD lanes differ from the scalar engine in the last bit.
target_compile_definitions(slipsweep_core PUBLIC SLIPSWEEP_VERSION="${PROJECT_VERSION}" EIGEN_FAST_MATH=0
  SLIPSWEEP_LANE_REGISTERS=${SLIPSWEEP_LANE_REGISTERS})

# The command line's own code: benchmark, run-time estimate, bench JSON (also linked by the
# unit tests), and the executable.
add_library(slipsweep_cli STATIC src/bench.cpp src/bench_json.cpp src/estimate_products.cpp)
target_link_libraries(slipsweep_cli PUBLIC slipsweep_core)
# The flags the benchmark reports next to its figures, and where it finds its default workload.
string(TOUPPER "${CMAKE_BUILD_TYPE}" _build_type)
get_directory_property(_compile_options COMPILE_OPTIONS)
string(JOIN " " _flags_text ${_compile_options} ${CMAKE_CXX_FLAGS} ${CMAKE_CXX_FLAGS_${_build_type}})
target_compile_definitions(slipsweep_cli PRIVATE SLIPSWEEP_CXX_FLAGS="${_flags_text}"
  SLIPSWEEP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(slipsweep src/cli_main.cpp src/cli_signals.cpp)
target_link_libraries(slipsweep PRIVATE slipsweep_cli CLI11::CLI11)

# The Python module `import slipsweep` (python/): the compiled core slipsweep._core over the
# library plus the package python/slipsweep/, both in build/python (PYTHONPATH=build/python).
# Built when pybind11 is found (Debian: pybind11-dev, python3-pybind11), for /usr/bin/python3.
option(SLIPSWEEP_PYTHON_MODULE "Build the Python module when pybind11 is found" ON)
if(SLIPSWEEP_PYTHON_MODULE)
  if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python_EXECUTABLE /usr/bin/python3)
  endif()
  set(PYBIND11_FINDPYTHON ON)
  if(NOT DEFINED CMAKE_INTERPROCEDURAL_OPTIMIZATION)
    set(CMAKE_INTERPROCEDURAL_OPTIMIZATION OFF)  # pybind11 would add -flto: minutes of serial link
  endif()
  find_package(Python COMPONENTS Interpreter Development.Module QUIET)
  if(Python_FOUND)
    find_package(pybind11 CONFIG QUIET)
  endif()
  if(pybind11_FOUND)
    # The core goes into a shared module too: position-independent code.
    set_target_properties(slipsweep_core PROPERTIES POSITION_INDEPENDENT_CODE ON)
    set(SLIPSWEEP_PYTHON_DIR ${CMAKE_BINARY_DIR}/python)
    pybind11_add_module(slipsweep_python python/slipsweep_module.cpp)
    target_link_libraries(slipsweep_python PRIVATE slipsweep_core)
    target_include_directories(slipsweep_python PRIVATE src)  # progress.hpp
    set_target_properties(slipsweep_python PROPERTIES OUTPUT_NAME _core SLIPSWEEP_SHARED_HDF5 ON
      LIBRARY_OUTPUT_DIRECTORY ${SLIPSWEEP_PYTHON_DIR}/slipsweep)
    # The pure-Python layer, copied next to the compiled core at every build.
    file(GLOB SLIPSWEEP_PY_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/python/slipsweep/*.py)
    add_custom_command(TARGET slipsweep_python POST_BUILD
      COMMAND ${CMAKE_COMMAND} -E copy_if_different ${SLIPSWEEP_PY_SOURCES} ${SLIPSWEEP_PYTHON_DIR}/slipsweep/)
    message(STATUS "slipsweep: Python module for ${Python_EXECUTABLE} in ${SLIPSWEEP_PYTHON_DIR}")
  else()
    message(STATUS "slipsweep: pybind11 or the Python headers not found: no Python module")
  endif()
endif()

if(SLIPSWEEP_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

# Optional: a second implementation of a plane sweep in the style of Boost.Odeint (fixed-step
# runge_kutta4 on a std::array state), for the comparison of docs/performance.md. Built only
# where the Boost headers are installed; slipsweep itself does not use Boost.
find_package(Boost 1.70 QUIET)
if(Boost_FOUND)
  add_executable(odeint_sweep tests/reference/odeint_sweep.cpp)
  target_include_directories(odeint_sweep PRIVATE ${HDF5_INCLUDE_DIRS})
  target_link_libraries(odeint_sweep PRIVATE Boost::headers OpenMP::OpenMP_CXX nlohmann_json::nlohmann_json
    ${SLIPSWEEP_HDF5_LINK})
  if(SLIPSWEEP_TESTS)
    # The second implementation classifies the quick-start plane like slipsweep (all 4096 cells
    # agree today; the test allows 0.5% for round-off-level differences on basin boundaries).
    add_test(NAME odeint_reference COMMAND sh -c
      "$<TARGET_FILE:slipsweep> run ${PROJECT_SOURCE_DIR}/sweeps/quickstart.json -o odeint_reference.h5 --force --quiet && $<TARGET_FILE:odeint_sweep> ${PROJECT_SOURCE_DIR}/sweeps/quickstart.json --compare odeint_reference.h5 --min-agreement 0.995")
  endif()
endif()
