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
