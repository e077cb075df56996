# cli_tests runs the built simba_sac example (and examples/plot_learning_curves.sh): it
# needs the program's path and must be built after it. Without examples (SIMBA_BUILD_EXAMPLES=OFF,
# e.g. the sanitizer build) it is not built at all (tests/CMakeLists.txt).
#
# A slow check (labels "slow;cli"), outside the default build like simba_sac itself: the two cost
# about 120 s of compile CPU (simba_sac instantiates every agent, CLI11 and nlohmann/json), a third
# of what the README's test command compiled, which kept that command over its 5-minute budget.
# `ctest -L cli` (or -L slow) builds both, then runs every case of the program as one test; its
# output names the failing case.
if(TARGET simba_sac AND TARGET cli_tests)
  target_compile_definitions(cli_tests PRIVATE
    SIMBA_SAC_EXECUTABLE="$<TARGET_FILE:simba_sac>"
    SIMBA_SAC_WORK_DIR="${CMAKE_CURRENT_BINARY_DIR}/simba_sac_cli"
    SIMBA_PLOT_SCRIPT="${PROJECT_SOURCE_DIR}/examples/plot_learning_curves.sh")
  add_dependencies(cli_tests simba_sac)
  if(TARGET simba_dmc)  # simba_sac trains the DMC tasks (examples/CMakeLists.txt)
    target_compile_definitions(cli_tests PRIVATE SIMBA_SAC_WITH_DMC)
  endif()
  set_target_properties(cli_tests PROPERTIES EXCLUDE_FROM_ALL ON)
  add_test(NAME cli_tests_build
    COMMAND ${CMAKE_COMMAND} --build ${PROJECT_BINARY_DIR} --target cli_tests
            --config $<CONFIG>)
  set_tests_properties(cli_tests_build PROPERTIES
    FIXTURES_SETUP simba_sac_cli_built LABELS "slow;cli" TIMEOUT 1200)
  add_test(NAME cli_tests COMMAND cli_tests)
  set_tests_properties(cli_tests PROPERTIES
    FIXTURES_REQUIRED simba_sac_cli_built LABELS "slow;cli" TIMEOUT 1200)
endif()
