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

if(SIMBA_USE_ONEDNN)
  # dnnl was found in the top-level CMakeLists.txt, which stops if it is missing.
  target_compile_definitions(simba_project_options INTERFACE SIMBA_USE_ONEDNN)
  target_link_libraries(simba_project_options INTERFACE DNNL::dnnl)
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

# What the project's own programs link: the options above and, where it is built, the compiled
# mode's library (tests build in a fraction of the time; a few stay header-only so that both modes
# are tested, see tests/CMakeLists.txt). When simba is the top-level project, simba::compiled is
# compiled with the programs' flags (-march=native, -ffp-contract=off, EIGEN_USE_BLAS, sanitizers)
# so that its kernels are the ones being tested and one library serves both; it takes them as
# PRIVATE properties (the options target itself is not exported). Build with SIMBA_NATIVE=OFF for
# a library that runs on other machines.
add_library(simba_project_programs INTERFACE)
target_link_libraries(simba_project_programs INTERFACE simba_project_options)
if(TARGET simba_compiled)
  target_compile_options(simba_compiled PRIVATE
    $<TARGET_PROPERTY:simba_project_options,INTERFACE_COMPILE_OPTIONS>)
  target_compile_definitions(simba_compiled PRIVATE
    $<TARGET_PROPERTY:simba_project_options,INTERFACE_COMPILE_DEFINITIONS>)
  if(SIMBA_USE_BLAS)
    # Its products call BLAS (EIGEN_USE_BLAS), so whoever links it links BLAS.
    target_link_libraries(simba_compiled PUBLIC $<BUILD_INTERFACE:BLAS::BLAS>)
  endif()
  target_link_libraries(simba_project_programs INTERFACE simba_compiled)
endif()
