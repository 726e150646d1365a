# `cmake --install` puts the libraries, their public headers and a CMake package in the prefix:
#   find_package(nlgeo 0.1 REQUIRED)
#   target_link_libraries(app PRIVATE nlgeo::geometry nlgeo::nonlocal)
# A consumer writes the same #include <nlgeo/geometry/exact_distance.hpp> as the project does.
# tests/consumer is the check, and compiles every installed header on its own.
include(CMakePackageConfigHelpers)

set(NLGEO_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/nlgeo CACHE STRING "Where nlgeoConfig.cmake is installed")

install(TARGETS nlgeo_geometry nlgeo_nonlocal EXPORT nlgeoTargets
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# The public headers are installed by nlgeo_library (cmake/warnings.cmake), from each library's
# explicit list.
if(TARGET nlgeo)
  install(TARGETS nlgeo RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  # What `nlgeo verify`, `bench` and the bundled scenes read, found from the binary's location
  # (apps/common/resource_paths.hpp).
  install(DIRECTORY ${PROJECT_SOURCE_DIR}/data/meshes ${PROJECT_SOURCE_DIR}/data/scenes
          DESTINATION ${CMAKE_INSTALL_DATADIR}/nlgeo/data)
  install(FILES ${PROJECT_SOURCE_DIR}/scripts/plot_accuracy.py ${PROJECT_SOURCE_DIR}/scripts/peer_fem.py
          DESTINATION ${CMAKE_INSTALL_DATADIR}/nlgeo/scripts)
endif()

install(EXPORT nlgeoTargets NAMESPACE nlgeo:: DESTINATION ${NLGEO_INSTALL_CMAKEDIR})
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/nlgeoConfig.cmake.in
                              ${PROJECT_BINARY_DIR}/nlgeoConfig.cmake
                              INSTALL_DESTINATION ${NLGEO_INSTALL_CMAKEDIR})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/nlgeoConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/nlgeoConfig.cmake ${PROJECT_BINARY_DIR}/nlgeoConfigVersion.cmake
        DESTINATION ${NLGEO_INSTALL_CMAKEDIR})
