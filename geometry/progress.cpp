#include <cstdio>

#include <nlgeo/geometry/progress.hpp>

namespace nlgeo {

namespace {

std::string number(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%.3g", v);
  return text;
}

}  // namespace

std::string describe(const ProgressEvent& event) {
  std::string text(event.stage);
  if (event.done >= 0) {
    text += ": " + std::to_string(event.done);
    if (event.total > 0) text += " of " + std::to_string(event.total);
    if (!event.unit.empty()) text += " " + std::string(event.unit);
  }
  if (!event.watched.empty()) text += std::string(event.done >= 0 ? ", " : ": ") + std::string(event.watched) + " " + number(event.value);
  return text;
}

}  // namespace nlgeo
