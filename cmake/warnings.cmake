# One interface target carries the project's warning flags (and sanitizers when asked for), so
# every nlgeo target opts in explicitly, privately, and third-party code is untouched. It is
# empty when nlgeo is not the top-level project, and never installed (libraries link it through
# $<BUILD_INTERFACE:...>).
add_library(nlgeo_warnings INTERFACE)
if(PROJECT_IS_TOP_LEVEL)
  target_compile_options(nlgeo_warnings INTERFACE
    -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor -Wold-style-cast -Wcast-align
    -Woverloaded-virtual -Wdouble-promotion
    # GCC 12 reports false -Wrestrict positives inside libstdc++ string code (GCC bug 105329);
    # -Wnull-dereference is left out for the same reason (false positives in <streambuf> at -O2).
    -Wno-restrict)
  if(NLGEO_WERROR)
    target_compile_options(nlgeo_warnings INTERFACE -Werror)
  endif()
  if(NLGEO_SANITIZE)
    target_compile_options(nlgeo_warnings INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer
                                                    -fno-sanitize-recover=undefined)
    target_link_options(nlgeo_warnings INTERFACE -fsanitize=address,undefined)
  endif()
endif()

# The project's C++ standard, per target: nlgeo_cxx(target) after add_library/add_executable.
function(nlgeo_cxx target)
  target_compile_features(${target} PUBLIC cxx_std_20)
  set_target_properties(${target} PROPERTIES CXX_EXTENSIONS OFF)
endfunction()

# Headers are included as <nlgeo/geometry/...> and <nlgeo/nonlocal/...>, in the source tree as
# when installed: the build tree's include/nlgeo holds a link to each library's folder.
set(NLGEO_BUILD_INCLUDE_DIR ${PROJECT_BINARY_DIR}/include)
foreach(folder geometry nonlocal)
  file(MAKE_DIRECTORY ${NLGEO_BUILD_INCLUDE_DIR}/nlgeo)
  file(CREATE_LINK ${PROJECT_SOURCE_DIR}/${folder} ${NLGEO_BUILD_INCLUDE_DIR}/nlgeo/${folder} SYMBOLIC COPY_ON_ERROR)
endforeach()

# One of the installed libraries: nlgeo_library(nlgeo_geometry geometry HEADERS a.hpp ...) gives
# it the alias and export name nlgeo::geometry, the version, C++20, the include folder and the
# warnings, privately, and installs exactly the listed public headers in include/nlgeo/geometry
# (the folder's detail/ and petsc/ headers are internal and stay behind).
function(nlgeo_library target export_name)
  cmake_parse_arguments(PARSE_ARGV 2 arg "" "" "HEADERS")
  add_library(nlgeo::${export_name} ALIAS ${target})
  nlgeo_cxx(${target})
  set_target_properties(${target} PROPERTIES EXPORT_NAME ${export_name} VERSION ${PROJECT_VERSION}
                                             SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
  target_include_directories(${target} PUBLIC $<BUILD_INTERFACE:${NLGEO_BUILD_INCLUDE_DIR}>
                                              $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_link_libraries(${target} PRIVATE $<BUILD_INTERFACE:nlgeo_warnings>)
  list(TRANSFORM arg_HEADERS PREPEND nlgeo/${export_name}/ OUTPUT_VARIABLE names)
  set_property(GLOBAL APPEND PROPERTY NLGEO_PUBLIC_HEADERS ${names})  # tests/consumer compiles each alone
  list(TRANSFORM arg_HEADERS PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/ OUTPUT_VARIABLE paths)
  install(FILES ${paths} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/nlgeo/${export_name})
endfunction()
