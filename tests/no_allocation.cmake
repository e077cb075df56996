# no_allocation_test.cpp built twice more, to measure what removes the allocations that remain at
# the paper's sizes (Eigen's GEMM packing buffers): a stack limit large enough for every packing
# buffer, and the BLAS backend. In both, single-threaded steps must allocate nothing at any size
# (SIMBA_GEMM_ALLOCATION_FREE). Built in the default configuration only: a SIMBA_USE_BLAS build's
# no_allocation_test is itself the BLAS measurement, and sanitizer builds change stack and heap.
# Both are slow checks (labels "slow;allocation"), outside the default build: the README's test
# command does not compile them (about 30 s of CPU each); `ctest -L allocation` builds and runs them.
function(simba_allocation_variant target)
  set_target_properties(${target} PROPERTIES EXCLUDE_FROM_ALL ON)
  add_test(NAME ${target}_build
    COMMAND ${CMAKE_COMMAND} --build ${PROJECT_BINARY_DIR} --target ${target} --config $<CONFIG>)
  set_tests_properties(${target}_build PROPERTIES
    FIXTURES_SETUP ${target}_built LABELS "slow;allocation" TIMEOUT 1200)
  add_test(NAME ${target} COMMAND ${target})
  set_tests_properties(${target} PROPERTIES
    FIXTURES_REQUIRED ${target}_built LABELS "slow;allocation")
endfunction()
# The allocation program itself (no_allocation_tests: the SimBa networks and SAC, SimbaV2, the heads,
# TD3 and PPO) is a slow check too, outside the default build: 53 s of compile CPU, a tenth of the
# README's test command, which was over its 5-minute budget, and its cases are the slowest unit
# tests (6-9 s each at the paper's sizes). `ctest -L allocation` builds and runs it; CI runs it in
# its slow phase and in the optional-packages-hidden, sanitizer and BLAS builds.
if(TARGET no_allocation_tests)
  simba_allocation_variant(no_allocation_tests)
endif()
if(NOT SIMBA_TEST_TARGET_no_allocation_test)  # left out by SIMBA_TEST_PROGRAMS
  return()
endif()
if((SIMBA_USE_BLAS OR SIMBA_USE_ONEDNN) AND NOT SIMBA_SANITIZE)
  # no_allocation_test itself (in the program SIMBA_TEST_TARGET_no_allocation_test names) is the
  # BLAS or the oneDNN build. oneDNN: what the counter sees (operator new, Eigen's heap) is zero on
  # one thread; dnnl_sgemm's own packing buffer, one posix_memalign per product (74 KB to 2.5 MB at
  # the critic's shapes, measured with malloc interposed), is outside what it counts
  # (include/simba/core/gemm_onednn.hpp); on two threads see report() in no_allocation_test.cpp.
  target_compile_definitions(${SIMBA_TEST_TARGET_no_allocation_test} PRIVATE
    SIMBA_GEMM_ALLOCATION_FREE)
elseif(NOT SIMBA_SANITIZE)
  # Eigen sizes its packing blocks from the CPU's cache sizes at run time; on a 48 KiB L1 / 1 MiB
  # L2 core the largest buffer of a critic step (hidden 512) is 2 MiB. Measurement only: this is
  # not a setting to recommend, as one product then puts up to twice the limit on the stack.
  set(SIMBA_TEST_STACK_LIMIT 3145728)
  add_executable(no_allocation_stack_limit_test no_allocation/no_allocation_test.cpp)
  simba_test_optimization(no_allocation_stack_limit_test)
  target_include_directories(no_allocation_stack_limit_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(no_allocation_stack_limit_test PRIVATE simba_project_options
                        GTest::gtest GTest::gtest_main)
  target_compile_definitions(no_allocation_stack_limit_test PRIVATE
    EIGEN_STACK_ALLOCATION_LIMIT=${SIMBA_TEST_STACK_LIMIT} SIMBA_GEMM_ALLOCATION_FREE)
  simba_allocation_variant(no_allocation_stack_limit_test)

  set(BLA_VENDOR OpenBLAS)
  find_package(BLAS)
  if(NOT BLAS_FOUND)
    message(STATUS "simba: OpenBLAS not found: no_allocation_blas_test not built")
  endif()
  if(BLAS_FOUND)
    add_executable(no_allocation_blas_test no_allocation/no_allocation_test.cpp)
    simba_test_optimization(no_allocation_blas_test)
    target_include_directories(no_allocation_blas_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    target_link_libraries(no_allocation_blas_test PRIVATE simba_project_options BLAS::BLAS
                          GTest::gtest GTest::gtest_main)
    target_compile_definitions(no_allocation_blas_test PRIVATE
      EIGEN_USE_BLAS SIMBA_GEMM_ALLOCATION_FREE)
    simba_allocation_variant(no_allocation_blas_test)
  endif()
endif()
