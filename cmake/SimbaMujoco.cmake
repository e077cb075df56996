# The DeepMind Control tasks on MuJoCo (include/simba/dmc/, models in share/simba/dmc/): optional.
#
# SIMBA_WITH_MUJOCO: AUTO (the default) builds them where MuJoCo's CMake package is found (Debian:
# apt-get install libmujoco-dev), ON requires it, OFF never looks. -DCMAKE_DISABLE_FIND_PACKAGE_mujoco=ON
# hides it as on a machine without it. Where found, simba::dmc is an interface target over
# simba::simba and mujoco::mujoco; the core (simba::simba) stays header-only Eigen.
#
# The model files are found at run time from SIMBA_DMC_MODEL_DIR, a compile definition of
# simba::dmc: the source tree's share/simba/dmc in a build tree, <prefix>/share/simba/dmc in an
# install (set by simbaConfig.cmake, so the install is relocatable). The environment variable
# SIMBA_DMC_MODEL_DIR or a constructor argument overrides it (include/simba/dmc/model.hpp).
set(SIMBA_WITH_MUJOCO AUTO CACHE STRING
    "DeepMind Control tasks on MuJoCo: AUTO (if libmujoco-dev is found), ON (required), OFF")
set_property(CACHE SIMBA_WITH_MUJOCO PROPERTY STRINGS AUTO ON OFF)

# Debian's mujocoTargets.cmake (2.2.2-3) lists /usr/include/libqhull_r/ among mujoco::mujoco's
# include directories, which no package installs; CMake refuses a target that names a missing
# directory, so the ones that do not exist are dropped. (The same lines are in simbaConfig.cmake.in.)
macro(simba_mujoco_drop_missing_include_dirs)
  get_target_property(simba_mujoco_dirs mujoco::mujoco INTERFACE_INCLUDE_DIRECTORIES)
  if(simba_mujoco_dirs)
    set(simba_mujoco_existing)
    foreach(dir ${simba_mujoco_dirs})
      if(EXISTS "${dir}")
        list(APPEND simba_mujoco_existing "${dir}")
      endif()
    endforeach()
    set_target_properties(mujoco::mujoco PROPERTIES
      INTERFACE_INCLUDE_DIRECTORIES "${simba_mujoco_existing}")
  endif()
endmacro()

set(SIMBA_HAVE_MUJOCO OFF)
set(simba_mujoco_why "disabled (SIMBA_WITH_MUJOCO=OFF)")
if(NOT SIMBA_WITH_MUJOCO STREQUAL "OFF")
  find_package(mujoco CONFIG QUIET)
  if(mujoco_FOUND AND TARGET mujoco::mujoco)
    simba_mujoco_drop_missing_include_dirs()
    set(SIMBA_HAVE_MUJOCO ON)
  else()
    set(simba_mujoco_why "not found (apt-get install libmujoco-dev)")
    if(SIMBA_WITH_MUJOCO STREQUAL "ON")
      message(FATAL_ERROR
        "simba: SIMBA_WITH_MUJOCO=ON needs MuJoCo's CMake package: apt-get install libmujoco-dev")
    endif()
  endif()
endif()

if(SIMBA_HAVE_MUJOCO)
  add_library(simba_dmc INTERFACE)
  add_library(simba::dmc ALIAS simba_dmc)
  set_target_properties(simba_dmc PROPERTIES EXPORT_NAME dmc)
  target_link_libraries(simba_dmc INTERFACE simba mujoco::mujoco)
  target_compile_definitions(simba_dmc INTERFACE
    "$<BUILD_INTERFACE:SIMBA_DMC_MODEL_DIR=\"${PROJECT_SOURCE_DIR}/share/simba/dmc\">")
  install(DIRECTORY ${PROJECT_SOURCE_DIR}/share/simba/dmc
          DESTINATION ${CMAKE_INSTALL_DATADIR}/simba FILES_MATCHING PATTERN "*.xml")
  message(STATUS "simba: MuJoCo ${mujoco_VERSION} found: the DeepMind Control tasks (simba::dmc, "
                 "--env dmc:<task>) are available")
else()
  message(STATUS "simba: MuJoCo ${simba_mujoco_why}: the DeepMind Control tasks (dmc:*) are unavailable")
endif()
