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

add_executable(find_package_consumer main.cpp)
target_include_directories(find_package_consumer PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(find_package_consumer PRIVATE simba::simba)
