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

# One of the installed libraries: nlgeo_library(nlgeo_geometry geometry) gives it the alias and
# export name nlgeo::geometry, the version, C++20, the include folder (the source tree when
# building, include/nlgeo when installed) and the warnings, privately.
function(nlgeo_library target export_name)
  add_library(nlgeo::${export_name} ALIAS ${target})
  nlgeo_cxx(${target})
  set_target_properties(${target} PROPERTIES EXPORT_NAME ${export_name} VERSION ${PROJECT_VERSION}
                                             SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
  target_include_directories(${target} PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
                                              $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/nlgeo>)
  target_link_libraries(${target} PRIVATE $<BUILD_INTERFACE:nlgeo_warnings>)
endfunction()
