find_package(benchmark REQUIRED)
# Every benchmarks/bench_<name>.cpp is one Google Benchmark program.
file(GLOB SIMBA_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(source ${SIMBA_BENCH_SOURCES})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE simba_project_options benchmark::benchmark)
endforeach()
