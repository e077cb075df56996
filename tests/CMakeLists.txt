find_package(GTest REQUIRED)
include(GoogleTest)

# Test files are tests/<area>/<name>_test.cpp, and each folder is one program, <area>_tests: the
# files of a folder test related code and are compiled together, as one translation unit (CMake's
# unity build). They share the instantiations of Eigen, the layers and SAC that separate files would
# each compile again, which is most of a test file's compile time (five SAC test files: 125 s of CPU
# apart, 62 s together at -O3). The folders:
#   nn/             layers, networks, GEMM, AdamW, parameter store (links simba::compiled)
#   io/             named tensors and safetensors
#   rl/             SAC, its losses, the trainer, checkpoints, the task registry, the analyses
#   agents/         SimbaV2's layers and agent, the off-policy heads, TD3/DDPG, PPO
#   envs/           the toy tasks and the replay buffer (header-only: counts Eigen's allocations)
#   no_allocation/  allocation counts of every network and agent (header-only, slow label)
#   cli/            the simba_sac program, run as a user runs it (slow label)
# A folder with its own CMakeLists.txt (an optional dependency's tests: interop/, the PyTorch round
# trips) is added as a subdirectory
# instead. Test names (Suite.Case) do not depend on the grouping, so `ctest -R` and
# `--gtest_filter` pick tests as always; -DSIMBA_TEST_UNITY=OFF compiles each file separately
# (faster to rebuild one file while working on it).
set(SIMBA_TEST_PROGRAMS "" CACHE STRING
    "Test files or programs to build, e.g. linear_test;sac_test or rl_tests (empty: every test)")
option(SIMBA_TEST_UNITY "Compile each test group as one translation unit" ON)
# Tests are compiled at -O1 in optimised builds: a third less compile time than -O3, and they spend
# little time running. The code they test is the library's: simba::compiled (the layers'
# kernels, GEMM, AdamW) is compiled with the build type's flags, and the examples too. Set it
# empty to compile the tests with the build type's flags as well.
set(SIMBA_TEST_OPTIMIZATION "-O1" CACHE STRING
    "Optimisation flag for test programs in optimised builds (empty: the build type's)")

# Applies SIMBA_TEST_OPTIMIZATION to a test program (after the configuration's flags, so it wins).
function(simba_test_optimization target)
  if(SIMBA_TEST_OPTIMIZATION)
    target_compile_options(${target} PRIVATE
      "$<$<CONFIG:Release,RelWithDebInfo,MinSizeRel>:${SIMBA_TEST_OPTIMIZATION}>")
  endif()
endfunction()

# Largest first: programs are defined in this order, before any others, so that `make -j` starts
# the longest compiles first and ends on short ones.
set(SIMBA_TEST_GROUPS agents_tests rl_tests nn_tests envs_tests no_allocation_tests cli_tests)
# Programs with a file that redefines eigen_assert or counts allocations
# (support/allocation_counter.hpp, support/eigen_allocation_check.hpp), envs_tests and
# no_allocation_tests, are header-only, for the reason given above (found below by reading the
# files); they are also what tests the header-only mode's kernels (no_allocation_tests runs every
# layer, both heads and SAC's update instantiated in its own program). Both modes run the same code
# from the same headers; only where it is instantiated differs. A separate header-only program for
# linear_test and simba_encoder_test cost 49 s of compile CPU and tested nothing more.
set(SIMBA_HEADER_ONLY_TESTS)

set(SIMBA_SLOW_TEST_PROGRAMS cli_tests no_allocation_tests)

file(GLOB SIMBA_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*/*_test.cpp)
set(simba_test_targets)
set(simba_test_subdirectories)
foreach(source ${SIMBA_TEST_SOURCES})
  get_filename_component(name ${source} NAME_WE)
  get_filename_component(folder ${source} DIRECTORY)
  get_filename_component(area ${folder} NAME)
  if(EXISTS ${folder}/CMakeLists.txt)
    list(APPEND simba_test_subdirectories ${area})
    continue()
  endif()
  set(target ${area}_tests)
  if(SIMBA_TEST_PROGRAMS AND NOT name IN_LIST SIMBA_TEST_PROGRAMS
     AND NOT target IN_LIST SIMBA_TEST_PROGRAMS)
    continue()
  endif()
  # It runs the simba_sac example, so it exists only where that example is built.
  if(area STREQUAL "cli" AND NOT TARGET simba_sac)
    continue()
  endif()
  if(NOT target IN_LIST simba_test_targets)
    list(APPEND simba_test_targets ${target})
    set(simba_test_sources_${target})
  endif()
  list(APPEND simba_test_sources_${target} ${source})
  # Where each file's tests are, for the extra registrations (tests/*.cmake).
  set(SIMBA_TEST_TARGET_${name} ${target})
endforeach()

set(simba_ordered_targets)
foreach(target ${SIMBA_TEST_GROUPS} ${simba_test_targets})
  if(target IN_LIST simba_test_targets AND NOT target IN_LIST simba_ordered_targets)
    list(APPEND simba_ordered_targets ${target})
  endif()
endforeach()
foreach(target ${simba_ordered_targets})
  add_executable(${target} ${simba_test_sources_${target}})
  target_include_directories(${target} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  set(redefines_eigen_assert OFF)
  foreach(source ${simba_test_sources_${target}})
    file(STRINGS ${source} match
         REGEX "support/(allocation_counter|eigen_allocation_check)\\.hpp|define EIGEN_RUNTIME_NO_MALLOC")
    if(match)
      set(redefines_eigen_assert ON)
    endif()
  endforeach()
  if(target IN_LIST SIMBA_HEADER_ONLY_TESTS OR redefines_eigen_assert)
    target_link_libraries(${target} PRIVATE simba_project_options GTest::gtest GTest::gtest_main)
  else()
    target_link_libraries(${target} PRIVATE simba_project_programs GTest::gtest GTest::gtest_main)
  endif()
  target_compile_definitions(${target} PRIVATE
    SIMBA_SHARED_DIR="${PROJECT_SOURCE_DIR}/../shared"
    SIMBA_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data")
  simba_test_optimization(${target})
  set_target_properties(${target} PROPERTIES UNITY_BUILD ${SIMBA_TEST_UNITY}
                                             UNITY_BUILD_BATCH_SIZE 0)
  # Slow checks, registered as one test each with a build fixture instead (outside the default
  # build): cli_tests (tests/simba_sac_cli.cmake), no_allocation_tests
  # (tests/no_allocation.cmake).
  if(NOT target IN_LIST SIMBA_SLOW_TEST_PROGRAMS)
    gtest_discover_tests(${target} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "unit")
  endif()
endforeach()

# The agents' group at -O0 (after SIMBA_TEST_OPTIMIZATION, so it wins): a quarter less compile
# time than -O1 (SimbaV2's part: 47 s against 62 s of CPU, measured back to back on a loaded 2-core
# machine), and its gradient checks at tiny widths and tiny agents still run in a fraction of a
# second; its GEMM kernels come from simba::compiled. The allocation tests (no_allocation_tests)
# stay at -O1.
if(TARGET agents_tests)
  target_compile_options(agents_tests PRIVATE -O0)
endif()

list(REMOVE_DUPLICATES simba_test_subdirectories)
foreach(area ${simba_test_subdirectories})
  add_subdirectory(${area})
endforeach()

# Extra test registrations (packaging, slow checks) live in their own files.
file(GLOB SIMBA_TEST_CMAKE CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cmake)
foreach(extra ${SIMBA_TEST_CMAKE})
  include(${extra})
endforeach()
