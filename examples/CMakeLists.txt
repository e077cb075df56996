# Every examples/<name>.cpp is one program, outside the default build: `cmake --build build --target
# examples` builds them all, `--target simba_sac` the headline program (the README's first
# command), and `ctest -L cli` builds simba_sac for its tests (tests/simba_sac_cli.cmake). That keeps
# the README's test command within its time budget. CI builds them all in its
# optional-packages-hidden phase.
#
# Where simba::compiled is built, the programs are compiled at SIMBA_EXAMPLE_OPTIMIZATION: their
# hot paths (GEMM, the layers, AdamW) are the library's, compiled at the build type's flags.
# simba_sac at -O1 against -O3: 60 s against 101 s of compile CPU, the same training time (15.2 and
# 15.0 s against 15.7 and 15.0 s of CPU for 4000 Pendulum steps) and the same parameter checksum,
# measured on the 2-core Intel Xeon.
set(SIMBA_EXAMPLE_OPTIMIZATION "-O1" CACHE STRING
    "Optimisation flag for the examples in optimised builds that link simba::compiled (empty: the build type's)")
add_custom_target(examples)
file(GLOB SIMBA_EXAMPLE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
foreach(source ${SIMBA_EXAMPLE_SOURCES})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} EXCLUDE_FROM_ALL ${source})
  add_dependencies(examples ${name})
  target_link_libraries(${name} PRIVATE simba_project_programs)
  if(SIMBA_EXAMPLE_OPTIMIZATION AND TARGET simba_compiled)
    target_compile_options(${name} PRIVATE
      "$<$<CONFIG:Release,RelWithDebInfo,MinSizeRel>:${SIMBA_EXAMPLE_OPTIMIZATION}>")
  endif()
endforeach()

# simba_sac parses its flags with CLI11 and writes summary.json with nlohmann/json (both
# header-only: apt-get install libcli11-dev nlohmann-json3-dev). Only this program uses them; the
# simba library itself depends on Eigen alone.
find_package(CLI11 CONFIG REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
target_link_libraries(simba_sac PRIVATE CLI11::CLI11 nlohmann_json::nlohmann_json)

# The DMC tasks' step cost (examples/dmc/), where MuJoCo is found (cmake/SimbaMujoco.cmake).
if(TARGET simba_dmc)
  add_executable(dmc_step_cost EXCLUDE_FROM_ALL dmc/dmc_step_cost.cpp)
  add_dependencies(examples dmc_step_cost)
  target_link_libraries(dmc_step_cost PRIVATE simba_project_options simba::dmc)
endif()
# simba_sac trains on the DMC tasks (--env dmc:<task>) where MuJoCo is found; elsewhere it refuses
# those names, saying the build has no MuJoCo (examples/tasks.hpp).
if(TARGET simba_dmc)
  target_link_libraries(simba_sac PRIVATE simba::dmc)
  target_compile_definitions(simba_sac PRIVATE SIMBA_EXAMPLES_WITH_DMC)
endif()
