# `cmake --install` puts the libraries, their public headers and a CMake package in the prefix:
#   find_package(nlgeo 0.1 REQUIRED)
#   target_link_libraries(app PRIVATE nlgeo::geometry nlgeo::nonlocal)
# Headers keep their folders under include/nlgeo, so a consumer writes the same
# #include "geometry/exact_distance.hpp" as the project does. tests/consumer is the check.
include(CMakePackageConfigHelpers)

set(NLGEO_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/nlgeo CACHE STRING "Where nlgeoConfig.cmake is installed")

install(TARGETS nlgeo_geometry nlgeo_nonlocal EXPORT nlgeoTargets
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# Every header of the two libraries except openvdb_init.hpp, which includes OpenVDB and is
# private to geometry's .cpp files.
install(DIRECTORY ${PROJECT_SOURCE_DIR}/geometry ${PROJECT_SOURCE_DIR}/nonlocal
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/nlgeo
        FILES_MATCHING PATTERN "*.hpp" PATTERN "openvdb_init.hpp" EXCLUDE)
if(TARGET nlgeo)
  install(TARGETS nlgeo RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()

install(EXPORT nlgeoTargets NAMESPACE nlgeo:: DESTINATION ${NLGEO_INSTALL_CMAKEDIR})
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/nlgeoConfig.cmake.in
                              ${PROJECT_BINARY_DIR}/nlgeoConfig.cmake
                              INSTALL_DESTINATION ${NLGEO_INSTALL_CMAKEDIR})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/nlgeoConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/nlgeoConfig.cmake ${PROJECT_BINARY_DIR}/nlgeoConfigVersion.cmake
        DESTINATION ${NLGEO_INSTALL_CMAKEDIR})
