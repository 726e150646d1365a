// Typed errors thrown by the nlgeo libraries.
//
// Libraries never print or exit: they throw one of these with a message that names the problem,
// the offending value and the fix. `apps/` catches them once and prints the message.
#pragma once

#include <sstream>
#include <stdexcept>
#include <string>

/// Everything of nlgeo's two libraries, geometry and nonlocal (see the main page).
namespace nlgeo {

/// Base class of every error nlgeo throws on purpose.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A file is missing, unreadable, malformed or holds unusable data (NaN coordinates, no faces).
class InputError : public Error {
 public:
  using Error::Error;
};

/// A parameter is out of its valid range (voxel size <= 0, band narrower than a voxel, ...).
class ParameterError : public Error {
 public:
  using Error::Error;
};

/// An output file or directory cannot be written.
class OutputError : public Error {
 public:
  using Error::Error;
};

/// A number as the libraries' messages show it: 6 significant digits ("0.0416667", "1e+06").
inline std::string format_number(double v) {
  std::ostringstream o;
  o.precision(6);
  o << v;
  return o.str();
}

}  // namespace nlgeo
