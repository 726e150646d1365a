# One interface target carries the project's warning flags (and sanitizers when asked for), so
# every nlgeo target opts in explicitly and third-party code is untouched.
add_library(nlgeo_warnings INTERFACE)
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
