#include <algorithm>
#include <cmath>
#include <cstdint>
#include <iomanip>
#include <numbers>
#include <sstream>
#include <unordered_map>
#include <utility>

#include <nlgeo/geometry/analytic_shapes.hpp>
#include <nlgeo/geometry/errors.hpp>

namespace nlgeo {
namespace {

constexpr double pi = std::numbers::pi;
const Vec3 e_x{1.0, 0.0, 0.0};

std::string str(double v) {
  std::ostringstream out;
  out << std::setprecision(12) << v;
  return out.str();
}

std::string str(const Vec3& v) { return "(" + str(v[0]) + ", " + str(v[1]) + ", " + str(v[2]) + ")"; }

void require_finite(const char* where, const char* what, double v) {
  if (!std::isfinite(v)) {
    throw ParameterError(std::string(where) + ": " + what + " = " + str(v) + " is not finite; pass a finite value in world units");
  }
}

void require_finite(const char* where, const char* what, const Vec3& v) {
  if (!all_finite(v)) {
    throw ParameterError(std::string(where) + ": " + what + " = " + str(v) + " is not finite; pass finite world coordinates");
  }
}

void require_positive(const char* where, const char* what, double v) {
  require_finite(where, what, v);
  if (!(v > 0.0)) {
    throw ParameterError(std::string(where) + ": " + what + " = " + str(v) + " must be > 0; pass a positive length in world units");
  }
}

/// Unit axis from a user direction of any non-zero length.
Vec3 unit_axis(const char* where, const Vec3& axis) {
  require_finite(where, "axis", axis);
  const double m = std::max({std::abs(axis[0]), std::abs(axis[1]), std::abs(axis[2])});
  if (!(m > 0.0)) {
    throw ParameterError(std::string(where) + ": axis = " + str(axis) + " is the zero vector; pass a non-zero direction, e.g. (0, 0, 1)");
  }
  const Vec3 w{axis[0] / m, axis[1] / m, axis[2] / m};
  return (1.0 / norm(w)) * w;
}

void check_query(const std::string& shape, const Vec3& x) {
  if (!all_finite(x)) {
    throw ParameterError(shape + " query: x = " + str(x) + " is not finite; query points must be finite world coordinates");
  }
}

/// v / |v|, or `fallback` when v == 0. Scaling by the largest component first keeps the result
/// unit length even for subnormal or huge components (where squaring would under/overflow).
Vec3 unit_or(const Vec3& v, const Vec3& fallback) {
  const double m = std::max({std::abs(v[0]), std::abs(v[1]), std::abs(v[2])});
  if (!(m > 0.0)) return fallback;
  const Vec3 w{v[0] / m, v[1] / m, v[2] / m};
  return (1.0 / norm(w)) * w;
}

/// (a, b) / |(a, b)|, or `fallback` when both are 0; same scaling as unit_or.
std::array<double, 2> unit_or(double a, double b, std::array<double, 2> fallback) {
  const double m = std::max(std::abs(a), std::abs(b));
  if (!(m > 0.0)) return fallback;
  const double wa = a / m, wb = b / m;
  const double len = std::sqrt(wa * wa + wb * wb);
  return {wa / len, wb / len};
}

/// A unit vector perpendicular to the unit vector a (Duff et al., JCGT 6(1), 2017): the fixed
/// radial direction used on the axis of solids of revolution.
Vec3 perpendicular(const Vec3& a) {
  const double sign = std::copysign(1.0, a[2]);
  const double k = -1.0 / (sign + a[2]);
  const double b = a[0] * a[1] * k;
  return {1.0 + sign * a[0] * a[0] * k, sign * b, -sign * a[0]};
}

/// Coordinates of x relative to an axis: axial t, radial distance ρ and the unit radial direction.
///
/// The radial part is expanded in a fixed orthonormal pair (u, w) perpendicular to the axis, so
/// e_ρ is perpendicular to the axis to rounding even when x is on the axis and the radial
/// components are pure rounding noise (where e_ρ = u).
struct AxialFrame {
  Vec3 center, axis, u, w;
  AxialFrame(const Vec3& c, const Vec3& a) : center(c), axis(a), u(perpendicular(a)), w(cross(a, u)) {}
};

struct AxialCoords {
  double t = 0.0;
  double rho = 0.0;
  Vec3 e_rho{1.0, 0.0, 0.0};
};

AxialCoords axial_coords(const Vec3& x, const AxialFrame& f) {
  const Vec3 v = x - f.center;
  const double alpha = dot(v, f.u), beta = dot(v, f.w);
  AxialCoords c;
  c.t = dot(v, f.axis);
  c.rho = std::hypot(alpha, beta);
  const auto [cu, cw] = unit_or(alpha, beta, {1.0, 0.0});
  c.e_rho = cu * f.u + cw * f.w;
  return c;
}

// ---------------------------------------------------------------------------------------------

class Interval final : public AnalyticShape {
 public:
  Interval(double a, double b) : a_(a), b_(b) {}
  int dimension() const override { return 1; }
  SurfacePoint query(const Vec3& x) const override {
    check_query(name(), x);
    const double left = a_ - x[0], right = x[0] - b_;
    SurfacePoint sp;
    sp.s = std::max(left, right);
    if (right >= left) {
      sp.normal = {1.0, 0.0, 0.0};
      sp.closest = {b_, x[1], x[2]};
    } else {
      sp.normal = {-1.0, 0.0, 0.0};
      sp.closest = {a_, x[1], x[2]};
    }
    return sp;
  }
  std::array<double, 2> principal_curvatures(const Vec3& x) const override {
    check_query(name(), x);
    return {0.0, 0.0};
  }
  double boundary_measure() const override { return 2.0; }
  double volume() const override { return b_ - a_; }
  BoundingBox bounds() const override { return {{a_, 0.0, 0.0}, {b_, 0.0, 0.0}}; }
  std::string name() const override { return "interval"; }
  bool convex() const override { return true; }

 private:
  double a_, b_;
};

class Disc final : public AnalyticShape {
 public:
  Disc(const Vec3& center, double radius) : c_(center), r_(radius) {}
  int dimension() const override { return 2; }
  SurfacePoint query(const Vec3& x) const override {
    check_query(name(), x);
    const double dx = x[0] - c_[0], dy = x[1] - c_[1];
    const auto [nx, ny] = unit_or(dx, dy, {1.0, 0.0});
    SurfacePoint sp;
    sp.s = std::hypot(dx, dy) - r_;
    sp.normal = {nx, ny, 0.0};
    sp.closest = {c_[0] + r_ * nx, c_[1] + r_ * ny, x[2]};
    return sp;
  }
  std::array<double, 2> principal_curvatures(const Vec3& x) const override {
    check_query(name(), x);
    return {1.0 / r_, 0.0};
  }
  double boundary_measure() const override { return 2.0 * pi * r_; }
  double volume() const override { return pi * r_ * r_; }
  BoundingBox bounds() const override { return {{c_[0] - r_, c_[1] - r_, 0.0}, {c_[0] + r_, c_[1] + r_, 0.0}}; }
  std::string name() const override { return "disc"; }
  bool convex() const override { return true; }

 private:
  Vec3 c_;
  double r_;
};

class Ball final : public AnalyticShape {
 public:
  Ball(const Vec3& center, double radius) : c_(center), r_(radius) {}
  int dimension() const override { return 3; }
  SurfacePoint query(const Vec3& x) const override {
    check_query(name(), x);
    const Vec3 v = x - c_;
    SurfacePoint sp;
    sp.normal = unit_or(v, e_x);
    sp.s = std::hypot(v[0], v[1], v[2]) - r_;
    sp.closest = c_ + r_ * sp.normal;
    return sp;
  }
  std::array<double, 2> principal_curvatures(const Vec3& x) const override {
    check_query(name(), x);
    return {1.0 / r_, 1.0 / r_};
  }
  double boundary_measure() const override { return 4.0 * pi * r_ * r_; }
  double volume() const override { return 4.0 / 3.0 * pi * r_ * r_ * r_; }
  BoundingBox bounds() const override { return {{c_[0] - r_, c_[1] - r_, c_[2] - r_}, {c_[0] + r_, c_[1] + r_, c_[2] + r_}}; }
  std::string name() const override { return "ball"; }
  bool convex() const override { return true; }

 private:
  Vec3 c_;
  double r_;
};

class Box final : public AnalyticShape {
 public:
  Box(const Vec3& lo, const Vec3& hi) : lo_(lo), hi_(hi) {}
  int dimension() const override { return 3; }
  SurfacePoint query(const Vec3& x) const override {
    check_query(name(), x);
    Vec3 q{};
    for (int k = 0; k < 3; ++k) q[k] = std::max(lo_[k] - x[k], x[k] - hi_[k]);
    SurfacePoint sp;
    if (q[0] <= 0.0 && q[1] <= 0.0 && q[2] <= 0.0) {
      // Inside or on Γ: the nearest face is the one of the largest (least negative) q.
      int k = 0;
      for (int j = 1; j < 3; ++j)
        if (q[j] > q[k]) k = j;
      sp.s = q[k];
      sp.closest = x;
      const bool upper = x[k] - hi_[k] >= lo_[k] - x[k];
      sp.normal[k] = upper ? 1.0 : -1.0;
      sp.closest[k] = upper ? hi_[k] : lo_[k];
    } else {
      // Outside: the closest point is the clamp of x onto the box (a face, edge or corner).
      for (int k = 0; k < 3; ++k) sp.closest[k] = std::clamp(x[k], lo_[k], hi_[k]);
      const Vec3 v = x - sp.closest;
      sp.s = std::hypot(v[0], v[1], v[2]);
      sp.normal = unit_or(v, e_x);
    }
    return sp;
  }
  std::array<double, 2> principal_curvatures(const Vec3& x) const override {
    check_query(name(), x);
    return {0.0, 0.0};
  }
  double boundary_measure() const override {
    const Vec3 e = hi_ - lo_;
    return 2.0 * (e[0] * e[1] + e[1] * e[2] + e[2] * e[0]);
  }
  double volume() const override {
    const Vec3 e = hi_ - lo_;
    return e[0] * e[1] * e[2];
  }
  BoundingBox bounds() const override { return {lo_, hi_}; }
  std::string name() const override { return "box"; }
  bool convex() const override { return true; }
  /// Faces 2k (x_k = min_k) and 2k + 1 (x_k = max_k), each a plane extended beyond its rectangle.
  int face_count() const override { return 6; }
  FaceSample face_query(int face, const Vec3& x) const override {
    check_query(name(), x);
    const int k = face / 2;
    const bool upper = face % 2 == 1;
    FaceSample f;
    f.s = upper ? x[k] - hi_[k] : lo_[k] - x[k];
    f.normal[k] = upper ? 1.0 : -1.0;
    f.closest = x;
    f.closest[k] = upper ? hi_[k] : lo_[k];
    double outside = 0.0;  // squared distance of the foot point from the rectangle
    for (int j = 0; j < 3; ++j) {
      if (j == k) continue;
      const double o = std::max({lo_[j] - x[j], x[j] - hi_[j], 0.0});
      outside += o * o;
    }
    f.distance = std::sqrt(f.s * f.s + outside);
    return f;
  }

 private:
  Vec3 lo_, hi_;
};

/// Distance to a solid of revolution = 2D distance in the meridian half-plane (ρ, t); for the
/// capped cylinder that is the distance to the rectangle [−r, r] × [−h, h].
class Cylinder final : public AnalyticShape {
 public:
  Cylinder(const Vec3& center, const Vec3& axis, double radius, double half_length)
      : c_(center), a_(axis), frame_(center, axis), r_(radius), h_(half_length) {}
  int dimension() const override { return 3; }

  SurfacePoint query(const Vec3& x) const override {
    check_query(name(), x);
    const Local l = local(x);
    SurfacePoint sp;
    sp.s = l.s;
    sp.normal = l.n_rho * l.ac.e_rho + (l.n_t * l.sign_t) * a_;
    sp.closest = c_ + (l.p_t * l.sign_t) * a_ + l.p_rho * l.ac.e_rho;
    return sp;
  }

  std::array<double, 2> principal_curvatures(const Vec3& x) const override {
    check_query(name(), x);
    const Local l = local(x);
    switch (l.part) {
      case Part::side:
        return {1.0 / r_, 0.0};
      case Part::rim:
        // Normal curvature of the rim circle in direction n; the across-rim Dirac is reported as 0.
        return {l.n_rho / r_, 0.0};
      case Part::cap:
        break;
    }
    return {0.0, 0.0};
  }
  double boundary_measure() const override { return 2.0 * pi * r_ * (2.0 * h_ + r_); }
  double volume() const override { return 2.0 * pi * r_ * r_ * h_; }
  BoundingBox bounds() const override {
    BoundingBox box;
    for (int k = 0; k < 3; ++k) {
      const double ext = h_ * std::abs(a_[k]) + r_ * std::sqrt(std::max(0.0, 1.0 - a_[k] * a_[k]));
      box.min[k] = c_[k] - ext;
      box.max[k] = c_[k] + ext;
    }
    return box;
  }
  std::string name() const override { return "cylinder"; }
  bool convex() const override { return true; }
  /// Face 0 is the side (the infinite cylinder ρ = r), 1 the cap t = +h, 2 the cap t = −h.
  int face_count() const override { return 3; }
  FaceSample face_query(int face, const Vec3& x) const override {
    check_query(name(), x);
    const AxialCoords ac = axial_coords(x, frame_);
    FaceSample f;
    if (face == 0) {
      f.s = ac.rho - r_;
      f.normal = ac.e_rho;
      f.closest = c_ + ac.t * a_ + r_ * ac.e_rho;
      f.distance = std::hypot(f.s, std::max(std::abs(ac.t) - h_, 0.0));
      return f;
    }
    const double sign = face == 1 ? 1.0 : -1.0;
    f.s = sign * ac.t - h_;
    f.normal = sign * a_;
    f.closest = c_ + (sign * h_) * a_ + ac.rho * ac.e_rho;
    f.distance = std::hypot(f.s, std::max(ac.rho - r_, 0.0));
    return f;
  }

 private:
  enum class Part { side, cap, rim };
  /// Everything in meridian coordinates; |t| is used throughout and sign_t restores the half.
  struct Local {
    AxialCoords ac;
    double sign_t = 1.0;
    double s = 0.0;
    double n_rho = 0.0, n_t = 0.0;  // normal in (e_ρ, sign_t · a)
    double p_rho = 0.0, p_t = 0.0;  // closest point in (e_ρ, sign_t · a)
    Part part = Part::side;
  };

  Local local(const Vec3& x) const {
    Local l;
    l.ac = axial_coords(x, frame_);
    l.sign_t = l.ac.t >= 0.0 ? 1.0 : -1.0;
    const double abs_t = std::abs(l.ac.t);
    const double q_rho = l.ac.rho - r_, q_t = abs_t - h_;
    if (q_rho > 0.0 || q_t > 0.0) {
      const double w_rho = std::max(q_rho, 0.0), w_t = std::max(q_t, 0.0);
      l.s = std::hypot(w_rho, w_t);
      const auto [n_rho, n_t] = unit_or(w_rho, w_t, {1.0, 0.0});
      l.n_rho = n_rho;
      l.n_t = n_t;
      l.p_rho = std::min(l.ac.rho, r_);
      l.p_t = std::min(abs_t, h_);
      l.part = (q_rho > 0.0 && q_t > 0.0) ? Part::rim : (q_rho > 0.0 ? Part::side : Part::cap);
    } else if (q_rho >= q_t) {
      l.s = q_rho;
      l.n_rho = 1.0;
      l.p_rho = r_;
      l.p_t = abs_t;
      l.part = Part::side;
    } else {
      l.s = q_t;
      l.n_t = 1.0;
      l.p_rho = l.ac.rho;
      l.p_t = h_;
      l.part = Part::cap;
    }
    return l;
  }

  Vec3 c_, a_;
  AxialFrame frame_;
  double r_, h_;
};

class Torus final : public AnalyticShape {
 public:
  Torus(const Vec3& center, const Vec3& axis, double major, double minor)
      : c_(center), a_(axis), frame_(center, axis), R_(major), r_(minor) {}
  int dimension() const override { return 3; }

  SurfacePoint query(const Vec3& x) const override {
    check_query(name(), x);
    const Local l = local(x);
    SurfacePoint sp;
    sp.s = l.s;
    sp.normal = l.cos_theta * l.ac.e_rho + l.sin_theta * a_;
    sp.closest = c_ + (R_ + r_ * l.cos_theta) * l.ac.e_rho + (r_ * l.sin_theta) * a_;
    return sp;
  }
  std::array<double, 2> principal_curvatures(const Vec3& x) const override {
    check_query(name(), x);
    const Local l = local(x);
    return {1.0 / r_, l.cos_theta / (R_ + r_ * l.cos_theta)};
  }
  double boundary_measure() const override { return 4.0 * pi * pi * R_ * r_; }
  double volume() const override { return 2.0 * pi * pi * R_ * r_ * r_; }
  BoundingBox bounds() const override {
    BoundingBox box;
    for (int k = 0; k < 3; ++k) {
      const double ext = R_ * std::sqrt(std::max(0.0, 1.0 - a_[k] * a_[k])) + r_;
      box.min[k] = c_[k] - ext;
      box.max[k] = c_[k] + ext;
    }
    return box;
  }
  std::string name() const override { return "torus"; }

 private:
  struct Local {
    AxialCoords ac;
    double s = 0.0;
    double cos_theta = 1.0, sin_theta = 0.0;
  };
  Local local(const Vec3& x) const {
    Local l;
    l.ac = axial_coords(x, frame_);
    const double w_rho = l.ac.rho - R_, w_t = l.ac.t;
    l.s = std::hypot(w_rho, w_t) - r_;
    const auto [c, s] = unit_or(w_rho, w_t, {1.0, 0.0});
    l.cos_theta = c;
    l.sin_theta = s;
    return l;
  }

  Vec3 c_, a_;
  AxialFrame frame_;
  double R_, r_;
};

void validate_torus(const char* where, const Vec3& center, double R, double r) {
  require_finite(where, "center", center);
  require_positive(where, "major_radius", R);
  require_positive(where, "minor_radius", r);
  if (!(r < R)) {
    throw ParameterError(std::string(where) + ": minor_radius = " + str(r) + " >= major_radius = " + str(R) +
                         " gives a horn or spindle torus; pass minor_radius < major_radius");
  }
}

void validate_box(const char* where, const Vec3& lo, const Vec3& hi) {
  require_finite(where, "min", lo);
  require_finite(where, "max", hi);
  for (int k = 0; k < 3; ++k) {
    if (!(hi[k] > lo[k])) {
      throw ParameterError(std::string(where) + ": max = " + str(hi) + " is not above min = " + str(lo) + " on axis " + std::to_string(k) +
                           "; pass max[k] > min[k] on every axis");
    }
  }
}

TriangleMesh single_region_mesh() {
  TriangleMesh mesh;
  mesh.region_names = {"surface"};
  return mesh;
}

}  // namespace

// ---------------------------------------------------------------------------------------------

namespace {

/// A 3D shape turned rigidly about a point: every query is mapped into the shape's own frame and
/// its vectors back.
class Rotated final : public AnalyticShape {
 public:
  Rotated(std::unique_ptr<AnalyticShape> shape, const std::array<Vec3, 3>& rows, const Vec3& center)
      : shape_(std::move(shape)), rows_(rows), c_(center) {}
  int dimension() const override { return 3; }
  SurfacePoint query(const Vec3& x) const override {
    SurfacePoint sp = shape_->query(to_local(x));
    sp.normal = to_world_vector(sp.normal);
    sp.closest = to_world(sp.closest);
    return sp;
  }
  std::array<double, 2> principal_curvatures(const Vec3& x) const override { return shape_->principal_curvatures(to_local(x)); }
  double boundary_measure() const override { return shape_->boundary_measure(); }
  double volume() const override { return shape_->volume(); }
  /// The box around the turned corners of the shape's own box: tight for a box.
  BoundingBox bounds() const override {
    const BoundingBox b = shape_->bounds();
    BoundingBox out{{1e300, 1e300, 1e300}, {-1e300, -1e300, -1e300}};
    for (int corner = 0; corner < 8; ++corner) {
      const Vec3 v{(corner & 1) ? b.max[0] : b.min[0], (corner & 2) ? b.max[1] : b.min[1], (corner & 4) ? b.max[2] : b.min[2]};
      const Vec3 w = to_world(v);
      for (int k = 0; k < 3; ++k) {
        out.min[k] = std::min(out.min[k], w[k]);
        out.max[k] = std::max(out.max[k], w[k]);
      }
    }
    return out;
  }
  std::string name() const override { return shape_->name(); }
  bool convex() const override { return shape_->convex(); }
  int face_count() const override { return shape_->face_count(); }
  FaceSample face_query(int face, const Vec3& x) const override {
    FaceSample f = shape_->face_query(face, to_local(x));
    f.normal = to_world_vector(f.normal);
    f.closest = to_world(f.closest);
    return f;
  }

 private:
  // World = c + Rᵀ (local − c); local = c + R (world − c), R given by its rows.
  Vec3 to_local(const Vec3& x) const {
    const Vec3 v = x - c_;
    return c_ + Vec3{dot(rows_[0], v), dot(rows_[1], v), dot(rows_[2], v)};
  }
  Vec3 to_world_vector(const Vec3& v) const { return v[0] * rows_[0] + v[1] * rows_[1] + v[2] * rows_[2]; }
  Vec3 to_world(const Vec3& x) const { return c_ + to_world_vector(x - c_); }

  std::unique_ptr<AnalyticShape> shape_;
  std::array<Vec3, 3> rows_;
  Vec3 c_;
};

}  // namespace

FaceSample DistanceField::face_query(int face, const Vec3&) const {
  throw ParameterError("face " + std::to_string(face) + " asked of a distance field that has no faces (face_count() = 0)");
}

void DistanceField::faces_near(const Vec3& x, double reach, std::vector<std::pair<int, FaceSample>>& out) const {
  for (int f = 0; f < face_count(); ++f) {
    const FaceSample q = face_query(f, x);
    if (q.distance <= reach) out.emplace_back(f, q);
  }
}

std::unique_ptr<AnalyticShape> make_rotated(std::unique_ptr<AnalyticShape> shape, Vec3 axis, double degrees, Vec3 center) {
  if (!shape || shape->dimension() != 3) throw ParameterError("make_rotated: only 3D shapes can be rotated");
  require_finite("make_rotated", "center", center);
  require_finite("make_rotated", "degrees", degrees);
  const Vec3 a = unit_axis("make_rotated", axis);
  // Rodrigues: the world → local map turns by −angle, so its rows are those of R(angle)ᵀ.
  const double th = degrees * pi / 180.0, c = std::cos(th), s = std::sin(th), v = 1.0 - c;
  const std::array<Vec3, 3> world_rows{Vec3{c + a[0] * a[0] * v, a[0] * a[1] * v - a[2] * s, a[0] * a[2] * v + a[1] * s},
                                       Vec3{a[1] * a[0] * v + a[2] * s, c + a[1] * a[1] * v, a[1] * a[2] * v - a[0] * s},
                                       Vec3{a[2] * a[0] * v - a[1] * s, a[2] * a[1] * v + a[0] * s, c + a[2] * a[2] * v}};
  std::array<Vec3, 3> local_rows{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) local_rows[static_cast<std::size_t>(i)][j] = world_rows[static_cast<std::size_t>(j)][i];
  return std::make_unique<Rotated>(std::move(shape), local_rows, center);
}

std::unique_ptr<AnalyticShape> make_interval(double a, double b) {
  require_finite("make_interval", "a", a);
  require_finite("make_interval", "b", b);
  if (!(b > a)) {
    throw ParameterError("make_interval: b = " + str(b) + " is not greater than a = " + str(a) +
                         "; pass the end points in increasing order with b > a");
  }
  return std::make_unique<Interval>(a, b);
}

std::unique_ptr<AnalyticShape> make_disc(Vec3 center, double radius) {
  require_finite("make_disc", "center", center);
  require_positive("make_disc", "radius", radius);
  if (center[2] != 0.0) {
    throw ParameterError("make_disc: center = " + str(center) + " has z != 0; 2D shapes live in the z = 0 plane, pass center[2] = 0");
  }
  return std::make_unique<Disc>(center, radius);
}

std::unique_ptr<AnalyticShape> make_ball(Vec3 center, double radius) {
  require_finite("make_ball", "center", center);
  require_positive("make_ball", "radius", radius);
  return std::make_unique<Ball>(center, radius);
}

std::unique_ptr<AnalyticShape> make_box(Vec3 min, Vec3 max) {
  validate_box("make_box", min, max);
  return std::make_unique<Box>(min, max);
}

std::unique_ptr<AnalyticShape> make_cylinder(Vec3 center, Vec3 axis, double radius, double half_length) {
  require_finite("make_cylinder", "center", center);
  const Vec3 a = unit_axis("make_cylinder", axis);
  require_positive("make_cylinder", "radius", radius);
  require_positive("make_cylinder", "half_length", half_length);
  return std::make_unique<Cylinder>(center, a, radius, half_length);
}

std::unique_ptr<AnalyticShape> make_torus(Vec3 center, Vec3 axis, double major_radius, double minor_radius) {
  const Vec3 a = unit_axis("make_torus", axis);
  validate_torus("make_torus", center, major_radius, minor_radius);
  return std::make_unique<Torus>(center, a, major_radius, minor_radius);
}

TriangleMesh tessellate_ball(Vec3 center, double radius, int subdivisions) {
  require_finite("tessellate_ball", "center", center);
  require_positive("tessellate_ball", "radius", radius);
  if (subdivisions < 0 || subdivisions > 10) {
    throw ParameterError("tessellate_ball: subdivisions = " + std::to_string(subdivisions) +
                         " is out of range; pass 0 <= subdivisions <= 10 (20 * 4^10 triangles at most)");
  }
  // Unit icosahedron; faces are oriented outward below rather than trusted from a table.
  const double phi = 0.5 * (1.0 + std::sqrt(5.0));
  std::vector<Vec3> unit = {{-1, phi, 0},  {1, phi, 0},  {-1, -phi, 0}, {1, -phi, 0}, {0, -1, phi},  {0, 1, phi},
                            {0, -1, -phi}, {0, 1, -phi}, {phi, 0, -1},  {phi, 0, 1},  {-phi, 0, -1}, {-phi, 0, 1}};
  for (Vec3& v : unit) v = unit_or(v, e_x);
  std::vector<std::array<int, 3>> faces = {{0, 11, 5},  {0, 5, 1},  {0, 1, 7},  {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
                                           {11, 10, 2}, {10, 7, 6}, {7, 1, 8},  {3, 9, 4},  {3, 4, 2},   {3, 2, 6}, {3, 6, 8},
                                           {3, 8, 9},   {4, 9, 5},  {2, 4, 11}, {6, 2, 10}, {8, 6, 7},   {9, 8, 1}};
  auto at = [&unit](int i) -> const Vec3& { return unit[static_cast<std::size_t>(i)]; };
  for (auto& f : faces) {
    if (dot(cross(at(f[1]) - at(f[0]), at(f[2]) - at(f[0])), at(f[0]) + at(f[1]) + at(f[2])) < 0.0) std::swap(f[1], f[2]);
  }
  // Each split keeps the orientation of its parent; shared edge midpoints keep the mesh closed.
  for (int level = 0; level < subdivisions; ++level) {
    std::unordered_map<std::uint64_t, int> midpoint_of;
    auto midpoint = [&](int i, int j) {
      const auto lo = static_cast<std::uint64_t>(std::min(i, j)), hi = static_cast<std::uint64_t>(std::max(i, j));
      const auto [it, inserted] = midpoint_of.emplace((lo << 32) | hi, static_cast<int>(unit.size()));
      if (inserted) unit.push_back(unit_or(at(i) + at(j), e_x));
      return it->second;
    };
    std::vector<std::array<int, 3>> finer;
    finer.reserve(4 * faces.size());
    for (const auto& f : faces) {
      const int m01 = midpoint(f[0], f[1]), m12 = midpoint(f[1], f[2]), m20 = midpoint(f[2], f[0]);
      finer.push_back({f[0], m01, m20});
      finer.push_back({f[1], m12, m01});
      finer.push_back({f[2], m20, m12});
      finer.push_back({m01, m12, m20});
    }
    faces = std::move(finer);
  }
  TriangleMesh mesh = single_region_mesh();
  mesh.vertices.reserve(unit.size());
  for (const Vec3& u : unit) mesh.vertices.push_back(center + radius * u);
  mesh.triangles = std::move(faces);
  mesh.triangle_region.assign(mesh.triangles.size(), 0);
  return mesh;
}

TriangleMesh tessellate_torus(Vec3 center, Vec3 axis, double R, double r, int n_major, int n_minor) {
  const Vec3 a = unit_axis("tessellate_torus", axis);
  validate_torus("tessellate_torus", center, R, r);
  if (n_major < 3 || n_minor < 3) {
    throw ParameterError("tessellate_torus: n_major = " + std::to_string(n_major) + ", n_minor = " + std::to_string(n_minor) +
                         "; pass at least 3 vertices per circle");
  }
  // (u, v, a) is right-handed, so the quad (φ_i, θ_j) → (φ_i+1, θ_j) → (φ_i+1, θ_j+1) is
  // counter-clockwise seen from outside: ∂X/∂φ × ∂X/∂θ points along the outward normal.
  const Vec3 u = perpendicular(a);
  const Vec3 v = cross(a, u);
  TriangleMesh mesh = single_region_mesh();
  mesh.vertices.reserve(static_cast<std::size_t>(n_major) * static_cast<std::size_t>(n_minor));
  for (int i = 0; i < n_major; ++i) {
    const double ph = 2.0 * pi * i / n_major;
    const Vec3 e_rho = std::cos(ph) * u + std::sin(ph) * v;
    for (int j = 0; j < n_minor; ++j) {
      const double th = 2.0 * pi * j / n_minor;
      mesh.vertices.push_back(center + (R + r * std::cos(th)) * e_rho + (r * std::sin(th)) * a);
    }
  }
  auto index = [n_major, n_minor](int i, int j) { return (i % n_major) * n_minor + (j % n_minor); };
  for (int i = 0; i < n_major; ++i) {
    for (int j = 0; j < n_minor; ++j) {
      const int v00 = index(i, j), v10 = index(i + 1, j), v11 = index(i + 1, j + 1), v01 = index(i, j + 1);
      mesh.triangles.push_back({v00, v10, v11});
      mesh.triangles.push_back({v00, v11, v01});
    }
  }
  mesh.triangle_region.assign(mesh.triangles.size(), 0);
  return mesh;
}

TriangleMesh tessellate_box(Vec3 min, Vec3 max) {
  validate_box("tessellate_box", min, max);
  TriangleMesh mesh = single_region_mesh();
  // Corner index = i + 2 j + 4 k picks min/max per axis.
  for (int c = 0; c < 8; ++c) mesh.vertices.push_back({(c & 1) ? max[0] : min[0], (c & 2) ? max[1] : min[1], (c & 4) ? max[2] : min[2]});
  for (int k = 0; k < 3; ++k) {
    const int bit_k = 1 << k, bit_u = 1 << ((k + 1) % 3), bit_v = 1 << ((k + 2) % 3);
    for (int side = 0; side < 2; ++side) {
      const int base = side ? bit_k : 0;
      // (e_u, e_v, e_k) is right-handed, so (0, u, u+v, v) is counter-clockwise about +e_k.
      std::array<int, 4> quad = {base, base | bit_u, base | bit_u | bit_v, base | bit_v};
      if (!side) std::swap(quad[1], quad[3]);
      mesh.triangles.push_back({quad[0], quad[1], quad[2]});
      mesh.triangles.push_back({quad[0], quad[2], quad[3]});
    }
  }
  mesh.triangle_region.assign(mesh.triangles.size(), 0);
  return mesh;
}

namespace {

// Turns every triangle when the mesh encloses negative volume, so that it faces outward.
TriangleMesh outward_single_region(TriangleMesh mesh) {
  if (signed_volume(mesh) < 0.0)
    for (auto& t : mesh.triangles) std::swap(t[1], t[2]);
  mesh.triangle_region.assign(mesh.triangles.size(), 0);
  mesh.region_names = {"surface"};
  return mesh;
}

void add_quad(TriangleMesh& mesh, int a, int b, int c, int d) {
  mesh.triangles.push_back({a, b, c});
  mesh.triangles.push_back({a, c, d});
}

}  // namespace

TriangleMesh tessellate_ellipsoid(const Vec3& center, const Vec3& semi_axes, int n) {
  if (n < 1) throw ParameterError("tessellate_ellipsoid: n = " + std::to_string(n) + "; pass n >= 1");
  for (double a : semi_axes)
    if (!(a > 0.0)) throw ParameterError("tessellate_ellipsoid: semi-axes must be positive and finite");
  // Equal-angle coordinates on the cube face, exactly ±1 at its edges so that faces weld.
  const auto g = [n](int i) {
    if (i == 0) return -1.0;
    if (i == n) return 1.0;
    return std::tan(0.25 * pi * (-1.0 + 2.0 * i / n));
  };
  TriangleMesh mesh;
  for (int axis = 0; axis < 3; ++axis) {
    for (double side : {-1.0, 1.0}) {
      const int first = static_cast<int>(mesh.vertices.size());
      for (int i = 0; i <= n; ++i) {
        for (int j = 0; j <= n; ++j) {
          Vec3 c{};
          c[static_cast<std::size_t>(axis)] = side;
          c[static_cast<std::size_t>((axis + 1) % 3)] = g(i);
          c[static_cast<std::size_t>((axis + 2) % 3)] = g(j);
          const Vec3 u = normalized(c);
          mesh.vertices.push_back({center[0] + semi_axes[0] * u[0], center[1] + semi_axes[1] * u[1], center[2] + semi_axes[2] * u[2]});
        }
      }
      for (int i = 0; i < n; ++i) {
        for (int j = 0; j < n; ++j) {
          const int a = first + i * (n + 1) + j;
          if (side > 0.0)
            add_quad(mesh, a, a + n + 1, a + n + 2, a + 1);
          else
            add_quad(mesh, a, a + 1, a + n + 2, a + n + 1);
        }
      }
    }
  }
  return outward_single_region(weld_identical_vertices(mesh));
}

TriangleMesh tessellate_cylinder(const Vec3& center, double radius, double half_length, int n) {
  if (n < 3) throw ParameterError("tessellate_cylinder: n = " + std::to_string(n) + "; pass at least 3 segments");
  if (!(radius > 0.0 && half_length > 0.0)) throw ParameterError("tessellate_cylinder: radius and half length must be positive");
  const int rings = std::max(1, static_cast<int>(std::lround(2.0 * half_length / (2.0 * pi * radius / n))));
  TriangleMesh mesh;
  for (int k = 0; k <= rings; ++k) {
    const double z = center[2] - half_length + 2.0 * half_length * k / rings;
    for (int i = 0; i < n; ++i) {
      const double a = 2.0 * pi * i / n;
      mesh.vertices.push_back({center[0] + radius * std::cos(a), center[1] + radius * std::sin(a), z});
    }
  }
  const auto id = [&](int k, int i) { return k * n + (i + n) % n; };
  for (int k = 0; k < rings; ++k)
    for (int i = 0; i < n; ++i) add_quad(mesh, id(k, i), id(k, i + 1), id(k + 1, i + 1), id(k + 1, i));
  const int bottom = static_cast<int>(mesh.vertices.size());
  mesh.vertices.push_back({center[0], center[1], center[2] - half_length});
  mesh.vertices.push_back({center[0], center[1], center[2] + half_length});
  for (int i = 0; i < n; ++i) {
    mesh.triangles.push_back({bottom, id(0, i + 1), id(0, i)});
    mesh.triangles.push_back({bottom + 1, id(rings, i), id(rings, i + 1)});
  }
  return outward_single_region(std::move(mesh));
}

}  // namespace nlgeo
