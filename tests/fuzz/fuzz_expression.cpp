// Fuzz target: bytes -> nlgeo::app::Expression over the boundary variables (x, y, z, nx, ny, nz, t,
// u), evaluated at a few points, moved, and evaluated again.
//
// ParameterError (a text that does not compile, a value that is not finite) is the expected
// outcome; any other exception, a non-finite value returned without an error, a crash, a sanitizer
// report or a leak is a bug.
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <utility>

#include <nlgeo/geometry/errors.hpp>

#include "apps/common/expression.hpp"
#include "apps/common/scene.hpp"
#include "tests/fuzz/fuzz_support.hpp"

namespace {

constexpr const char* kTarget = "fuzz_expression";

// x, y, z, nx, ny, nz, t, u: ordinary points, zeros (0/0, log 0), negatives (sqrt, log), big values
// (overflow) and a tiny one.
constexpr std::array<std::array<double, 8>, 5> kPoints{{{0.5, -0.25, 1.0, 0.0, 0.0, 1.0, 0.1, 2.0},
                                                        {0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0},
                                                        {-3.0, 2.0, -7.5, -1.0, 0.0, 0.0, 10.0, -1.0},
                                                        {1e300, -1e300, 1e-300, 0.6, 0.8, 0.0, 1e6, 1e154},
                                                        {202.0, 303.0, 12.7, 0.0, -1.0, 0.0, 0.0, 0.5}}};

void evaluate(const nlgeo::app::Expression& e) {
  for (const auto& point : kPoints) {
    try {
      const double v = e(std::span<const double>(point.data(), point.size()));
      nlgeo_fuzz::require(std::isfinite(v), kTarget, "a non-finite value returned without an error");
    } catch (const nlgeo::ParameterError&) {
      // not finite there, or muparser refused to evaluate: expected
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int* /*argc*/, char*** /*argv*/) { return 0; }

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    nlgeo::app::Expression e(text, nlgeo::app::boundary_variables());
    (void)e.uses("u");
    (void)e.uses("nx");
    (void)e.is_constant();
    evaluate(e);
    nlgeo::app::Expression moved(std::move(e));
    evaluate(moved);
  } catch (const nlgeo::ParameterError&) {
    return 0;  // does not compile: expected
  } catch (...) {
    nlgeo_fuzz::unexpected_exception(kTarget, "compiling or evaluating the expression");
  }
  return 0;
}
