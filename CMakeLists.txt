cmake_minimum_required(VERSION 3.16)
project(simba VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "Header-only C++17 SimBa networks and SAC for reinforcement learning")

# Options default ON only when simba is the top-level project, so a parent
# project that uses add_subdirectory() builds none of our tests or examples.
set(SIMBA_IS_TOP_LEVEL OFF)
if(CMAKE_SOURCE_DIR STREQUAL PROJECT_SOURCE_DIR)
  set(SIMBA_IS_TOP_LEVEL ON)
endif()
option(SIMBA_BUILD_TESTS "Build the simba unit tests" ${SIMBA_IS_TOP_LEVEL})
option(SIMBA_BUILD_EXAMPLES "Build the simba examples" ${SIMBA_IS_TOP_LEVEL})
option(SIMBA_BUILD_BENCHMARKS "Build the simba benchmarks" ${SIMBA_IS_TOP_LEVEL})
option(SIMBA_USE_BLAS "Build the project's own programs with EIGEN_USE_BLAS against OpenBLAS" OFF)
option(SIMBA_USE_ONEDNN
  "Send float products to oneDNN's dnnl_sgemm (SIMBA_USE_ONEDNN) in the project's programs and simba::compiled"
  OFF)
option(SIMBA_BUILD_COMPILED
  "Build simba::compiled, the optional compiled mode (float and double kernels built once)"
  ${SIMBA_IS_TOP_LEVEL})
option(SIMBA_SANITIZE "Build the project's own programs with -fsanitize=address,undefined" OFF)
option(SIMBA_BUILD_FUZZERS "Build the libFuzzer checkpoint fuzzer (needs clang; see tests/fuzz/run.sh)" OFF)
option(SIMBA_POSIX "Build the project's own programs with simba's POSIX file I/O (OFF: define SIMBA_NO_POSIX, the portable fallback)" ON)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
# Before the target: its install interface names CMAKE_INSTALL_INCLUDEDIR.
include(GNUInstallDirs)

add_library(simba INTERFACE)
add_library(simba::simba ALIAS simba)
target_include_directories(simba INTERFACE
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(simba INTERFACE cxx_std_17)
target_link_libraries(simba INTERFACE Eigen3::Eigen)

# The compiled mode, as spdlog and fmt offer it: headers stay the same, and a program that links
# simba::compiled gets SIMBA_COMPILED_LIBRARY, under which the heavy kernels are declared
# `extern template` and taken from this library instead of being compiled in every file.
if(SIMBA_BUILD_COMPILED)
  add_library(simba_compiled STATIC src/compiled_float.cpp src/compiled_double.cpp
                                    src/compiled_svd.cpp)
  add_library(simba::compiled ALIAS simba_compiled)
  # The SVD at -O2 in optimised builds: 53 s of compile CPU against 62 s at -O3, and no slower
  # (0.045 s against 0.106 s for a 512 x 256 matrix; measured on the 2-core Intel Xeon).
  set_source_files_properties(src/compiled_svd.cpp PROPERTIES
    COMPILE_OPTIONS "$<$<CONFIG:Release,RelWithDebInfo,MinSizeRel>:-O2>")
  set_target_properties(simba_compiled PROPERTIES EXPORT_NAME compiled POSITION_INDEPENDENT_CODE ON)
  target_link_libraries(simba_compiled PUBLIC simba)
  target_compile_definitions(simba_compiled PUBLIC SIMBA_COMPILED_LIBRARY)
  # Eigen's GEMM threads (Eigen::setNbThreads) exist inside the library only if it is built with
  # OpenMP; then its users link OpenMP too (the package config finds it).
  find_package(OpenMP)
  if(OpenMP_CXX_FOUND)
    target_link_libraries(simba_compiled PUBLIC OpenMP::OpenMP_CXX)
    set(SIMBA_COMPILED_WITH_OPENMP ON)
  else()
    set(SIMBA_COMPILED_WITH_OPENMP OFF)
  endif()
endif()

# The oneDNN backend (simba/core/gemm_onednn.hpp). Header-only users opt in themselves: define
# SIMBA_USE_ONEDNN and link DNNL::dnnl. Here it is found once for the project's programs
# (cmake/SimbaProjectOptions.cmake) and simba::compiled, whose products then call oneDNN: the
# library carries the definition and the link to its users, and the installed package config
# finds dnnl again (simbaConfig.cmake.in).
set(SIMBA_COMPILED_WITH_ONEDNN OFF)
if(SIMBA_USE_ONEDNN)
  # Not REQUIRED: the option is opt-in, and the message says what to install.
  include(cmake/SimbaFindDnnl.cmake)
  simba_find_dnnl(simba_dnnl_found simba_dnnl_why)
  if(NOT simba_dnnl_found)
    message(FATAL_ERROR "simba: SIMBA_USE_ONEDNN=ON needs oneDNN: ${simba_dnnl_why}")
  endif()
  if(TARGET simba_compiled)
    target_compile_definitions(simba_compiled PUBLIC SIMBA_USE_ONEDNN)
    target_link_libraries(simba_compiled PUBLIC DNNL::dnnl)
    set(SIMBA_COMPILED_WITH_ONEDNN ON)
  endif()
endif()

# The DeepMind Control tasks on MuJoCo, optional (simba::dmc; cmake/SimbaMujoco.cmake).
include(cmake/SimbaMujoco.cmake)

include(cmake/SimbaInstall.cmake)

# Also when a parent project turns one of these on explicitly: our programs need the options target.
if(SIMBA_BUILD_TESTS OR SIMBA_BUILD_EXAMPLES OR SIMBA_BUILD_BENCHMARKS OR SIMBA_BUILD_FUZZERS)
  include(cmake/SimbaProjectOptions.cmake)
endif()
if(SIMBA_BUILD_FUZZERS)
  add_subdirectory(tests/fuzz)
endif()

if(SIMBA_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()
if(SIMBA_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
if(SIMBA_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
