#include <array>
#include <cmath>
#include <cstddef>
#include <numbers>
#include <string>

#include <nlgeo/geometry/errors.hpp>
#include <nlgeo/nonlocal/kernels.hpp>

namespace nlgeo {
namespace {

constexpr double pi = std::numbers::pi;

void require_dimension(int dimension) {
  if (dimension < 1 || dimension > 3) throw ParameterError("dimension must be 1, 2 or 3, got " + std::to_string(dimension));
}

void require_radius(double r) {
  if (!(r >= 0.0)) throw ParameterError("kernel radius must be >= 0, got " + std::to_string(r));
}

void require_delta(double delta) {
  if (!(delta > 0.0) || !std::isfinite(delta))
    throw ParameterError("kernel horizon delta must be finite and > 0, got " + std::to_string(delta));
}

double integer_power(double x, int n) {
  double p = 1.0;
  for (int i = 0; i < n; ++i) p *= x;
  return p;
}

/// Lower incomplete gamma γ(d/2, x) for d = 1, 2, 3, in closed form through erf and expm1.
double lower_gamma_half_dimension(int dimension, double x) {
  const double sx = std::sqrt(x);
  if (dimension == 1) return std::sqrt(pi) * std::erf(sx);
  if (dimension == 2) return -std::expm1(-x);
  return 0.5 * std::sqrt(pi) * std::erf(sx) - sx * std::exp(-x);
}

/// The normalising constant c_d of each family (derivations in the header's KernelKind docs).
double normalisation_constant(KernelKind kind, int dimension, const KernelOptions& options) {
  const double d = static_cast<double>(dimension);
  const double sphere = unit_sphere_area(dimension);
  const double ball = unit_ball_volume(dimension);
  switch (kind) {
    case KernelKind::constant:
      return d / ball;
    case KernelKind::linear:
      // ∫_0^1 r^d (1 − r) dr = 1 / ((d + 1)(d + 2)).
      return d * (d + 1.0) * (d + 2.0) / sphere;
    case KernelKind::gaussian: {
      // ∫_0^1 r^{d−1} e^{−r²/σ²} dr = σ^d γ(d/2, 1/σ²) / 2; minus the shift e^{−1/σ²} over B_1.
      const double sigma = options.gaussian_width;
      const double x = 1.0 / (sigma * sigma);
      const double mass = sphere * integer_power(sigma, dimension) * lower_gamma_half_dimension(dimension, x) / 2.0 - ball * std::exp(-x);
      return 1.0 / mass;
    }
    case KernelKind::quintic: {
      // With q = 3r: ∫_{B_1} g(3|x|) dx = |S| 3^−d ∫_0^3 g(q) q^{d−1} dq, and the spline moments
      // ∫_0^3 g q^{d−1} dq are 60, 239/7, 30 (exact polynomial integrals), giving 3^d × (1/120,
      // 7/(478π), 1/(120π)).
      if (dimension == 1) return 3.0 / 120.0;
      if (dimension == 2) return 9.0 * 7.0 / (478.0 * pi);
      return 27.0 / (120.0 * pi);
    }
    case KernelKind::sign_changing: {
      // ∫_0^1 r^{d−1} (1 − α r²) dr = 1/d − α/(d + 2).
      const double alpha = options.sign_change_alpha;
      return d / (sphere * (1.0 / d - alpha / (d + 2.0)));
    }
  }
  throw ParameterError("unknown kernel kind");
}

void validate_options(KernelKind kind, int dimension, const KernelOptions& options) {
  if (kind == KernelKind::gaussian) {
    const double sigma = options.gaussian_width;
    if (!(sigma >= 0.1 && sigma <= 2.0))
      throw ParameterError("gaussian kernel width sigma must be in [0.1, 2] (units of delta), got " + std::to_string(sigma));
  }
  if (kind == KernelKind::sign_changing) {
    const double alpha = options.sign_change_alpha;
    const double d = static_cast<double>(dimension);
    const double upper = (d + 2.0) / d;
    if (!(alpha > 1.0 && alpha < upper))
      throw ParameterError("sign-changing kernel alpha must be in (1, " + std::to_string(upper) + ") for dimension " +
                           std::to_string(dimension) + " (above 1 to change sign inside the ball, below (d + 2)/d " +
                           "to keep a positive mass), got " + std::to_string(alpha));
  }
}

/// The spline pieces of Example 3 in q = r/h ∈ [0, 3): g(q) and g′(q).
double quintic_spline(double q) {
  double g = integer_power(3.0 - q, 5);
  if (q < 2.0) g -= 6.0 * integer_power(2.0 - q, 5);
  if (q < 1.0) g += 15.0 * integer_power(1.0 - q, 5);
  return g;
}

double quintic_spline_derivative(double q) {
  double g = integer_power(3.0 - q, 4);
  if (q < 2.0) g -= 6.0 * integer_power(2.0 - q, 4);
  if (q < 1.0) g += 15.0 * integer_power(1.0 - q, 4);
  return -5.0 * g;
}

/// Gauss–Legendre nodes and weights on [−1, 1] (Newton on the Legendre recurrence).
template <int N>
struct GaussLegendre {
  std::array<double, N> nodes{};
  std::array<double, N> weights{};
  GaussLegendre() {
    for (int i = 0; i < N; ++i) {
      double x = std::cos(pi * (i + 0.75) / (N + 0.5));
      double dp = 1.0;
      for (int it = 0; it < 100; ++it) {
        double p0 = 1.0;
        double p1 = x;
        for (int k = 2; k <= N; ++k) {
          const double p2 = ((2.0 * k - 1.0) * x * p1 - (k - 1.0) * p0) / k;
          p0 = p1;
          p1 = p2;
        }
        dp = N * (x * p1 - p0) / (x * x - 1.0);
        const double step = p1 / dp;
        x -= step;
        if (std::abs(step) < 1e-16) break;
      }
      nodes[static_cast<std::size_t>(i)] = x;
      weights[static_cast<std::size_t>(i)] = 2.0 / ((1.0 - x * x) * dp * dp);
    }
  }
};

/// ∫_0^1 f(r) dr, split at the kernel's breakpoints and each piece into `pieces` equal parts.
template <class F>
double radial_quadrature(const Kernel& kernel, int pieces, F f) {
  const GaussLegendre<20> rule;
  std::vector<double> edges{0.0};
  for (const double b : kernel.breakpoints()) edges.push_back(b);
  edges.push_back(1.0);
  double sum = 0.0;
  for (std::size_t e = 0; e + 1 < edges.size(); ++e) {
    const double width = (edges[e + 1] - edges[e]) / pieces;
    for (int p = 0; p < pieces; ++p) {
      const double a = edges[e] + p * width;
      double piece = 0.0;
      for (std::size_t i = 0; i < rule.nodes.size(); ++i) piece += rule.weights[i] * f(a + 0.5 * width * (rule.nodes[i] + 1.0));
      sum += 0.5 * width * piece;
    }
  }
  return sum;
}

/// Sphere means of 1 − cos(x θ_1), evaluated without cancellation for small x.
double one_minus_sphere_mean_cos(int dimension, double x) {
  if (dimension == 1) {
    const double s = std::sin(0.5 * x);
    return 2.0 * s * s;
  }
  const double x2 = x * x;
  if (dimension == 2) {
    if (x < 0.1) return x2 / 4.0 * (1.0 - x2 / 16.0 * (1.0 - x2 / 36.0 * (1.0 - x2 / 64.0)));
    return 1.0 - std::cyl_bessel_j(0.0, x);
  }
  if (x < 0.1) return x2 / 6.0 * (1.0 - x2 / 20.0 * (1.0 - x2 / 42.0 * (1.0 - x2 / 72.0)));
  return 1.0 - std::sin(x) / x;
}

}  // namespace

double unit_ball_volume(int dimension) {
  require_dimension(dimension);
  return dimension == 1 ? 2.0 : dimension == 2 ? pi : 4.0 * pi / 3.0;
}

double unit_sphere_area(int dimension) {
  require_dimension(dimension);
  return dimension == 1 ? 2.0 : dimension == 2 ? 2.0 * pi : 4.0 * pi;
}

double constant_kernel(int dimension, double r) {
  const double c = static_cast<double>(dimension) / unit_ball_volume(dimension);
  return r >= 0.0 && r < 1.0 ? c : 0.0;
}

KernelKind parse_kernel_kind(const std::string& name) {
  if (name == "constant") return KernelKind::constant;
  if (name == "linear") return KernelKind::linear;
  if (name == "gaussian") return KernelKind::gaussian;
  if (name == "quintic") return KernelKind::quintic;
  if (name == "sign-changing") return KernelKind::sign_changing;
  throw ParameterError("unknown interaction kernel '" + name + "'; use constant, linear, gaussian, quintic or sign-changing");
}

std::string to_string(KernelKind kind) {
  switch (kind) {
    case KernelKind::constant:
      return "constant";
    case KernelKind::linear:
      return "linear";
    case KernelKind::gaussian:
      return "gaussian";
    case KernelKind::quintic:
      return "quintic";
    case KernelKind::sign_changing:
      return "sign-changing";
  }
  return "?";
}

Kernel::Kernel(KernelKind kind, int dimension, const KernelOptions& options)
    : kind_(kind), dimension_(dimension), options_(options), normalisation_(0.0) {
  require_dimension(dimension);
  validate_options(kind, dimension, options);
  normalisation_ = normalisation_constant(kind, dimension, options);
}

double Kernel::value(double r) const {
  require_radius(r);
  if (r >= 1.0) return 0.0;
  const double c = normalisation_;
  switch (kind_) {
    case KernelKind::constant:
      return c;
    case KernelKind::linear:
      return c * r * (1.0 - r);
    case KernelKind::gaussian: {
      const double t = r / options_.gaussian_width;
      return c * 2.0 * t * t * std::exp(-t * t);
    }
    case KernelKind::quintic:
      return -r * c * 3.0 * quintic_spline_derivative(3.0 * r);
    case KernelKind::sign_changing:
      return c * (1.0 - options_.sign_change_alpha * r * r);
  }
  return 0.0;
}

double Kernel::scaled_value(double r, double delta) const {
  require_delta(delta);
  require_radius(r);
  return value(r / delta) / integer_power(delta, dimension_);
}

bool Kernel::has_sph() const { return kind_ == KernelKind::gaussian || kind_ == KernelKind::quintic || kind_ == KernelKind::linear; }

namespace {

void require_sph(const Kernel& kernel) {
  if (!kernel.has_sph())
    throw ParameterError("the " + to_string(kernel.kind()) +
                         " kernel has no bounded SPH kernel W (−rW′ = ζ makes W logarithmic at r = 0); "
                         "use gaussian, quintic or linear");
}

}  // namespace

double Kernel::sph(double r) const {
  require_sph(*this);
  require_radius(r);
  if (r >= 1.0) return 0.0;
  const double c = normalisation_;
  switch (kind_) {
    case KernelKind::linear:
      return 0.5 * c * (1.0 - r) * (1.0 - r);
    case KernelKind::gaussian: {
      const double s2 = options_.gaussian_width * options_.gaussian_width;
      return c * (std::exp(-r * r / s2) - std::exp(-1.0 / s2));
    }
    case KernelKind::quintic:
      return c * quintic_spline(3.0 * r);
    default:
      return 0.0;
  }
}

double Kernel::sph_derivative(double r) const {
  require_sph(*this);
  require_radius(r);
  if (r >= 1.0) return 0.0;
  const double c = normalisation_;
  switch (kind_) {
    case KernelKind::linear:
      return -c * (1.0 - r);
    case KernelKind::gaussian: {
      const double s2 = options_.gaussian_width * options_.gaussian_width;
      return -c * 2.0 * r / s2 * std::exp(-r * r / s2);
    }
    case KernelKind::quintic:
      return c * 3.0 * quintic_spline_derivative(3.0 * r);
    default:
      return 0.0;
  }
}

double Kernel::scaled_sph(double r, double delta) const {
  require_delta(delta);
  require_radius(r);
  return sph(r / delta) / integer_power(delta, dimension_);
}

double Kernel::scaled_sph_derivative(double r, double delta) const {
  require_delta(delta);
  require_radius(r);
  return sph_derivative(r / delta) / integer_power(delta, dimension_ + 1);
}

std::vector<double> Kernel::breakpoints() const {
  if (kind_ == KernelKind::quintic) return {1.0 / 3.0, 2.0 / 3.0};
  return {};
}

Kernel make_kernel(const std::string& name, int dimension, const KernelOptions& options) {
  return Kernel(parse_kernel_kind(name), dimension, options);
}

double interaction_mass(const Kernel& kernel) {
  const int d = kernel.dimension();
  const double integral = radial_quadrature(kernel, 8, [&](double r) { return kernel.value(r) * integer_power(r, d - 1); });
  return unit_sphere_area(d) * integral;
}

double second_moment(const Kernel& kernel) {
  // Angular mean of θ_1² over S^{d−1} is 1/d.
  return interaction_mass(kernel) / static_cast<double>(kernel.dimension());
}

double fourier_symbol(const Kernel& kernel, double wavenumber) {
  if (!(wavenumber >= 0.0) || !std::isfinite(wavenumber))
    throw ParameterError("wavenumber must be finite and >= 0, got " + std::to_string(wavenumber));
  const int d = kernel.dimension();
  // About two 20-point panels per oscillation keeps the quadrature converged at large k.
  const int pieces = 8 + static_cast<int>(std::ceil(wavenumber / pi));
  const double integral = radial_quadrature(kernel, pieces, [&](double r) {
    const double a = one_minus_sphere_mean_cos(d, wavenumber * r);
    return kernel.value(r) * a / (d == 1 ? r * r : d == 2 ? r : 1.0);
  });
  return unit_sphere_area(d) * integral;
}

double sph_marginal(const Kernel& kernel, double t) {
  t = std::abs(t);
  if (t >= 1.0) return 0.0;
  const int d = kernel.dimension();
  if (d == 1) return kernel.sph(t);
  // Over |y| = ρ in R^{d−1}: W̄ = |S^{d−2}| ∫_0^{√(1−t²)} W(√(t² + ρ²)) ρ^{d−2} dρ; for d = 3 with
  // r² = t² + ρ²: 2π ∫_t^1 W(r) r dr; for d = 2: 2 ∫ W(√(t² + ρ²)) dρ (smooth in ρ). Pieces split
  // at the kernel's breakpoints keep Gauss exact on the polynomial pieces.
  const GaussLegendre<20> rule;
  auto integrate = [&rule](auto&& f, double a, double b) {
    double piece = 0.0;
    for (std::size_t i = 0; i < rule.nodes.size(); ++i) piece += rule.weights[i] * f(a + 0.5 * (b - a) * (rule.nodes[i] + 1.0));
    return 0.5 * (b - a) * piece;
  };
  std::vector<double> cuts{t};
  for (double b : kernel.breakpoints())
    if (b > t) cuts.push_back(b);
  cuts.push_back(1.0);
  double sum = 0.0;
  for (std::size_t k = 0; k + 1 < cuts.size(); ++k) {
    const double r0 = cuts[k], r1 = cuts[k + 1];
    if (d == 3) {
      sum += 2.0 * pi * integrate([&](double r) { return kernel.sph(r) * r; }, r0, r1);
    } else {
      const double p0 = std::sqrt(std::max(0.0, r0 * r0 - t * t)), p1 = std::sqrt(std::max(0.0, r1 * r1 - t * t));
      sum += 2.0 * integrate([&](double rho) { return kernel.sph(std::min(1.0, std::sqrt(t * t + rho * rho))); }, p0, p1);
    }
  }
  return sum;
}

}  // namespace nlgeo
