find_package(benchmark REQUIRED)
# Every benchmarks/bench_<name>.cpp is one Google Benchmark program (see benchmarks/README.md).
file(GLOB SIMBA_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(source ${SIMBA_BENCH_SOURCES})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE simba_project_options benchmark::benchmark)
endforeach()

# These measure OpenBLAS's cblas_sgemm next to Eigen's products (gemm_sets.hpp), so they link
# OpenBLAS directly whatever SIMBA_USE_BLAS says.
set(SIMBA_BENCH_WITH_OPENBLAS bench_gemm bench_scaling)
find_package(OpenBLAS CONFIG REQUIRED)
foreach(name ${SIMBA_BENCH_WITH_OPENBLAS})
  if(TARGET ${name})
    target_include_directories(${name} PRIVATE ${OpenBLAS_INCLUDE_DIRS})
    target_link_libraries(${name} PRIVATE ${OpenBLAS_LIBRARIES})
  endif()
endforeach()
