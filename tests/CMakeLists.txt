find_package(GTest REQUIRED)
include(GoogleTest)

# Test files are tests/<name>_test.cpp. Files that test related code are compiled together, as one
# translation unit (CMake's unity build), into one program per group below: they share the
# instantiations of Eigen, the layers and SAC that separate files would each compile again, which
# is most of a test file's compile time (five SAC test files: 125 s of CPU apart, 62 s together at
# -O3). A file in no group is a program of its own, named after it. Test names (Suite.Case) are the
# same either way, so `ctest -R` and `--gtest_filter` pick tests as before; -DSIMBA_TEST_UNITY=OFF
# compiles each file separately (faster to rebuild one file while working on it).
set(SIMBA_TEST_PROGRAMS "" CACHE STRING
    "Test files to build, e.g. linear_test;sac_test (empty: every tests/*_test.cpp)")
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

# Compiled-mode groups: they link simba::compiled where it is built.
set(SIMBA_TEST_GROUP_nn_tests
    init_test parameter_store_test layer_test layer_norm_test relu_test residual_block_test
    running_norm_test sequential_test heads_test mlp_encoder_test network_test denormals_test
    linear_test simba_encoder_test gemm_test gemm_bf16_test parallel_test)
# The RL stack, its checkpoints, the task registry and the analyses in one program: they all
# instantiate SAC, the trainer, the environments and the checkpoint archive, which one translation
# unit compiles once.
set(SIMBA_TEST_GROUP_rl_tests
    sac_test sac_losses_test trainer_test trainer_state_test trainer_user_env_test sac_smoke_test
    critic_plasticity_test
    checkpoint_test atomic_file_test agent_checkpoint_test
    env_registry_test examples_presets_test envs_environment_test envs_lqr_policy_report_test
    analysis_plasticity_test analysis_simplicity_test)
# The agents beyond SAC and their parts: SimbaV2's layers (include/simba/v2/) and agent
# (rl/simbav2_*.hpp), the off-policy heads, TD3/DDPG and PPO (issue 13), and the training loop with
# each. One program: they share the trainer, the replay buffer, the environments and the checkpoint
# archive. simba::compiled holds their GEMM kernels.
set(SIMBA_TEST_GROUP_agents_tests
    v2_hyper_normalize_test v2_hyper_dense_test v2_scaler_test v2_hyper_embedder_test
    v2_hyper_lerp_block_test v2_simbav2_encoder_test v2_hyper_head_branch_test
    v2_hyper_tanh_gaussian_head_test v2_hyper_categorical_value_head_test
    v2_simbav2_networks_test v2_categorical_projection_test v2_reward_scaler_test
    v2_simbav2_sac_test v2_torch_agreement_test trainer_simbav2_test
    tanh_test deterministic_tanh_head_test gaussian_policy_head_test td3_test trainer_td3_test
    ppo_test)
# Header-only group: these files count Eigen's allocations (support/eigen_allocation_check.hpp
# redefines eigen_assert), so Eigen's inline functions in their program must all be compiled with
# that definition, not the library's.
set(SIMBA_TEST_GROUP_envs_tests
    envs_pendulum_test envs_mountain_car_continuous_test envs_multi_pendulum_test
    envs_reacher_n_test envs_lqr_distractor_test replay_buffer_test)
# The allocation counts of the SimBa networks and SAC, SimbaV2's and the off-policy heads' and
# TD3's: header-only for the same reason (support/allocation_counter.hpp), and at -O1 (an -O0
# build's Eigen expressions are not what users run).
set(SIMBA_TEST_GROUP_no_allocation_tests
    no_allocation_test v2_no_allocation_test offpolicy_no_allocation_test)
# Largest first: programs are defined in this order, before the single-file ones, so that
# `make -j` starts the longest compiles first and ends on short ones.
set(SIMBA_TEST_GROUPS agents_tests rl_tests nn_tests envs_tests
    no_allocation_tests)
# Programs with a file that redefines eigen_assert or counts allocations
# (support/allocation_counter.hpp, support/eigen_allocation_check.hpp), envs_tests and
# no_allocation_tests, are header-only, for the reason given above (found below by reading the
# files); they are also what tests the header-only mode's kernels (no_allocation_tests runs every
# layer, both heads and SAC's update instantiated in its own program). Both modes run the same code
# from the same headers; only where it is instantiated differs. A separate header-only program for
# linear_test and simba_encoder_test cost 49 s of compile CPU and tested nothing more.
set(SIMBA_HEADER_ONLY_TESTS)

set(SIMBA_SLOW_TEST_PROGRAMS simba_sac_cli_test no_allocation_tests)

file(GLOB SIMBA_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
set(simba_test_targets)
foreach(source ${SIMBA_TEST_SOURCES})
  get_filename_component(name ${source} NAME_WE)
  if(SIMBA_TEST_PROGRAMS AND NOT name IN_LIST SIMBA_TEST_PROGRAMS)
    continue()
  endif()
  # It runs the simba_sac example, so it exists only where that example is built.
  if(name STREQUAL "simba_sac_cli_test" AND NOT TARGET simba_sac)
    continue()
  endif()
  set(target ${name})
  foreach(group ${SIMBA_TEST_GROUPS})
    if(name IN_LIST SIMBA_TEST_GROUP_${group})
      set(target ${group})
    endif()
  endforeach()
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
  # build): simba_sac_cli_test (tests/simba_sac_cli.cmake), no_allocation_tests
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

# Extra test registrations (packaging, slow checks) live in their own files.
file(GLOB SIMBA_TEST_CMAKE CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cmake)
foreach(extra ${SIMBA_TEST_CMAKE})
  include(${extra})
endforeach()
