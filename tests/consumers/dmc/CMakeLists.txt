# A user's project that trains on the DMC tasks of an installed simba: find_package(simba) must
# bring simba::dmc and MuJoCo, and the program must find the model files under the install prefix
# (share/simba/dmc), not in the source tree.
cmake_minimum_required(VERSION 3.16)
project(simba_dmc_consumer LANGUAGES CXX)

find_package(simba 0.1 REQUIRED)
if(NOT TARGET simba::dmc)
  message(FATAL_ERROR "find_package(simba) did not provide simba::dmc")
endif()
get_filename_component(prefix "${SIMBA_EXPECTED_PREFIX}" REALPATH)

enable_testing()
add_executable(dmc_consumer main.cpp)
target_link_libraries(dmc_consumer PRIVATE simba::dmc)
target_compile_features(dmc_consumer PRIVATE cxx_std_17)
add_test(NAME dmc_consumer COMMAND dmc_consumer "${prefix}/share/simba/dmc")
