# Install rules and an exported package config, so that after
# `cmake --install` a user's project can say find_package(simba) and link
# simba::simba; the config pulls Eigen in through find_dependency.
include(CMakePackageConfigHelpers)

install(DIRECTORY ${PROJECT_SOURCE_DIR}/include/simba
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS simba EXPORT simbaTargets)
install(EXPORT simbaTargets
        NAMESPACE simba::
        DESTINATION ${CMAKE_INSTALL_DATADIR}/cmake/simba)

configure_package_config_file(
  ${PROJECT_SOURCE_DIR}/cmake/simbaConfig.cmake.in
  ${PROJECT_BINARY_DIR}/simbaConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_DATADIR}/cmake/simba)
# Header-only: the version file must not pin the consumer's architecture.
write_basic_package_version_file(
  ${PROJECT_BINARY_DIR}/simbaConfigVersion.cmake
  COMPATIBILITY SameMinorVersion
  ARCH_INDEPENDENT)
install(FILES ${PROJECT_BINARY_DIR}/simbaConfig.cmake
              ${PROJECT_BINARY_DIR}/simbaConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_DATADIR}/cmake/simba)
