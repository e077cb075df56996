# Install rules and an exported package config, so that after
# `cmake --install` a user's project can say find_package(simba) and link
# simba::simba; the config pulls Eigen in through find_dependency.
include(CMakePackageConfigHelpers)

install(DIRECTORY ${PROJECT_SOURCE_DIR}/include/simba
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS simba EXPORT simbaTargets)
if(TARGET simba_compiled)
  install(TARGETS simba_compiled EXPORT simbaTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
endif()
if(TARGET simba_dmc)
  install(TARGETS simba_dmc EXPORT simbaTargets)
endif()
install(EXPORT simbaTargets
        NAMESPACE simba::
        DESTINATION ${CMAKE_INSTALL_DATADIR}/cmake/simba)

configure_package_config_file(
  ${PROJECT_SOURCE_DIR}/cmake/simbaConfig.cmake.in
  ${PROJECT_BINARY_DIR}/simbaConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_DATADIR}/cmake/simba)
# Header-only, the version file must not pin the consumer's architecture; with the compiled
# library installed it must (a static library is built for one).
if(TARGET simba_compiled)
  write_basic_package_version_file(
    ${PROJECT_BINARY_DIR}/simbaConfigVersion.cmake
    COMPATIBILITY SameMinorVersion)
else()
  write_basic_package_version_file(
    ${PROJECT_BINARY_DIR}/simbaConfigVersion.cmake
    COMPATIBILITY SameMinorVersion
    ARCH_INDEPENDENT)
endif()
install(FILES ${PROJECT_BINARY_DIR}/simbaConfig.cmake
              ${PROJECT_BINARY_DIR}/simbaConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_DATADIR}/cmake/simba)
