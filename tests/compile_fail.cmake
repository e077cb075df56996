# Programs that must not compile (tests/compile_fail/*.cpp), each checked for the compiler error it
# must give: the line `// expect: <regex>` of the file (labels "slow;compile"). Only the front end
# runs (-fsyntax-only), a few seconds each.
get_target_property(simba_compile_fail_eigen Eigen3::Eigen INTERFACE_INCLUDE_DIRECTORIES)
file(GLOB simba_compile_fail_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/compile_fail/*.cpp)
foreach(source ${simba_compile_fail_sources})
  get_filename_component(name ${source} NAME_WE)
  file(STRINGS ${source} expect REGEX "^// expect: ")
  if(NOT expect)
    message(FATAL_ERROR "tests/compile_fail.cmake: ${source} has no `// expect:` line")
  endif()
  string(REGEX REPLACE "^// expect: " "" expect "${expect}")
  set(includes "")
  foreach(dir ${PROJECT_SOURCE_DIR}/include ${simba_compile_fail_eigen})
    list(APPEND includes "-I${dir}")
  endforeach()
  add_test(NAME simba_compile_fail_${name}
           COMMAND ${CMAKE_CXX_COMPILER} -std=c++17 -fsyntax-only ${includes} ${source})
  # The expected message must appear, and the compiler must fail (a program that compiles prints
  # nothing and exits 0, which the expression below does not match).
  set_tests_properties(simba_compile_fail_${name} PROPERTIES
    PASS_REGULAR_EXPRESSION "${expect}" LABELS "slow;compile")
endforeach()
