# A user's project that consumes an installed simba through find_package. It must not look for
# Eigen itself: the installed simbaConfig.cmake has to bring Eigen3::Eigen in.
cmake_minimum_required(VERSION 3.16)
project(simba_find_package_consumer LANGUAGES CXX)

find_package(simba 0.1 REQUIRED)

if(NOT TARGET Eigen3::Eigen)
  message(FATAL_ERROR "find_package(simba) did not provide Eigen3::Eigen")
endif()

# Make sure this is the package installed by the fixture, not a copy from elsewhere.
if(DEFINED SIMBA_EXPECTED_PREFIX)
  get_filename_component(expected "${SIMBA_EXPECTED_PREFIX}" REALPATH)
  get_filename_component(found "${simba_DIR}" REALPATH)
  string(FIND "${found}" "${expected}/" where)
  if(NOT where EQUAL 0)
    message(FATAL_ERROR "simba found in ${found}, expected under ${expected}")
  endif()
  get_target_property(includes simba::simba INTERFACE_INCLUDE_DIRECTORIES)
  foreach(dir ${includes})
    get_filename_component(dir "${dir}" REALPATH)
    string(FIND "${dir}" "${expected}/" where)
    if(NOT where EQUAL 0)
      message(FATAL_ERROR "simba::simba include directory ${dir} is outside ${expected}")
    endif()
  endforeach()
endif()

set(SIMBA_GOLDEN_CSV "" CACHE FILEPATH "tests/data/pendulum_golden_public.csv of the simba tree")
if(NOT EXISTS "${SIMBA_GOLDEN_CSV}")
  message(FATAL_ERROR "Set SIMBA_GOLDEN_CSV to tests/data/pendulum_golden_public.csv")
endif()
# As a user builds: no -ffp-contract=off, and -march=native where the compiler takes it, so that
# FMA contraction happens (the library's bit-exact contract needs -ffp-contract=off; the checks
# here hold without it, see check_pendulum.hpp).
include(CheckCXXCompilerFlag)
check_cxx_compiler_flag(-march=native SIMBA_CONSUMER_HAS_MARCH_NATIVE)

if(NOT TARGET simba::compiled)
  message(FATAL_ERROR "find_package(simba) did not provide simba::compiled")
endif()
# The same program twice: header-only (simba::simba) and in the compiled mode (simba::compiled).
foreach(mode simba compiled)
  set(program find_package_consumer_${mode})
  add_executable(${program} main.cpp)
  target_include_directories(${program} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
  target_link_libraries(${program} PRIVATE simba::${mode})
  target_compile_definitions(${program} PRIVATE SIMBA_GOLDEN_CSV="${SIMBA_GOLDEN_CSV}")
  if(SIMBA_CONSUMER_HAS_MARCH_NATIVE)
    target_compile_options(${program} PRIVATE -march=native)
  endif()
endforeach()
enable_testing()
add_test(NAME header_only COMMAND find_package_consumer_simba)
add_test(NAME compiled COMMAND find_package_consumer_compiled)
