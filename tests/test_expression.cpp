// Scene expressions through muparser: values, parse errors with the position, the variables an
// expression reads (what the planner needs), non-finite results, and evaluation from many threads.
#include <gtest/gtest.h>
#include <tbb/parallel_for.h>

#include <cmath>
#include <vector>

#include <nlgeo/geometry/errors.hpp>

#include "apps/common/expression.hpp"

namespace nlgeo::app {
namespace {

const std::vector<std::string> kXyzt{"x", "y", "z", "t"};

TEST(Expression, EvaluatesTheManufacturedSolution) {
  const Expression e("sin(2*x) + z*cos(3*y) + x*y", kXyzt);
  for (double x : {-0.4, 0.1, 0.3})
    for (double y : {-0.2, 0.25})
      for (double z : {0.0, 0.45}) EXPECT_DOUBLE_EQ(e({x, y, z, 0.0}), std::sin(2 * x) + z * std::cos(3 * y) + x * y);
  // muparser's own _pi is 3.141592653589 (12 digits): nlgeo replaces it with the double value
  EXPECT_EQ(Expression("_pi", kXyzt)({0, 0, 0, 0}), M_PI);
  EXPECT_EQ(Expression("pi", kXyzt)({0, 0, 0, 0}), M_PI);
  EXPECT_EQ(Expression("_e", kXyzt)({0, 0, 0, 0}), M_E);
}

TEST(Expression, ParseErrorsNameTheExpressionThePositionAndTheVariables) {
  try {
    Expression("x + q", kXyzt);
    FAIL() << "expected a parse error";
  } catch (const ParameterError& err) {
    const std::string m = err.what();
    EXPECT_NE(m.find("'x + q'"), std::string::npos) << m;
    EXPECT_NE(m.find("\"q\""), std::string::npos) << m;
    EXPECT_NE(m.find("position 4"), std::string::npos) << m;
    EXPECT_NE(m.find("x, y, z, t"), std::string::npos) << m;
  }
  EXPECT_THROW(Expression("sin(x", kXyzt), ParameterError);
  EXPECT_THROW(Expression("", kXyzt), ParameterError);
}

TEST(Expression, ReportsTheVariablesItReads) {
  const Expression flux("-2*(u - 300) + nx", {"x", "y", "z", "t", "nx", "ny", "nz", "u"});
  EXPECT_TRUE(flux.uses("u"));
  EXPECT_TRUE(flux.uses("nx"));
  EXPECT_FALSE(flux.uses("x"));
  EXPECT_FALSE(flux.is_constant());
  EXPECT_TRUE(Expression("3*_pi", kXyzt).is_constant());
}

TEST(Expression, RefusesNonFiniteValuesAndWrongArity) {
  const Expression e("sqrt(x)", kXyzt);
  EXPECT_DOUBLE_EQ(e({4, 0, 0, 0}), 2.0);
  try {
    (void)e({-1, 0, 0, 0});
    FAIL() << "expected a non-finite error";
  } catch (const ParameterError& err) {
    EXPECT_NE(std::string(err.what()).find("at (x, y, z, t) = (-1, 0, 0, 0)"), std::string::npos) << err.what();
  }
  EXPECT_THROW((void)e({1, 2}), ParameterError);
}

TEST(Expression, ManyThreadsGetTheSerialValues) {
  const Expression e("exp(-x*x) * cos(5*y) + t", kXyzt);
  const std::size_t n = 200000;
  std::vector<double> parallel(n), serial(n);
  auto point = [](std::size_t i) {
    return std::array<double, 4>{1e-5 * static_cast<double>(i), 0.3 - 1e-6 * static_cast<double>(i), 0.0, 0.5};
  };
  tbb::parallel_for(std::size_t{0}, n, [&](std::size_t i) {
    const auto p = point(i);
    parallel[i] = e(p);
  });
  for (std::size_t i = 0; i < n; ++i) serial[i] = e(point(i));
  for (std::size_t i = 0; i < n; ++i) ASSERT_EQ(parallel[i], serial[i]) << i;
}

TEST(Expression, MovesKeepWorking) {
  Expression a("x + 1", kXyzt);
  Expression b = std::move(a);
  EXPECT_EQ(b({1, 0, 0, 0}), 2.0);
}

}  // namespace
}  // namespace nlgeo::app
