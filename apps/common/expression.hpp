// User expressions (scene values such as sources, boundary data, κ and exact solutions) compiled
// once with muparser and evaluated from many threads.
#pragma once

#include <memory>
#include <span>
#include <string>
#include <vector>

namespace nlgeo::app {

/// A compiled expression over named variables, e.g. "sin(2*x) + z*cos(3*y)" over {x, y, z, t}.
///
/// muparser binds variables by address, so one parser cannot be evaluated from several threads;
/// each thread gets its own copy, compiled on its first use. Move-only.
class Expression {
 public:
  /// Compiles `text` over `variables` (names of letters, digits and '_').
  /// @throw ParameterError naming the expression, muparser's message with the position, and the
  ///        variables allowed.
  Expression(std::string text, std::vector<std::string> variables);
  ~Expression();
  Expression(Expression&&) noexcept;
  Expression& operator=(Expression&&) noexcept;
  Expression(const Expression&) = delete;
  Expression& operator=(const Expression&) = delete;

  /// The value at `values` (one per variable, in the constructor's order). Thread-safe.
  /// @throw ParameterError when the count is wrong or the value is not finite (with the values).
  double operator()(std::span<const double> values) const;
  double operator()(std::initializer_list<double> values) const { return (*this)(std::span<const double>(values.begin(), values.size())); }

  /// Where the expression comes from ("scene.toml:12: problem.source"): the start of the message
  /// of a value that is not finite.
  void set_label(std::string label);

  const std::string& text() const;
  const std::vector<std::string>& variables() const;
  /// Whether the expression reads `variable` (e.g. nx: data that vary along Γ need closest points;
  /// u: the data depend on the solution).
  bool uses(const std::string& variable) const;
  /// Whether it reads no variable at all.
  bool is_constant() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace nlgeo::app
