#include "apps/common/expression.hpp"

#include <muParser.h>
#include <tbb/enumerable_thread_specific.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>

#include <nlgeo/geometry/errors.hpp>

namespace nlgeo::app {

namespace {

// One thread's parser with the storage its variables are bound to (never moved once built).
struct Instance {
  mu::Parser parser;
  std::vector<double> values;
};

std::string joined(const std::vector<std::string>& names) {
  std::string out;
  for (const std::string& n : names) out += (out.empty() ? "" : ", ") + n;
  return out;
}

std::unique_ptr<Instance> compile(const std::string& text, const std::vector<std::string>& names) {
  auto instance = std::make_unique<Instance>();
  instance->values.assign(names.size(), 0.0);
  try {
    // muparser 2.3.3 defines _pi as 3.141592653589 and _e to 12 digits: replace them with the
    // double values (and offer pi and e too).
    instance->parser.DefineConst("_pi", std::numbers::pi);
    instance->parser.DefineConst("pi", std::numbers::pi);
    instance->parser.DefineConst("_e", std::numbers::e);
    for (std::size_t i = 0; i < names.size(); ++i) instance->parser.DefineVar(names[i], &instance->values[i]);
    instance->parser.SetExpr(text);
    (void)instance->parser.Eval();  // muparser parses lazily: make syntax errors appear here
  } catch (const mu::Parser::exception_type& e) {
    std::ostringstream msg;
    msg << "cannot parse expression '" << text << "': " << e.GetMsg() << " (variables allowed: " << joined(names)
        << "; functions like sin, cos, exp, sqrt, abs, min, max; constants pi, _pi, _e)";
    throw ParameterError(msg.str());
  }
  return instance;
}

}  // namespace

struct Expression::Impl {
  std::string text;
  std::vector<std::string> names;
  std::vector<std::string> used;
  std::string label;
  mutable tbb::enumerable_thread_specific<std::unique_ptr<Instance>> instances;
};

Expression::Expression(std::string text, std::vector<std::string> variables) : impl_(std::make_unique<Impl>()) {
  impl_->text = std::move(text);
  impl_->names = std::move(variables);
  std::unique_ptr<Instance> first = compile(impl_->text, impl_->names);
  for (const auto& [name, address] : first->parser.GetUsedVar()) impl_->used.push_back(name);
  impl_->instances.local() = std::move(first);
}

Expression::~Expression() = default;
Expression::Expression(Expression&&) noexcept = default;
Expression& Expression::operator=(Expression&&) noexcept = default;

double Expression::operator()(std::span<const double> values) const {
  if (values.size() != impl_->names.size())
    throw ParameterError("expression '" + impl_->text + "' takes " + std::to_string(impl_->names.size()) + " values (" +
                         joined(impl_->names) + "), got " + std::to_string(values.size()));
  std::unique_ptr<Instance>& slot = impl_->instances.local();
  if (!slot) slot = compile(impl_->text, impl_->names);
  std::copy(values.begin(), values.end(), slot->values.begin());
  double result = 0.0;
  try {
    result = slot->parser.Eval();
  } catch (const mu::Parser::exception_type& e) {
    throw ParameterError("cannot evaluate expression '" + impl_->text + "': " + e.GetMsg());
  }
  if (!std::isfinite(result)) {
    std::ostringstream msg;
    if (!impl_->label.empty()) msg << impl_->label << ": ";
    msg << "expression '" << impl_->text << "' is not finite (" << result << ") at (" << joined(impl_->names) << ") = (";
    for (std::size_t i = 0; i < values.size(); ++i) msg << (i ? ", " : "") << values[i];
    msg << "); check its domain (sqrt, log, division)";
    throw ParameterError(msg.str());
  }
  return result;
}

void Expression::set_label(std::string label) { impl_->label = std::move(label); }

const std::string& Expression::text() const { return impl_->text; }
const std::vector<std::string>& Expression::variables() const { return impl_->names; }

bool Expression::uses(const std::string& variable) const {
  return std::find(impl_->used.begin(), impl_->used.end(), variable) != impl_->used.end();
}

bool Expression::is_constant() const { return impl_->used.empty(); }

}  // namespace nlgeo::app
