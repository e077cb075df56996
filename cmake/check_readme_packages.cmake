# Checks that the README's quick start installs every Debian package the build needs, so that its
# two commands work on a bare Debian 12 machine (CI's machine has everything installed, so a
# missing package would otherwise go unnoticed there).
#
#   cmake -DSOURCE_DIR=<checkout> [-DREADME=<file>] -P cmake/check_readme_packages.cmake
#       fails (exit status 1) naming each package that a REQUIRED find_package() or a test needs
#       and that an `apt-get install` line of the README's quick start does not install.
#   cmake -DSOURCE_DIR=<checkout> -DLIST_OPTIONAL=ON -P cmake/check_readme_packages.cmake
#       prints `-DCMAKE_DISABLE_FIND_PACKAGE_<Name>=ON` for every optional find_package(), one per
#       line: CI configures with all of them to prove each optional package is optional in fact.
#
# What counts as needed: the compiler, make and CMake; the Debian package of every find_package()
# called with REQUIRED in a CMakeLists.txt or .cmake file of the checkout; libgmock-dev where a test
# includes GoogleMock. A package name that is not in the table below is an error, so a new
# dependency cannot slip through unmapped.
cmake_minimum_required(VERSION 3.16)

if(NOT SOURCE_DIR)
  message(FATAL_ERROR "check_readme_packages: pass -DSOURCE_DIR=<checkout>")
endif()
if(NOT README)
  set(README "${SOURCE_DIR}/README.md")
endif()

# find_package() name -> the Debian 12 package that provides it ("-" for the toolchain's own).
set(simba_debian_package_Eigen3 libeigen3-dev)
set(simba_debian_package_GTest libgtest-dev)
set(simba_debian_package_benchmark libbenchmark-dev)
set(simba_debian_package_CLI11 libcli11-dev)
set(simba_debian_package_nlohmann_json nlohmann-json3-dev)
set(simba_debian_package_OpenBLAS libopenblas-dev)
set(simba_debian_package_BLAS libopenblas-dev)
set(simba_debian_package_dnnl libdnnl-dev)
set(simba_debian_package_mujoco libmujoco-dev)
set(simba_debian_package_Python3 python3)
set(simba_debian_package_OpenMP -)
set(simba_debian_package_Threads -)
set(simba_debian_package_simba -)  # the consumer tests' find_package(simba): this project

# Every CMake file of the checkout, build trees excluded.
file(GLOB_RECURSE cmake_files RELATIVE "${SOURCE_DIR}"
     "${SOURCE_DIR}/CMakeLists.txt" "${SOURCE_DIR}/*/CMakeLists.txt" "${SOURCE_DIR}/*.cmake")
set(required_names "")
set(optional_names "")
foreach(relative ${cmake_files})
  if(relative MATCHES "^(build[^/]*|_[^/]*|\\.git)/" OR relative STREQUAL "cmake/check_readme_packages.cmake")
    continue()
  endif()
  file(READ "${SOURCE_DIR}/${relative}" text)
  # Comments out, so that prose mentioning find_package() does not count.
  string(REGEX REPLACE "#[^\n]*" "" text "${text}")
  string(REGEX MATCHALL "find_package\\([^)]*\\)" calls "${text}")
  foreach(call ${calls})
    string(REGEX REPLACE "^find_package\\([ \t\r\n]*([A-Za-z0-9_]+).*$" "\\1" name "${call}")
    if(call MATCHES "[ \t\r\n]REQUIRED([ \t\r\n)]|$)")
      list(APPEND required_names ${name})
      list(APPEND required_sites_${name} ${relative})
    else()
      list(APPEND optional_names ${name})
    endif()
  endforeach()
endforeach()
list(REMOVE_DUPLICATES required_names)
list(REMOVE_DUPLICATES optional_names)

if(LIST_OPTIONAL)
  foreach(name ${optional_names})
    if(NOT name IN_LIST required_names)
      message("-DCMAKE_DISABLE_FIND_PACKAGE_${name}=ON")
    endif()
  endforeach()
  return()
endif()

# The packages needed.
set(needed cmake g++ make)
set(problems "")
foreach(name ${required_names})
  if(NOT DEFINED simba_debian_package_${name})
    list(JOIN required_sites_${name} ", " sites)
    list(APPEND problems "find_package(${name} REQUIRED) in ${sites} has no Debian package in "
                         "cmake/check_readme_packages.cmake's table: add it there\n")
  elseif(NOT simba_debian_package_${name} STREQUAL "-")
    list(APPEND needed ${simba_debian_package_${name}})
  endif()
endforeach()
file(GLOB_RECURSE test_sources "${SOURCE_DIR}/tests/*.cpp" "${SOURCE_DIR}/tests/*.hpp")
foreach(source ${test_sources})
  file(STRINGS "${source}" gmock_includes REGEX "#include[ \t]*[<\"]gmock/")
  if(gmock_includes)
    list(APPEND needed libgmock-dev)
    break()
  endif()
endforeach()
list(REMOVE_DUPLICATES needed)

# The packages the README installs: every word after `apt-get install` on the lines of its
# quick start (from the top to the second heading), options dropped.
if(NOT EXISTS "${README}")
  message(FATAL_ERROR "check_readme_packages: no README at ${README}")
endif()
file(READ "${README}" readme)
string(FIND "${readme}" "\n## " first_heading)
if(first_heading GREATER -1)
  math(EXPR after_first "${first_heading} + 4")
  string(SUBSTRING "${readme}" ${after_first} -1 rest)
  string(FIND "${rest}" "\n## " second_heading)
  if(second_heading GREATER -1)
    math(EXPR quick_start_length "${after_first} + ${second_heading}")
    string(SUBSTRING "${readme}" 0 ${quick_start_length} readme)
  endif()
endif()
string(REGEX MATCHALL "apt-get install[^\n&|;]*" installs "${readme}")
set(installed "")
foreach(install ${installs})
  string(REGEX REPLACE "^apt-get install" "" words "${install}")
  string(REGEX REPLACE "[ \t]+" ";" words "${words}")
  foreach(word ${words})
    if(word AND NOT word MATCHES "^-")
      list(APPEND installed ${word})
    endif()
  endforeach()
endforeach()
if(NOT installed)
  list(APPEND problems "the quick start of ${README} has no `apt-get install` line\n")
endif()

foreach(package ${needed})
  if(NOT package IN_LIST installed)
    list(APPEND problems "package ${package} is needed but the quick start of ${README} does not "
                         "install it\n")
  endif()
endforeach()

if(problems)
  string(REPLACE ";" "" problems "${problems}")
  message(FATAL_ERROR "check_readme_packages: FAILED\n${problems}")
endif()
list(JOIN needed " " needed_text)
message("check_readme_packages: the quick start installs every needed package: ${needed_text}")
