# Settings for the project's own programs (tests, examples, benchmarks).
# Nothing here is attached to the simba::simba target, so users never
# inherit our warnings or flags.
add_library(simba_project_options INTERFACE)
target_compile_options(simba_project_options INTERFACE
  -Wall -Wextra -Wpedantic -Werror
  # The golden environment data is reproduced bit for bit only without
  # FMA contraction (see ../shared/golden/README.md).
  -ffp-contract=off)
target_link_libraries(simba_project_options INTERFACE simba::simba)
# GCC 12.1-12.2 report -W(maybe-)uninitialized inside their own AVX-512 intrinsics (the deliberate
# `__m512 __Y = __Y;` of _mm512_undefined_*, GCC bug 105593) wherever Eigen's kernels are inlined
# with -march=native on an AVX-512 CPU. The site is in the compiler's header, out of reach of a
# pragma, so these two warnings are off for GCC 12 (later GCCs keep them).
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  target_compile_options(simba_project_options INTERFACE -Wno-uninitialized -Wno-maybe-uninitialized)
endif()

# Optional: Eigen's threads (--threads, Eigen::setNbThreads). Without it every program runs on one
# thread.
find_package(OpenMP)
if(OpenMP_CXX_FOUND)
  target_link_libraries(simba_project_options INTERFACE OpenMP::OpenMP_CXX)
else()
  message(STATUS "simba: OpenMP not found: the project's programs run Eigen on one thread only")
endif()

if(SIMBA_USE_BLAS)
  set(BLA_VENDOR OpenBLAS)
  # Not REQUIRED: the option is opt-in, and the message says what to install.
  find_package(BLAS)
  if(NOT BLAS_FOUND)
    message(FATAL_ERROR "simba: SIMBA_USE_BLAS=ON needs OpenBLAS (apt-get install libopenblas-dev)")
  endif()
  target_compile_definitions(simba_project_options INTERFACE EIGEN_USE_BLAS)
  target_link_libraries(simba_project_options INTERFACE BLAS::BLAS)
endif()

# OFF exercises the portable file I/O (std::ofstream + std::rename, std::ifstream) that builds where
# POSIX is absent; users select it by defining SIMBA_NO_POSIX themselves.
if(NOT SIMBA_POSIX)
  target_compile_definitions(simba_project_options INTERFACE SIMBA_NO_POSIX)
endif()

if(SIMBA_SANITIZE)
  target_compile_options(simba_project_options INTERFACE
    -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all
    # Instrumented Eigen code compiles slowly: a test at RelWithDebInfo's -O2 -g takes about 4x
    # its Release compile, at -O1 -g1 about 2.5x, with the same checks and file:line stack traces.
    # These come after the configuration's flags, so they win; Debug keeps its -O0 -g.
    "$<$<CONFIG:RelWithDebInfo,Release,MinSizeRel>:-O1;-g1>")
  target_link_options(simba_project_options INTERFACE -fsanitize=address,undefined)
endif()

# -march=native turns on AVX2/AVX-512 for Eigen's kernels: a large part of the
# speed on the CPUs we measure. Turn it off for binaries that must run elsewhere.
option(SIMBA_NATIVE "Compile the project's own programs with -march=native" ON)
if(SIMBA_NATIVE)
  target_compile_options(simba_project_options INTERFACE -march=native)
endif()

# What the project's own programs link: the options above and, where the compiled mode is built,
# a compiled-mode library of their own (tests build in a fraction of the time; a few stay
# header-only so that both modes are tested, see tests/CMakeLists.txt). It is compiled with the
# programs' flags (-march=native, EIGEN_USE_BLAS, sanitizers) so that its kernels are the ones
# being tested; the installed simba::compiled is built with the user's flags only.
add_library(simba_project_programs INTERFACE)
target_link_libraries(simba_project_programs INTERFACE simba_project_options)
if(SIMBA_BUILD_COMPILED)
  add_library(simba_project_compiled STATIC ${PROJECT_SOURCE_DIR}/src/compiled.cpp)
  target_link_libraries(simba_project_compiled PRIVATE simba_project_options PUBLIC simba)
  target_compile_definitions(simba_project_compiled PUBLIC SIMBA_COMPILED_LIBRARY)
  target_link_libraries(simba_project_programs INTERFACE simba_project_compiled)
endif()
