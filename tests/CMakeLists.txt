find_package(Catch2 2 REQUIRED)
include(Catch)

add_executable(slipsweep_tests
  main.cpp
  test_engine.cpp
)
target_include_directories(slipsweep_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(slipsweep_tests PRIVATE slipsweep_core Catch2::Catch2)
catch_discover_tests(slipsweep_tests)
