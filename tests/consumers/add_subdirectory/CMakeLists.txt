# A user's project that vendors simba with add_subdirectory. Checks that simba then adds none of
# its own tests, examples or benchmarks, and exports no compile options (our -Werror stays ours).
cmake_minimum_required(VERSION 3.16)
project(simba_add_subdirectory_consumer LANGUAGES CXX)

set(SIMBA_SOURCE_DIR "" CACHE PATH "The simba source tree")
if(NOT EXISTS "${SIMBA_SOURCE_DIR}/CMakeLists.txt")
  message(FATAL_ERROR "Set SIMBA_SOURCE_DIR to the simba source tree")
endif()

add_subdirectory(${SIMBA_SOURCE_DIR} simba)

foreach(option SIMBA_BUILD_TESTS SIMBA_BUILD_EXAMPLES SIMBA_BUILD_BENCHMARKS)
  if(${option})
    message(FATAL_ERROR "${option} defaults to ON in a subproject")
  endif()
endforeach()
get_property(subdirs DIRECTORY ${SIMBA_SOURCE_DIR} PROPERTY SUBDIRECTORIES)
if(subdirs)
  message(FATAL_ERROR "simba added subdirectories in a subproject: ${subdirs}")
endif()
get_property(targets DIRECTORY ${SIMBA_SOURCE_DIR} PROPERTY BUILDSYSTEM_TARGETS)
# simba_dmc (simba::dmc, the DeepMind Control tasks) is a library target too, defined where MuJoCo
# is found.
list(REMOVE_ITEM targets simba_dmc)
if(NOT targets STREQUAL "simba")
  message(FATAL_ERROR "simba defined targets other than 'simba' in a subproject: ${targets}")
endif()
foreach(property INTERFACE_COMPILE_OPTIONS INTERFACE_LINK_OPTIONS)
  get_target_property(value simba ${property})
  if(value)
    message(FATAL_ERROR "simba::simba exports ${property}: ${value}")
  endif()
endforeach()

add_executable(add_subdirectory_consumer main.cpp unused_variable.cpp)
# The consumer's own warnings, without -Werror: unused_variable.cpp warns and must still compile.
target_compile_options(add_subdirectory_consumer PRIVATE -Wall)
target_include_directories(add_subdirectory_consumer PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(add_subdirectory_consumer PRIVATE simba::simba)
