# simba_sac_cli_test runs the built simba_sac example (and examples/plot_learning_curves.sh): it needs the program's path and must be
# built after it. Without examples (SIMBA_BUILD_EXAMPLES=OFF, e.g. the sanitizer build) it is not
# built at all (tests/CMakeLists.txt).
if(TARGET simba_sac AND TARGET simba_sac_cli_test)
  target_compile_definitions(simba_sac_cli_test PRIVATE
    SIMBA_SAC_EXECUTABLE="$<TARGET_FILE:simba_sac>"
    SIMBA_SAC_WORK_DIR="${CMAKE_CURRENT_BINARY_DIR}/simba_sac_cli"
    SIMBA_PLOT_SCRIPT="${PROJECT_SOURCE_DIR}/examples/plot_learning_curves.sh")
  add_dependencies(simba_sac_cli_test simba_sac)
endif()
