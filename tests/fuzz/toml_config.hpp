// Included before scene.cpp in the fuzz build (-include), where toml++ is compiled header-only.
//
// Debian's libtomlplusplus.so, which nlgeo links otherwise, is built with NDEBUG: toml++'s
// internal TOML_ASSERTs are off there. The fuzz build keeps assert() on for nlgeo's code, so switch
// toml++'s own assertions off to test the parser nlgeo ships with. (toml++ 3.3.0 asserts a
// precondition of parse_key() that parse_table_header() does not ensure — "[.]", "[[=" abort a
// debug build, upstream marzer/tomlplusplus PR #301 — while the release build reports a normal
// parse_error; regressions/scene/toml_table_header_dot_tomlplusplus_debug_assert.toml.)
#pragma once
#define TOML_ASSERT(expr) static_assert(true)
