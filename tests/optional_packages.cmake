# An optional package must stay optional when it is installed without the packages it only
# recommends (the README and CI install with --no-install-recommends). Debian's libdnnl-dev
# recommends ocl-icd-opencl-dev, and its CMake package requires OpenCL (cmake/SimbaFindDnnl.cmake);
# hiding OpenCL reproduces that machine on one that has it (labels "slow;packaging"):
#  - simba_configures_with_onednn_lacking_opencl: the project configures (benchmarks included,
#    where bench_gemm looks for oneDNN) and says why oneDNN is unavailable;
#  - simba_onednn_option_names_missing_package: -DSIMBA_USE_ONEDNN=ON fails, naming the package.
# Without libdnnl-dev both still hold: the first says "oneDNN not found", the second names
# libdnnl-dev.
set(SIMBA_OPTIONAL_CONFIGURE_OPTIONS
  -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_COMPILER=${CMAKE_CXX_COMPILER}
  -DSIMBA_BUILD_TESTS=OFF -DSIMBA_BUILD_EXAMPLES=OFF -DSIMBA_BUILD_BENCHMARKS=ON
  -DCMAKE_DISABLE_FIND_PACKAGE_OpenCL=ON)
add_test(NAME simba_configures_with_onednn_lacking_opencl
  COMMAND ${CMAKE_COMMAND} -S ${PROJECT_SOURCE_DIR}
          -B ${CMAKE_CURRENT_BINARY_DIR}/optional/onednn_without_opencl
          ${SIMBA_OPTIONAL_CONFIGURE_OPTIONS})
set_tests_properties(simba_configures_with_onednn_lacking_opencl PROPERTIES
  PASS_REGULAR_EXPRESSION "simba: oneDNN [^\n]*(requires OpenCL|not found)[^\n]*unavailable"
  FAIL_REGULAR_EXPRESSION "CMake Error"
  LABELS "slow;packaging")
add_test(NAME simba_onednn_option_names_missing_package
  COMMAND ${CMAKE_COMMAND} -S ${PROJECT_SOURCE_DIR}
          -B ${CMAKE_CURRENT_BINARY_DIR}/optional/onednn_option_without_opencl
          ${SIMBA_OPTIONAL_CONFIGURE_OPTIONS} -DSIMBA_USE_ONEDNN=ON)
set_tests_properties(simba_onednn_option_names_missing_package PROPERTIES
  PASS_REGULAR_EXPRESSION
    "SIMBA_USE_ONEDNN=ON needs oneDNN:.*apt-get[ \n]+install[ \n]+(ocl-icd-opencl-dev|libdnnl-dev)"
  LABELS "slow;packaging")
# MuJoCo (libmujoco-dev) is optional too (cmake/SimbaMujoco.cmake; labels "slow;packaging"):
#  - simba_configures_without_mujoco: hidden, the project configures and says the DMC tasks are
#    unavailable;
#  - simba_mujoco_option_names_missing_package: -DSIMBA_WITH_MUJOCO=ON without it fails, naming
#    the package.
add_test(NAME simba_configures_without_mujoco
  COMMAND ${CMAKE_COMMAND} -S ${PROJECT_SOURCE_DIR}
          -B ${CMAKE_CURRENT_BINARY_DIR}/optional/without_mujoco
          ${SIMBA_OPTIONAL_CONFIGURE_OPTIONS} -DCMAKE_DISABLE_FIND_PACKAGE_mujoco=ON)
set_tests_properties(simba_configures_without_mujoco PROPERTIES
  PASS_REGULAR_EXPRESSION "simba: MuJoCo not found[^\n]*DeepMind Control tasks[^\n]*unavailable"
  FAIL_REGULAR_EXPRESSION "CMake Error"
  LABELS "slow;packaging")
add_test(NAME simba_mujoco_option_names_missing_package
  COMMAND ${CMAKE_COMMAND} -S ${PROJECT_SOURCE_DIR}
          -B ${CMAKE_CURRENT_BINARY_DIR}/optional/mujoco_option_without_mujoco
          ${SIMBA_OPTIONAL_CONFIGURE_OPTIONS} -DCMAKE_DISABLE_FIND_PACKAGE_mujoco=ON
          -DSIMBA_WITH_MUJOCO=ON)
set_tests_properties(simba_mujoco_option_names_missing_package PROPERTIES
  PASS_REGULAR_EXPRESSION "SIMBA_WITH_MUJOCO=ON needs MuJoCo.*apt-get[ \n]+install[ \n]+libmujoco-dev"
  LABELS "slow;packaging")
