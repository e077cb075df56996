# Packaging tests (labels "slow;packaging"): two small user projects, configured, built and run by
# ctest. Slow checks (50 s of CPU, a chain of install and consumer build): `ctest -L packaging`.
#  - simba_packaging_install installs this build tree into <build>/install (fixture setup);
#  - simba_packaging_find_package consumes that prefix with find_package(simba 0.1);
#  - simba_packaging_add_subdirectory vendors the source tree with add_subdirectory.
set(SIMBA_PACKAGING_PREFIX ${PROJECT_BINARY_DIR}/install)
set(SIMBA_CONSUMERS_DIR ${CMAKE_CURRENT_SOURCE_DIR}/consumers)
set(SIMBA_CONSUMER_OPTIONS
  -DCMAKE_BUILD_TYPE=Release
  -DCMAKE_CXX_COMPILER=${CMAKE_CXX_COMPILER}
  # Only the prefix given may satisfy find_package(simba).
  -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF)

add_test(NAME simba_packaging_install
  COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${PROJECT_BINARY_DIR} -DPREFIX=${SIMBA_PACKAGING_PREFIX}
          -P ${SIMBA_CONSUMERS_DIR}/install_fresh.cmake)
# The longest tests of the suite (a consumer build each): a high COST makes `ctest -j` start them
# first, beside the unit tests.
set(SIMBA_PACKAGING_TEST_PROPERTIES COST 1000)
set_tests_properties(simba_packaging_install PROPERTIES
  FIXTURES_SETUP simba_installed
  LABELS "slow;packaging" ${SIMBA_PACKAGING_TEST_PROPERTIES})

add_test(NAME simba_packaging_find_package
  COMMAND ${CMAKE_CTEST_COMMAND} --build-and-test
          ${SIMBA_CONSUMERS_DIR}/find_package
          ${CMAKE_CURRENT_BINARY_DIR}/consumers/find_package
          --build-generator ${CMAKE_GENERATOR}
          --build-makeprogram ${CMAKE_MAKE_PROGRAM}
          --build-options ${SIMBA_CONSUMER_OPTIONS}
                          -DCMAKE_PREFIX_PATH=${SIMBA_PACKAGING_PREFIX}
                          -DSIMBA_EXPECTED_PREFIX=${SIMBA_PACKAGING_PREFIX}
                          -DSIMBA_GOLDEN_CSV=${CMAKE_CURRENT_SOURCE_DIR}/data/pendulum_golden_public.csv
          --test-command ${CMAKE_CTEST_COMMAND} --output-on-failure)
set_tests_properties(simba_packaging_find_package PROPERTIES
  FIXTURES_REQUIRED simba_installed
  LABELS "slow;packaging" ${SIMBA_PACKAGING_TEST_PROPERTIES})

add_test(NAME simba_packaging_add_subdirectory
  COMMAND ${CMAKE_CTEST_COMMAND} --build-and-test
          ${SIMBA_CONSUMERS_DIR}/add_subdirectory
          ${CMAKE_CURRENT_BINARY_DIR}/consumers/add_subdirectory
          --build-generator ${CMAKE_GENERATOR}
          --build-makeprogram ${CMAKE_MAKE_PROGRAM}
          --build-options ${SIMBA_CONSUMER_OPTIONS}
                          -DSIMBA_SOURCE_DIR=${PROJECT_SOURCE_DIR}
          --test-command add_subdirectory_consumer)
set_tests_properties(simba_packaging_add_subdirectory PROPERTIES
  LABELS "slow;packaging" ${SIMBA_PACKAGING_TEST_PROPERTIES})

# The DMC tasks from an install (where MuJoCo is found): simba::dmc and its models under the prefix.
if(TARGET simba_dmc)
  add_test(NAME simba_packaging_dmc
    COMMAND ${CMAKE_CTEST_COMMAND} --build-and-test
            ${SIMBA_CONSUMERS_DIR}/dmc
            ${CMAKE_CURRENT_BINARY_DIR}/consumers/dmc
            --build-generator ${CMAKE_GENERATOR}
            --build-makeprogram ${CMAKE_MAKE_PROGRAM}
            --build-options ${SIMBA_CONSUMER_OPTIONS}
                            -DCMAKE_PREFIX_PATH=${SIMBA_PACKAGING_PREFIX}
                            -DSIMBA_EXPECTED_PREFIX=${SIMBA_PACKAGING_PREFIX}
            --test-command ${CMAKE_CTEST_COMMAND} --output-on-failure)
  set_tests_properties(simba_packaging_dmc PROPERTIES
    FIXTURES_REQUIRED simba_installed
    LABELS "slow;packaging" ${SIMBA_PACKAGING_TEST_PROPERTIES})
endif()
