find_package(benchmark REQUIRED)
# Every benchmarks/bench_<name>.cpp is one Google Benchmark program (see benchmarks/README.md).
# They are not part of the default build (`cmake --build build` and the README's test command do
# not compile them, which keeps that command within its time budget): build them with
# `cmake --build build --target benchmarks` (CI does, in its optional-packages-hidden phase).
add_custom_target(benchmarks)
file(GLOB SIMBA_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(source ${SIMBA_BENCH_SOURCES})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} EXCLUDE_FROM_ALL ${source})
  target_link_libraries(${name} PRIVATE simba_project_programs benchmark::benchmark)
  add_dependencies(benchmarks ${name})
endforeach()

# These time OpenBLAS's cblas_sgemm next to Eigen's products (gemm_sets.hpp), so they link OpenBLAS
# directly whatever SIMBA_USE_BLAS says. OpenBLAS is optional: without it they time Eigen only.
set(SIMBA_BENCH_WITH_OPENBLAS bench_gemm bench_scaling)
find_package(OpenBLAS CONFIG QUIET)
if(OpenBLAS_FOUND)
  foreach(name ${SIMBA_BENCH_WITH_OPENBLAS})
    if(TARGET ${name})
      target_include_directories(${name} PRIVATE ${OpenBLAS_INCLUDE_DIRS})
      target_link_libraries(${name} PRIVATE ${OpenBLAS_LIBRARIES})
      target_compile_definitions(${name} PRIVATE SIMBA_BENCH_OPENBLAS)
    endif()
  endforeach()
else()
  message(STATUS "simba: OpenBLAS not found: bench_gemm's and bench_scaling's OpenBLAS column "
                 "and SIMBA_USE_BLAS unavailable (apt-get install libopenblas-dev)")
endif()

# bench_gemm times oneDNN's dnnl_sgemm next to them (gemm_sets.hpp), linked directly whatever
# SIMBA_USE_ONEDNN says. oneDNN is optional: without it bench_gemm has no onednn column.
include(${PROJECT_SOURCE_DIR}/cmake/SimbaFindDnnl.cmake)
simba_find_dnnl(simba_dnnl_found simba_dnnl_why)
if(simba_dnnl_found)
  target_link_libraries(bench_gemm PRIVATE DNNL::dnnl)
  target_compile_definitions(bench_gemm PRIVATE SIMBA_BENCH_ONEDNN)
else()
  message(STATUS "simba: ${simba_dnnl_why}: bench_gemm's onednn column and SIMBA_USE_ONEDNN "
                 "unavailable")
endif()
