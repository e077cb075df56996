# Interop tests (label "interop"; also "slow", so the README's test command skips them; CI runs them
# in its interop phase, which installs their tools and fails on a skip):
#   - round trips with PyTorch through safetensors (torch_roundtrip_test.cpp, torch_interop.py under
#     SIMBA_INTEROP_PYTHON, Debian's /usr/bin/python3 where python3-torch installs);
#   - ONNX export (onnx_export_test.cpp): Debian's python3-onnx checks the models, ONNX Runtime
#     (npm's onnxruntime-node under SIMBA_INTEROP_NODE_MODULES, run by SIMBA_INTEROP_NODE through
#     onnx_run.js) runs them.
# $SIMBA_INTEROP_PYTHON, $SIMBA_INTEROP_NODE and $SIMBA_INTEROP_NODE_MODULES override the paths at
# run time. Without a tool a test is skipped, saying what to install. The program is outside the
# default build (the README's build need not compile it) and built by the test interop_tests_build:
#   ctest --test-dir build -L interop --output-on-failure
if(SIMBA_TEST_PROGRAMS AND NOT "torch_roundtrip_test" IN_LIST SIMBA_TEST_PROGRAMS
   AND NOT "onnx_export_test" IN_LIST SIMBA_TEST_PROGRAMS
   AND NOT "interop_tests" IN_LIST SIMBA_TEST_PROGRAMS)
  return()
endif()
set(SIMBA_INTEROP_PYTHON "/usr/bin/python3" CACHE FILEPATH
    "Python interpreter with python3-torch and python3-onnx for the interop tests")
set(SIMBA_INTEROP_NODE "/usr/bin/node" CACHE FILEPATH "Node.js for the ONNX Runtime interop test")
# Where CI's interop phase installs onnxruntime-node (npm install --prefix build/interop_npm): in
# the build tree, never in the source tree.
set(SIMBA_INTEROP_NODE_MODULES "${PROJECT_BINARY_DIR}/interop_npm/node_modules" CACHE PATH
    "node_modules directory holding onnxruntime-node")
add_executable(interop_tests EXCLUDE_FROM_ALL torch_roundtrip_test.cpp onnx_export_test.cpp)
target_include_directories(interop_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(interop_tests PRIVATE simba_project_programs GTest::gtest GTest::gtest_main)
target_compile_definitions(interop_tests PRIVATE
  SIMBA_INTEROP_PYTHON="${SIMBA_INTEROP_PYTHON}"
  SIMBA_INTEROP_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/torch_interop.py"
  SIMBA_INTEROP_NODE="${SIMBA_INTEROP_NODE}"
  SIMBA_INTEROP_NODE_MODULES="${SIMBA_INTEROP_NODE_MODULES}"
  SIMBA_INTEROP_ONNX_RUN="${CMAKE_CURRENT_SOURCE_DIR}/onnx_run.js")
simba_test_optimization(interop_tests)
add_test(NAME interop_tests_build
  COMMAND ${CMAKE_COMMAND} --build ${PROJECT_BINARY_DIR} --target interop_tests
          --config $<CONFIG> --parallel 2)
set_tests_properties(interop_tests_build PROPERTIES
  FIXTURES_SETUP simba_interop_built LABELS "interop;slow" TIMEOUT 900)
add_test(NAME interop_torch_roundtrip COMMAND interop_tests --gtest_filter=TorchRoundTrip.*)
add_test(NAME interop_onnx_export COMMAND interop_tests --gtest_filter=OnnxExport.*)
set_tests_properties(interop_torch_roundtrip interop_onnx_export PROPERTIES
  FIXTURES_REQUIRED simba_interop_built LABELS "interop;slow" TIMEOUT 600
  SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]")

# The two examples (examples/torch_policy_in_cpp.cpp with torch_policy.py, examples/onnx_serving.cpp
# with onnx_serve.js), run end to end by examples_test.sh; each compares its outputs with the other
# side's and fails beyond 1e-5. Built by their own fixture (the examples are outside the default
# build).
if(TARGET torch_policy_in_cpp AND TARGET onnx_serving)
  add_test(NAME interop_examples_build
    COMMAND ${CMAKE_COMMAND} --build ${PROJECT_BINARY_DIR} --target torch_policy_in_cpp onnx_serving
            --config $<CONFIG> --parallel 2)
  set_tests_properties(interop_examples_build PROPERTIES
    FIXTURES_SETUP simba_interop_examples_built LABELS "interop;slow" TIMEOUT 900)
  add_test(NAME interop_examples
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/examples_test.sh ${PROJECT_SOURCE_DIR}
            $<TARGET_FILE:torch_policy_in_cpp> $<TARGET_FILE:onnx_serving>
            ${SIMBA_INTEROP_PYTHON} ${SIMBA_INTEROP_NODE} ${SIMBA_INTEROP_NODE_MODULES})
  set_tests_properties(interop_examples PROPERTIES
    FIXTURES_REQUIRED simba_interop_examples_built LABELS "interop;slow" TIMEOUT 600
    SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]")
endif()
