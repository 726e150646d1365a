// Shared by the fuzz targets: what happens when a target meets something it does not expect.
//
// Every target catches the typed errors its entry point documents and lets nothing else pass:
// another exception, or a broken postcondition, prints one line naming the target and the problem
// and aborts, which libFuzzer records as a crash (and the replay driver as a failed run).
#pragma once

#include <cxxabi.h>

#include <cstdio>
#include <cstdlib>
#include <exception>
#include <memory>
#include <string>
#include <typeinfo>

namespace nlgeo_fuzz {

/// The demangled type of the exception being handled ("unknown" outside a handler).
inline std::string current_exception_type() {
  const std::type_info* type = abi::__cxa_current_exception_type();
  if (type == nullptr) return "unknown";
  int status = 0;
  const std::unique_ptr<char, void (*)(void*)> name(abi::__cxa_demangle(type->name(), nullptr, nullptr, &status), std::free);
  return status == 0 && name ? std::string(name.get()) : std::string(type->name());
}

[[noreturn]] inline void fail(const char* target, const std::string& message) {
  std::fprintf(stderr, "%s: %s\n", target, message.c_str());
  std::fflush(stderr);
  std::abort();
}

/// Call from `catch (...)`: names the exception's type and, for std::exception, its message.
[[noreturn]] inline void unexpected_exception(const char* target, const char* during) {
  std::string what;
  try {
    throw;
  } catch (const std::exception& e) {
    what = e.what();
  } catch (...) {
    what = "(not a std::exception)";
  }
  fail(target, std::string("unexpected exception during ") + during + ": " + current_exception_type() + ": " + what);
}

/// A postcondition that must hold for every input.
inline void require(bool condition, const char* target, const std::string& message) {
  if (!condition) fail(target, "postcondition broken: " + message);
}

}  // namespace nlgeo_fuzz
