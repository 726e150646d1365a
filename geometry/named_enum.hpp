// Options that are enums with names: one `to_string(E)` per enum spells them, and parse_named_enum
// reads them back, so a name is written once however many readers (scenes, the command line,
// Python) accept it.
#pragma once

#include <span>
#include <string>
#include <vector>

#include <nlgeo/geometry/errors.hpp>

namespace nlgeo {

/// The names of `values`, by their to_string, in order.
template <class E>
std::vector<std::string> enum_names(std::span<const E> values) {
  std::vector<std::string> names;
  for (E v : values) names.push_back(to_string(v));
  return names;
}

/// The names of `values`, comma-separated ("a, b, c"), as messages list them.
template <class E>
std::string joined_names(std::span<const E> values) {
  std::string out;
  for (E v : values) out += (out.empty() ? "" : ", ") + to_string(v);
  return out;
}

/// The value among `values` whose to_string is `name`.
/// @throw ParameterError "unknown WHAT 'NAME'; valid: a, b, c" otherwise.
template <class E>
E parse_named_enum(const std::string& name, std::span<const E> values, const char* what) {
  for (E v : values)
    if (to_string(v) == name) return v;
  throw ParameterError("unknown " + std::string(what) + " '" + name + "'; valid: " + joined_names(values));
}

}  // namespace nlgeo
