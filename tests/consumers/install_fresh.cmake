# cmake -DBUILD_DIR=<simba build tree> -DPREFIX=<directory> -P install_fresh.cmake
# Empties PREFIX, then installs simba from BUILD_DIR into it, so a consumer sees only what
# `cmake --install` puts there.
foreach(var BUILD_DIR PREFIX)
  if(NOT ${var})
    message(FATAL_ERROR "install_fresh.cmake: ${var} is not set")
  endif()
endforeach()
get_filename_component(build_dir "${BUILD_DIR}" REALPATH)
get_filename_component(prefix "${PREFIX}" ABSOLUTE)
string(FIND "${prefix}" "${build_dir}/" where)
if(NOT where EQUAL 0)
  message(FATAL_ERROR "install_fresh.cmake: refusing to empty ${prefix}, outside ${build_dir}")
endif()

file(REMOVE_RECURSE "${prefix}")
execute_process(COMMAND "${CMAKE_COMMAND}" --install "${build_dir}" --prefix "${prefix}"
                RESULT_VARIABLE result)
if(NOT result EQUAL 0)
  message(FATAL_ERROR "cmake --install failed: ${result}")
endif()
foreach(file include/simba/simba.hpp share/cmake/simba/simbaConfig.cmake
             share/cmake/simba/simbaConfigVersion.cmake share/cmake/simba/simbaTargets.cmake)
  if(NOT EXISTS "${prefix}/${file}")
    message(FATAL_ERROR "cmake --install did not create ${prefix}/${file}")
  endif()
endforeach()
