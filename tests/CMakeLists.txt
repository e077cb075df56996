find_package(GTest REQUIRED)
include(GoogleTest)

# One executable per test file (tests/<name>_test.cpp), so a test can be
# built and run alone: cmake --build build --target <name>_test
set(SIMBA_TEST_PROGRAMS "" CACHE STRING
    "Test programs to build, e.g. linear_test;sac_test (empty: every tests/*_test.cpp)")
# These stay header-only (they link the options target without the compiled library), so that the
# header-only mode's kernels are tested too; every other test uses the compiled mode where it is
# built. Both modes run the same code from the same headers; only where it is instantiated differs.
# Tests that redefine eigen_assert to count allocations (support/allocation_counter.hpp,
# support/eigen_allocation_check.hpp) are header-only too: Eigen's inline functions must be the same
# in every file of a program, and the library's are compiled with Eigen's own eigen_assert.
set(SIMBA_HEADER_ONLY_TESTS linear_test simba_encoder_test)
file(GLOB SIMBA_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
foreach(source ${SIMBA_TEST_SOURCES})
  get_filename_component(name ${source} NAME_WE)
  if(SIMBA_TEST_PROGRAMS AND NOT name IN_LIST SIMBA_TEST_PROGRAMS)
    continue()
  endif()
  # It runs the simba_sac example, so it exists only where that example is built.
  if(name STREQUAL "simba_sac_cli_test" AND NOT TARGET simba_sac)
    continue()
  endif()
  add_executable(${name} ${source})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  file(STRINGS ${source} redefines_eigen_assert
       REGEX "support/(allocation_counter|eigen_allocation_check)\\.hpp|define EIGEN_RUNTIME_NO_MALLOC")
  if(name IN_LIST SIMBA_HEADER_ONLY_TESTS OR redefines_eigen_assert)
    target_link_libraries(${name} PRIVATE simba_project_options GTest::gtest GTest::gtest_main)
  else()
    target_link_libraries(${name} PRIVATE simba_project_programs GTest::gtest GTest::gtest_main)
  endif()
  target_compile_definitions(${name} PRIVATE
    SIMBA_SHARED_DIR="${PROJECT_SOURCE_DIR}/../shared"
    SIMBA_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "unit")
endforeach()

# Extra test registrations (packaging, slow checks) live in their own files.
file(GLOB SIMBA_TEST_CMAKE CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cmake)
foreach(extra ${SIMBA_TEST_CMAKE})
  include(${extra})
endforeach()
