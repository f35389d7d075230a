find_package(Catch2 2 REQUIRED)
include(Catch)

add_executable(slipsweep_tests
  main.cpp
  test_engine.cpp
  test_h5_output.cpp
  test_sweep_json.cpp
  test_sweep_inputs.cpp
  test_batch.cpp
  test_classify.cpp
  test_fields_doc.cpp
  test_cli_units.cpp
  test_shard.cpp
  test_fixedpoints.cpp
  test_files.cpp
  test_atlas_run.cpp
  test_gait.cpp
  test_fixedpoint_ends.cpp
  test_boundaries.cpp
  test_boundaries_2d.cpp
  test_boundaries_file.cpp
  test_estimate_products.cpp
  test_commands.cpp
)
target_include_directories(slipsweep_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(slipsweep_tests PRIVATE slipsweep_core slipsweep_cli Catch2::Catch2)
# test_h5_output.cpp reads the result files back with the HDF5 C API, through the HDF5 the
# product links (static where available): one HDF5 in the process, the one that ships.
target_include_directories(slipsweep_tests PRIVATE ${HDF5_INCLUDE_DIRS})
target_link_libraries(slipsweep_tests PRIVATE ${SLIPSWEEP_HDF5_LINK})
target_compile_definitions(slipsweep_tests PRIVATE SLIPSWEEP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# The run-time estimate checks compare a short CPU-time sample with a measured run: another
# test on the other core (shared caches) skews the sample, so they run alone.
catch_discover_tests(slipsweep_tests TEST_SPEC "~[estimate]")
catch_discover_tests(slipsweep_tests TEST_SPEC "[estimate]" PROPERTIES RUN_SERIAL TRUE)

# HDF5 file read back by xarray (netCDF4 engine): the [xarray-fixture] case writes the file,
# xarray_open.py checks it with /usr/bin/python3 (the python3 on PATH may lack xarray).
target_compile_definitions(slipsweep_tests PRIVATE SLIPSWEEP_XARRAY_FIXTURE="${CMAKE_CURRENT_BINARY_DIR}/xarray_fixture.h5")
add_test(NAME h5_xarray_fixture COMMAND slipsweep_tests "[xarray-fixture]")
set_tests_properties(h5_xarray_fixture PROPERTIES FIXTURES_SETUP h5_xarray_file)
find_program(SLIPSWEEP_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(SLIPSWEEP_PYTHON)
  add_test(NAME h5_xarray_open COMMAND ${SLIPSWEEP_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/xarray_open.py
           ${CMAKE_CURRENT_BINARY_DIR}/xarray_fixture.h5)
  set_tests_properties(h5_xarray_open PROPERTIES FIXTURES_REQUIRED h5_xarray_file SKIP_RETURN_CODE 77 LABELS python)
else()
  message(STATUS "No /usr/bin/python3: the xarray check of the HDF5 layout is not registered")
endif()

# analysis/ scripts: synthetic result, trace and return-map files; needs numpy,
# h5py and matplotlib for /usr/bin/python3 (Debian packages), skipped (77) without them.
if(NOT SLIPSWEEP_PYTHON)
  find_program(SLIPSWEEP_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
endif()
if(SLIPSWEEP_PYTHON)
  # Synthetic files with known contents, plus the real pipeline on the quick-start sweep.
  add_test(NAME analysis
           COMMAND ${SLIPSWEEP_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_analysis.py
                   --slipsweep $<TARGET_FILE:slipsweep> --sweep ${PROJECT_SOURCE_DIR}/sweeps/quickstart.json)
  set_tests_properties(analysis PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 900 LABELS python)
endif()

# The command line end to end (exit codes, no half-written output, thread/engine invariance).
if(SLIPSWEEP_PYTHON)
  add_test(NAME cli COMMAND ${SLIPSWEEP_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_cli.py $<TARGET_FILE:slipsweep>)
  set_tests_properties(cli PROPERTIES SKIP_RETURN_CODE 77 LABELS python)
endif()

# Interrupted sweeps and --resume.
if(SLIPSWEEP_PYTHON)
  add_test(NAME resume COMMAND ${SLIPSWEEP_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_resume.py $<TARGET_FILE:slipsweep>)
  set_tests_properties(resume PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 900 LABELS python)
endif()

# run --verbose: the phase times add up to the run's wall time.
if(SLIPSWEEP_PYTHON)
  add_test(NAME verbose COMMAND ${SLIPSWEEP_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_verbose.py
           $<TARGET_FILE:slipsweep> ${PROJECT_SOURCE_DIR}/sweeps/bench.json)
  set_tests_properties(verbose PROPERTIES SKIP_RETURN_CODE 77 LABELS python)
endif()

# A disk that fills up during a sweep (needs root to mount a tmpfs; skipped otherwise).
if(SLIPSWEEP_PYTHON)
  add_test(NAME disk_full COMMAND ${SLIPSWEEP_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_disk_full.py
           $<TARGET_FILE:slipsweep> ${PROJECT_SOURCE_DIR}/sweeps/seyfarth2002.json)
  set_tests_properties(disk_full PROPERTIES SKIP_RETURN_CODE 77 LABELS python RUN_SERIAL TRUE)
endif()

# The Slurm path (scripts/slurm/) on a real single-node Slurm cluster that the test starts on
# localhost (slurmctld, slurmd, munge: scripts/setup.sh installs them; missing Slurm fails, it
# is not skipped). One at a time: the cluster's daemons and scheduler share the machine.
if(SLIPSWEEP_PYTHON)
  add_test(NAME slurm COMMAND ${SLIPSWEEP_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_slurm.py
           $<TARGET_FILE:slipsweep> --sweep ${PROJECT_SOURCE_DIR}/sweeps/quickstart.json)
  set_tests_properties(slurm PROPERTIES RUN_SERIAL TRUE LABELS python TIMEOUT 900)
endif()

# Sharded runs and their merge from the command line (byte-identical to a single run, refusals).
if(SLIPSWEEP_PYTHON)
  add_test(NAME shard_cli COMMAND ${SLIPSWEEP_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_shard_cli.py $<TARGET_FILE:slipsweep>)
  set_tests_properties(shard_cli PROPERTIES SKIP_RETURN_CODE 77 LABELS python TIMEOUT 900)
endif()

# The files slipsweep writes, tried as a hostile user would (docs/safety.md): planted links,
# concurrent commands (real processes), outputs that are inputs, numeric options out of bounds.
if(SLIPSWEEP_PYTHON)
  add_test(NAME safety COMMAND ${SLIPSWEEP_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_safety.py $<TARGET_FILE:slipsweep>)
  set_tests_properties(safety PROPERTIES SKIP_RETURN_CODE 77 LABELS python TIMEOUT 900)
endif()

# Hostile and mistaken sweep files on every command that reads one.
if(SLIPSWEEP_PYTHON)
  add_test(NAME cli_inputs COMMAND ${SLIPSWEEP_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_cli_inputs.py
           $<TARGET_FILE:slipsweep>)
  set_tests_properties(cli_inputs PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600 LABELS python)
endif()

# The stability atlas end to end (slipsweep fixedpoints, xarray, plot_stability.py).
if(SLIPSWEEP_PYTHON)
  add_test(NAME fixedpoints_cli COMMAND ${SLIPSWEEP_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_fixedpoints_cli.py
           $<TARGET_FILE:slipsweep>)
  set_tests_properties(fixedpoints_cli PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 900 LABELS python)
endif()

# Stability boundaries end to end (slipsweep boundaries: CSV, HDF5, refusals).
if(SLIPSWEEP_PYTHON)
  add_test(NAME boundaries_cli COMMAND ${SLIPSWEEP_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_boundaries_cli.py
           $<TARGET_FILE:slipsweep>)
  set_tests_properties(boundaries_cli PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 900 LABELS python)
endif()

# The Python module (python/): every call against the command line's files, with Debian's pytest.
if(SLIPSWEEP_PYTHON AND TARGET slipsweep_python)
  add_test(NAME python_module COMMAND ${SLIPSWEEP_PYTHON} -m pytest -q -p no:cacheprovider ${PROJECT_SOURCE_DIR}/python/tests)
  set_tests_properties(python_module PROPERTIES LABELS python TIMEOUT 1500
    ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python;SLIPSWEEP_CLI=$<TARGET_FILE:slipsweep>")
endif()

# The test build of SLIPSWEEP_TEST_EXTRA_FIELD (CMakeLists.txt): the Python tests learn of its
# undocumented extra row from this variable (testlib.test_extra_fields).
if(SLIPSWEEP_TEST_EXTRA_FIELD)
  get_directory_property(SLIPSWEEP_DIRECTORY_TESTS TESTS)
  if(SLIPSWEEP_DIRECTORY_TESTS)
    set_property(TEST ${SLIPSWEEP_DIRECTORY_TESTS} APPEND PROPERTY ENVIRONMENT SLIPSWEEP_TEST_EXTRA_FIELD=1)
  endif()
endif()
