#include <chrono>
#include <cmath>
#include <functional>
#include <numbers>
#include <random>

#include <nlgeo/geometry/analytic_shapes.hpp>
#include <nlgeo/geometry/curvature.hpp>
#include <nlgeo/geometry/errors.hpp>
#include <nlgeo/geometry/exact_distance.hpp>
#include <nlgeo/geometry/smooth_surface.hpp>
#include <nlgeo/geometry/surface_study.hpp>

namespace nlgeo {

namespace {

constexpr double kBand = 0.05;
const Vec3 kEllipsoid{1.0, 0.7, 0.5};

// What is known of one shape: its mesh at count n, the truth at x (s, n, p and, where the closest
// point is inside a smooth face, the mean curvature there), its volume and area, a sampling box.
struct Truth {
  std::function<TriangleMesh(int)> mesh;
  std::function<SurfacePoint(const Vec3&, double* mean)> at;  // *mean = NaN at edges
  double volume = 0.0, area = 0.0;
  Vec3 half_box{0.0, 0.0, 0.0};
};

// The ellipsoid's area by the midpoint rule in the polar angle and the (spectrally accurate)
// trapezoidal rule around the axis: 1e-8 relative with these counts.
double ellipsoid_area(const Vec3& e) {
  const int nt = 4000, np = 512;
  double sum = 0.0;
  for (int i = 0; i < nt; ++i) {
    const double t = std::numbers::pi * (i + 0.5) / nt, st = std::sin(t), ct = std::cos(t);
    for (int j = 0; j < np; ++j) {
      const double p = 2.0 * std::numbers::pi * j / np, sp = std::sin(p), cp = std::cos(p);
      const Vec3 rt{e[0] * ct * cp, e[1] * ct * sp, -e[2] * st}, rp{-e[0] * st * sp, e[1] * st * cp, 0.0};
      sum += norm(cross(rt, rp));
    }
  }
  return sum * (std::numbers::pi / nt) * (2.0 * std::numbers::pi / np);
}

Truth truth_of(const std::string& shape) {
  Truth t;
  const double pi = std::numbers::pi;
  if (shape == "ball" || shape == "ellipsoid") {
    const Vec3 e = shape == "ball" ? Vec3{1.0, 1.0, 1.0} : kEllipsoid;
    t.mesh = [e](int n) { return tessellate_ellipsoid({0.0, 0.0, 0.0}, e, n); };
    t.at = [e](const Vec3& x, double* mean) { return ellipsoid_truth(e, x, mean); };
    t.volume = 4.0 * pi / 3.0 * e[0] * e[1] * e[2];
    t.area = shape == "ball" ? 4.0 * pi : ellipsoid_area(e);
    t.half_box = {e[0] + 0.1, e[1] + 0.1, e[2] + 0.1};
  } else if (shape == "torus") {
    const double R = 1.0, r = 0.4;
    std::shared_ptr<AnalyticShape> torus = make_torus({0.0, 0.0, 0.0}, {0.0, 0.0, 1.0}, R, r);
    t.mesh = [=](int n) { return tessellate_torus({0.0, 0.0, 0.0}, {0.0, 0.0, 1.0}, R, r, 3 * n, n); };
    t.at = [=](const Vec3& x, double* mean) {
      const SurfacePoint q = torus->query(x);
      const double rho = std::hypot(q.closest[0], q.closest[1]);
      *mean = 0.5 * (1.0 / r + (rho - R) / (r * rho));
      return q;
    };
    t.volume = 2.0 * pi * pi * R * r * r;
    t.area = 4.0 * pi * pi * R * r;
    t.half_box = {R + r + 0.1, R + r + 0.1, r + 0.1};
  } else if (shape == "cylinder") {
    const double r = 0.5, L = 0.6;
    std::shared_ptr<AnalyticShape> cylinder = make_cylinder({0.0, 0.0, 0.0}, {0.0, 0.0, 1.0}, r, L);
    t.mesh = [=](int n) { return tessellate_cylinder({0.0, 0.0, 0.0}, r, L, 4 * n); };
    t.at = [=](const Vec3& x, double* mean) {
      const SurfacePoint q = cylinder->query(x);
      const double rho = std::hypot(q.closest[0], q.closest[1]);
      const bool side = std::abs(q.closest[2]) < L - 1e-9, cap = rho < r - 1e-9;
      *mean = side && !cap ? 0.5 / r : cap && !side ? 0.0 : std::nan("");
      return q;
    };
    t.volume = pi * r * r * 2.0 * L;
    t.area = 2.0 * pi * r * 2.0 * L + 2.0 * pi * r * r;
    t.half_box = {r + 0.1, r + 0.1, L + 0.1};
  } else {
    throw ParameterError("unknown surface study shape '" + shape + "'; use ball, ellipsoid, torus or cylinder");
  }
  return t;
}

double mean_edge(const TriangleMesh& mesh) {
  double sum = 0.0;
  for (const auto& tri : mesh.triangles)
    for (int k = 0; k < 3; ++k)
      sum += norm(mesh.vertices[static_cast<std::size_t>(tri[static_cast<std::size_t>(k)])] -
                  mesh.vertices[static_cast<std::size_t>(tri[static_cast<std::size_t>((k + 1) % 3)])]);
  return sum / (3.0 * static_cast<double>(mesh.triangles.size()));
}

// Accumulates one reading's errors over the samples.
struct Tally {
  double s_max = 0.0, s2 = 0.0, n_max = 0.0, h2 = 0.0;
  std::size_t count = 0, curved = 0;
  void add(const SurfacePoint& q, const SurfacePoint& truth, double mean, double mean_truth) {
    const double e = std::abs(q.s - truth.s);
    s_max = std::max(s_max, e);
    s2 += e * e;
    n_max = std::max(n_max, norm(q.normal - truth.normal));
    ++count;
    if (std::isnan(mean_truth)) return;
    h2 += (mean - mean_truth) * (mean - mean_truth);
    ++curved;
  }
  SurfaceErrors errors(double volume, double area) const {
    return {.s_max = s_max,
            .s_rms = std::sqrt(s2 / static_cast<double>(count)),
            .normal_max = n_max,
            .mean_curvature_rms = curved > 0 ? std::sqrt(h2 / static_cast<double>(curved)) : 0.0,
            .volume = volume,
            .area = area};
  }
};

double order(double before, double after, double edge_before, double edge_after) {
  return before > 0.0 && after > 0.0 ? std::log(before / after) / std::log(edge_before / edge_after) : 0.0;
}

void fill_orders(SurfaceErrors& e, const SurfaceErrors& prev, double edge_prev, double edge) {
  e.order_s = order(prev.s_max, e.s_max, edge_prev, edge);
  e.order_normal = order(prev.normal_max, e.normal_max, edge_prev, edge);
  e.order_curvature = order(prev.mean_curvature_rms, e.mean_curvature_rms, edge_prev, edge);
  e.order_volume = order(prev.volume, e.volume, edge_prev, edge);
}

SurfaceRecord measure(const std::string& shape, const Truth& truth, int n, std::size_t samples) {
  const auto t0 = std::chrono::steady_clock::now();
  const TriangleMesh mesh = truth.mesh(n);
  const ExactDistance exact(mesh);
  const SmoothSurface smooth(mesh, exact, 30.0);
  const VertexCurvature vertex = vertex_curvatures(mesh);
  std::mt19937_64 rng(20261218);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  Tally flat, curved;
  while (flat.count < samples) {
    const Vec3 x{truth.half_box[0] * unit(rng), truth.half_box[1] * unit(rng), truth.half_box[2] * unit(rng)};
    double mean_truth = 0.0;
    const SurfacePoint want = truth.at(x, &mean_truth);
    if (std::abs(want.s) >= kBand) continue;
    const SurfacePoint f = exact.query(x), s = smooth.query(x);
    const auto [u, v] = smooth.coordinates(s.triangle, s.closest);
    flat.add(f, want, curvature_at(mesh, vertex, f.triangle, f.closest).mean, mean_truth);
    curved.add(s, want, smooth.curvature(s.triangle, u, v).mean, mean_truth);
  }
  SurfaceRecord r;
  r.shape = shape, r.n = n, r.edge = mean_edge(mesh), r.triangles = mesh.triangles.size(), r.samples = samples;
  r.flat = flat.errors(std::abs(signed_volume(mesh) - truth.volume) / truth.volume, std::abs(surface_area(mesh) - truth.area) / truth.area);
  r.smooth = curved.errors(std::abs(smooth.volume() - truth.volume) / truth.volume, std::abs(smooth.area() - truth.area) / truth.area);
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace

SurfacePoint ellipsoid_truth(const Vec3& e, const Vec3& x, double* mean, double* gaussian) {
  // p_i = e_i² x_i / (t + e_i²) with Σ (p_i/e_i)² = 1; F(t) = Σ (e_i x_i/(t + e_i²))² − 1 falls
  // monotonically on t > −min e_i², and its root there is the closest point's multiplier.
  const double lo0 = -std::min({e[0] * e[0], e[1] * e[1], e[2] * e[2]});
  const auto F = [&](double t) {
    double sum = 0.0;
    for (int i = 0; i < 3; ++i)
      sum += std::pow(e[static_cast<std::size_t>(i)] * x[static_cast<std::size_t>(i)] /
                          (t + e[static_cast<std::size_t>(i)] * e[static_cast<std::size_t>(i)]),
                      2);
    return sum - 1.0;
  };
  double lo = lo0 * (1.0 - 1e-15), hi = std::max(1.0, norm(x)) * std::max({e[0], e[1], e[2]});
  for (int it = 0; it < 200 && hi - lo > 1e-16 * (std::abs(lo) + std::abs(hi)); ++it) {
    const double mid = 0.5 * (lo + hi);
    (F(mid) > 0.0 ? lo : hi) = mid;
  }
  const double t = 0.5 * (lo + hi);
  SurfacePoint q;
  Vec3 grad{};
  for (std::size_t i = 0; i < 3; ++i) {
    q.closest[i] = e[i] * e[i] * x[i] / (t + e[i] * e[i]);
    grad[i] = q.closest[i] / (e[i] * e[i]);
  }
  q.normal = normalized(grad);
  q.s = t < 0.0 ? -norm(x - q.closest) : norm(x - q.closest);
  const double abc2 = std::pow(e[0] * e[1] * e[2], 2), g = norm(grad);
  if (mean != nullptr) *mean = std::abs(squared_norm(q.closest) - squared_norm(e)) / (2.0 * abc2 * g * g * g);
  if (gaussian != nullptr) *gaussian = 1.0 / (abc2 * g * g * g * g);
  return q;
}

std::vector<SurfaceRecord> surface_study(const std::string& shape, const std::vector<int>& counts, std::size_t samples) {
  const Truth truth = truth_of(shape);
  std::vector<SurfaceRecord> out;
  for (int n : counts) {
    SurfaceRecord r = measure(shape, truth, n, samples);
    if (!out.empty()) {
      fill_orders(r.flat, out.back().flat, out.back().edge, r.edge);
      fill_orders(r.smooth, out.back().smooth, out.back().edge, r.edge);
    }
    out.push_back(r);
  }
  return out;
}

}  // namespace nlgeo
