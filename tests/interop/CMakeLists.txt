# Round trips with PyTorch through safetensors (label "interop"; also "slow", so the README's test
# command skips them; CI runs them in its interop phase, which installs python3-torch). The PyTorch
# side, torch_interop.py, runs under SIMBA_INTEROP_PYTHON (Debian's /usr/bin/python3, where
# python3-torch installs; $SIMBA_INTEROP_PYTHON overrides it at run time); without torch the test is
# skipped, saying which package to install. The program is outside the default build (the README's
# build need not compile it) and built by the test interop_tests_build:
#   ctest --test-dir build -L interop --output-on-failure
if(SIMBA_TEST_PROGRAMS AND NOT "torch_roundtrip_test" IN_LIST SIMBA_TEST_PROGRAMS
   AND NOT "interop_tests" IN_LIST SIMBA_TEST_PROGRAMS)
  return()
endif()
set(SIMBA_INTEROP_PYTHON "/usr/bin/python3" CACHE FILEPATH
    "Python interpreter with python3-torch for the interop tests")
add_executable(interop_tests EXCLUDE_FROM_ALL torch_roundtrip_test.cpp)
target_include_directories(interop_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(interop_tests PRIVATE simba_project_programs GTest::gtest GTest::gtest_main)
target_compile_definitions(interop_tests PRIVATE
  SIMBA_INTEROP_PYTHON="${SIMBA_INTEROP_PYTHON}"
  SIMBA_INTEROP_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/torch_interop.py")
simba_test_optimization(interop_tests)
add_test(NAME interop_tests_build
  COMMAND ${CMAKE_COMMAND} --build ${PROJECT_BINARY_DIR} --target interop_tests
          --config $<CONFIG> --parallel 2)
set_tests_properties(interop_tests_build PROPERTIES
  FIXTURES_SETUP simba_interop_built LABELS "interop;slow" TIMEOUT 600)
add_test(NAME interop_torch_roundtrip COMMAND interop_tests)
set_tests_properties(interop_torch_roundtrip PROPERTIES
  FIXTURES_REQUIRED simba_interop_built LABELS "interop;slow" TIMEOUT 600
  SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]")
