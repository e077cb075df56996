# simba_find_dnnl(<found_var> <why_var>)
#
# Finds oneDNN's CMake package (Debian 12: libdnnl-dev) without letting it stop the configuration.
# Sets <found_var> to TRUE with the target DNNL::dnnl defined, or to FALSE with <why_var> saying
# why and which Debian package to install.
#
# Why not a plain find_package(dnnl CONFIG QUIET): Debian's dnnl-config.cmake was generated with
# DNNL_GPU_RUNTIME "OCL" and calls find_package(OpenCL REQUIRED), which is a fatal error even under
# QUIET. libdnnl-dev only *recommends* ocl-icd-opencl-dev, so `apt-get install
# --no-install-recommends libdnnl-dev` (how the README and CI install packages) leaves a oneDNN
# whose package cannot be found. Hence the dependencies the config file would require are looked
# for first, quietly, and dnnl only when they are all present. Hiding OpenCL
# (-DCMAKE_DISABLE_FIND_PACKAGE_OpenCL=ON) reproduces the missing package on a machine that has it.
function(simba_find_dnnl found_var why_var)
  set(${found_var} FALSE PARENT_SCOPE)
  if(CMAKE_DISABLE_FIND_PACKAGE_dnnl)
    set(${why_var} "oneDNN is hidden (CMAKE_DISABLE_FIND_PACKAGE_dnnl)" PARENT_SCOPE)
    return()
  endif()
  if(TARGET DNNL::dnnl)
    set(${found_var} TRUE PARENT_SCOPE)
    return()
  endif()
  find_file(SIMBA_DNNL_CONFIG_FILE NAMES dnnl-config.cmake dnnlConfig.cmake
            HINTS "${dnnl_DIR}"
            PATHS ${CMAKE_PREFIX_PATH} ${CMAKE_SYSTEM_PREFIX_PATH}
            PATH_SUFFIXES "lib/${CMAKE_LIBRARY_ARCHITECTURE}/cmake/dnnl" lib/cmake/dnnl
                          lib64/cmake/dnnl
            NO_DEFAULT_PATH)
  if(NOT SIMBA_DNNL_CONFIG_FILE)
    set(${why_var} "oneDNN not found (apt-get install libdnnl-dev)" PARENT_SCOPE)
    return()
  endif()
  file(READ "${SIMBA_DNNL_CONFIG_FILE}" config_text)
  if(config_text MATCHES "set\\(DNNL_GPU_RUNTIME \"OCL\"\\)")
    find_package(OpenCL QUIET)
    if(NOT OpenCL_FOUND)
      string(CONCAT why
             "oneDNN is installed but its CMake package (${SIMBA_DNNL_CONFIG_FILE}) requires "
             "OpenCL, which is missing (apt-get install ocl-icd-opencl-dev, a package libdnnl-dev "
             "recommends)")
      set(${why_var} "${why}" PARENT_SCOPE)
      return()
    endif()
  endif()
  if(config_text MATCHES "set\\(DNNL_CPU_THREADING_RUNTIME \"TBB\"\\)")
    find_package(TBB QUIET COMPONENTS tbb)
    if(NOT TBB_FOUND)
      set(${why_var} "oneDNN is installed but its CMake package requires TBB, which is missing (apt-get install libtbb-dev)"
          PARENT_SCOPE)
      return()
    endif()
  endif()
  find_package(dnnl CONFIG QUIET)
  if(NOT dnnl_FOUND OR NOT TARGET DNNL::dnnl)
    set(${why_var} "oneDNN's CMake package at ${SIMBA_DNNL_CONFIG_FILE} did not load"
        PARENT_SCOPE)
    return()
  endif()
  set(${found_var} TRUE PARENT_SCOPE)
endfunction()
