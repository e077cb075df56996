# Each public header compiles on its own: one generated translation unit per header under
# include/simba/ (found again whenever a header is added), all linked into one program, so a header
# that lacks an include, or defines a non-inline function, fails. The program links
# simba_project_options, so the headers are held to -Werror as well.
# About 65 files of 3-9 s of CPU each: outside the default build, built by the test
# simba_headers_build (labels "slow" and "headers", so the README's test command skips it; CI runs
# `ctest -L headers` in its own phase). Run it with `ctest --test-dir build -L headers`.
# A property of the headers alone: the sanitizer and BLAS builds (CI phases 2 and 3) skip it.
if(SIMBA_SANITIZE OR SIMBA_USE_BLAS OR SIMBA_TEST_PROGRAMS)
  return()
endif()

file(GLOB_RECURSE SIMBA_PUBLIC_HEADERS CONFIGURE_DEPENDS RELATIVE ${PROJECT_SOURCE_DIR}/include
     ${PROJECT_SOURCE_DIR}/include/simba/*.hpp)
list(SORT SIMBA_PUBLIC_HEADERS)
# The DMC headers (simba/dmc/) include MuJoCo: compiled alone only where it is found, linking
# simba::dmc.
if(NOT TARGET simba_dmc)
  list(FILTER SIMBA_PUBLIC_HEADERS EXCLUDE REGEX "^simba/dmc/")
endif()

set(simba_header_sources)
set(SIMBA_HEADER_ARRAY)
foreach(SIMBA_HEADER ${SIMBA_PUBLIC_HEADERS})
  string(MAKE_C_IDENTIFIER "${SIMBA_HEADER}" id)
  # configure_file rewrites only on change, so a reconfigure recompiles nothing.
  configure_file(${CMAKE_CURRENT_SOURCE_DIR}/support/header_compile.cpp.in
                 ${CMAKE_CURRENT_BINARY_DIR}/header_compile/${id}.cpp @ONLY)
  list(APPEND simba_header_sources ${CMAKE_CURRENT_BINARY_DIR}/header_compile/${id}.cpp)
  string(APPEND SIMBA_HEADER_ARRAY "\n      \"${SIMBA_HEADER}\",")
endforeach()
configure_file(${CMAKE_CURRENT_SOURCE_DIR}/support/header_compile_main.cpp.in
               ${CMAKE_CURRENT_BINARY_DIR}/header_compile/main.cpp @ONLY)

add_executable(simba_header_compile EXCLUDE_FROM_ALL
                                    ${CMAKE_CURRENT_BINARY_DIR}/header_compile/main.cpp
                                    ${simba_header_sources})
target_link_libraries(simba_header_compile PRIVATE simba_project_options)
if(TARGET simba_dmc)
  target_link_libraries(simba_header_compile PRIVATE simba::dmc)
endif()
# Whether a header compiles alone does not depend on optimisation, and these files only include:
# -O0 (after the configuration's flags, so it wins) compiles them in a fraction of the time.
target_compile_options(simba_header_compile PRIVATE -O0)
add_test(NAME simba_headers_build
  COMMAND ${CMAKE_COMMAND} --build ${PROJECT_BINARY_DIR} --target simba_header_compile
          --config $<CONFIG> --parallel 2)
set_tests_properties(simba_headers_build PROPERTIES
  FIXTURES_SETUP simba_headers_built LABELS "slow;headers" TIMEOUT 1200)
add_test(NAME simba_headers_compile_alone COMMAND simba_header_compile)
set_tests_properties(simba_headers_compile_alone PROPERTIES
  FIXTURES_REQUIRED simba_headers_built LABELS "slow;headers")

add_test(NAME simba_umbrella_includes_all_headers
  COMMAND ${CMAKE_COMMAND} -DINCLUDE_DIR=${PROJECT_SOURCE_DIR}/include
          -P ${CMAKE_CURRENT_SOURCE_DIR}/support/check_umbrella.cmake)
set_tests_properties(simba_umbrella_includes_all_headers PROPERTIES LABELS unit)

# The layering (cmake/check_include_graph.cmake): no folder includes one above it, and the
# training loop pulls in no toy task.
add_test(NAME simba_include_graph_has_no_upward_edge
  COMMAND ${CMAKE_COMMAND} -DINCLUDE_DIR=${PROJECT_SOURCE_DIR}/include -DPRINT_GRAPH=ON
          -P ${PROJECT_SOURCE_DIR}/cmake/check_include_graph.cmake)
set_tests_properties(simba_include_graph_has_no_upward_edge PROPERTIES LABELS unit)
