# The README's quick start must install every package the build and the tests need
# (cmake/check_readme_packages.cmake), and the check must catch a README that misses one: the second
# test runs it on a copy of the README without libeigen3-dev and passes only if that is reported.
set(SIMBA_README_CHECK ${PROJECT_SOURCE_DIR}/cmake/check_readme_packages.cmake)
add_test(NAME simba_readme_installs_needed_packages
         COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -P ${SIMBA_README_CHECK})

file(READ ${PROJECT_SOURCE_DIR}/README.md simba_readme_text)
string(REPLACE " libeigen3-dev" "" simba_readme_without_eigen "${simba_readme_text}")
if(simba_readme_without_eigen STREQUAL simba_readme_text)
  message(FATAL_ERROR "tests/readme_packages.cmake: README.md does not name libeigen3-dev")
endif()
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/README_without_eigen.md "${simba_readme_without_eigen}")
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/README.md)
add_test(NAME simba_readme_check_detects_missing_package
         COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
                 -DREADME=${CMAKE_CURRENT_BINARY_DIR}/README_without_eigen.md -P ${SIMBA_README_CHECK})
set_tests_properties(simba_readme_check_detects_missing_package PROPERTIES
  PASS_REGULAR_EXPRESSION "package libeigen3-dev is needed but the quick start")
set_tests_properties(simba_readme_installs_needed_packages simba_readme_check_detects_missing_package
  PROPERTIES LABELS "unit")
