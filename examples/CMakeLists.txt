# Every examples/<name>.cpp is one program.
file(GLOB SIMBA_EXAMPLE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
foreach(source ${SIMBA_EXAMPLE_SOURCES})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE simba_project_programs)
endforeach()

# simba_sac parses its flags with CLI11 and writes summary.json with nlohmann/json (both
# header-only: apt-get install libcli11-dev nlohmann-json3-dev). Only this program uses them; the
# simba library itself depends on Eigen alone.
find_package(CLI11 CONFIG REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
target_link_libraries(simba_sac PRIVATE CLI11::CLI11 nlohmann_json::nlohmann_json)
