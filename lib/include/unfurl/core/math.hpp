#pragma once
// Small value types for geometry. Plain aggregates; Eigen stays inside the modules that solve.

#include <array>
#include <cmath>
#include <cstdint>

namespace unfurl {

struct Vec2d {
  double x = 0.0, y = 0.0;

  constexpr Vec2d operator+(Vec2d o) const { return {x + o.x, y + o.y}; }
  constexpr Vec2d operator-(Vec2d o) const { return {x - o.x, y - o.y}; }
  constexpr Vec2d operator*(double s) const { return {x * s, y * s}; }
  constexpr Vec2d operator/(double s) const { return {x / s, y / s}; }
  constexpr Vec2d& operator+=(Vec2d o) {
    x += o.x;
    y += o.y;
    return *this;
  }
  constexpr Vec2d& operator-=(Vec2d o) {
    x -= o.x;
    y -= o.y;
    return *this;
  }
  constexpr bool operator==(const Vec2d&) const = default;
};

struct Vec3d {
  double x = 0.0, y = 0.0, z = 0.0;

  constexpr Vec3d operator+(Vec3d o) const { return {x + o.x, y + o.y, z + o.z}; }
  constexpr Vec3d operator-(Vec3d o) const { return {x - o.x, y - o.y, z - o.z}; }
  constexpr Vec3d operator-() const { return {-x, -y, -z}; }
  constexpr Vec3d operator*(double s) const { return {x * s, y * s, z * s}; }
  constexpr Vec3d operator/(double s) const { return {x / s, y / s, z / s}; }
  constexpr Vec3d& operator+=(Vec3d o) {
    x += o.x;
    y += o.y;
    z += o.z;
    return *this;
  }
  constexpr Vec3d& operator-=(Vec3d o) {
    x -= o.x;
    y -= o.y;
    z -= o.z;
    return *this;
  }
  constexpr Vec3d& operator*=(double s) {
    x *= s;
    y *= s;
    z *= s;
    return *this;
  }
  constexpr double operator[](int i) const { return i == 0 ? x : (i == 1 ? y : z); }
  constexpr bool operator==(const Vec3d&) const = default;
};

constexpr Vec3d operator*(double s, Vec3d v) { return v * s; }
constexpr Vec2d operator*(double s, Vec2d v) { return v * s; }

constexpr double dot(Vec2d a, Vec2d b) { return a.x * b.x + a.y * b.y; }
constexpr double dot(Vec3d a, Vec3d b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
/// z component of the 3D cross product: twice the signed area of (0, a, b).
constexpr double cross(Vec2d a, Vec2d b) { return a.x * b.y - a.y * b.x; }
constexpr Vec3d cross(Vec3d a, Vec3d b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
inline double norm(Vec2d a) { return std::sqrt(dot(a, a)); }
inline double norm(Vec3d a) { return std::sqrt(dot(a, a)); }
constexpr double squaredNorm(Vec3d a) { return dot(a, a); }
/// a / |a|, or the zero vector when |a| == 0.
inline Vec3d normalized(Vec3d a) {
  const double n = norm(a);
  return n > 0.0 ? a / n : Vec3d{};
}
inline bool isFinite(Vec3d a) { return std::isfinite(a.x) && std::isfinite(a.y) && std::isfinite(a.z); }
inline bool isFinite(Vec2d a) { return std::isfinite(a.x) && std::isfinite(a.y); }

/// Axis-aligned box; empty() until a point is added.
struct Box3d {
  Vec3d min{INFINITY, INFINITY, INFINITY};
  Vec3d max{-INFINITY, -INFINITY, -INFINITY};

  bool empty() const { return !(min.x <= max.x); }
  void add(Vec3d p) {
    min = {std::fmin(min.x, p.x), std::fmin(min.y, p.y), std::fmin(min.z, p.z)};
    max = {std::fmax(max.x, p.x), std::fmax(max.y, p.y), std::fmax(max.z, p.z)};
  }
  Vec3d extent() const { return empty() ? Vec3d{} : max - min; }
};

inline constexpr double kPi = 3.14159265358979323846;

/// Pearson correlation (normalized cross-correlation) of pairs (a, b), accumulated one pair at a
/// time. value() is 0 when either side is constant or nothing was added.
struct Correlation {
  double n = 0, sa = 0, sb = 0, saa = 0, sbb = 0, sab = 0;
  void add(double a, double b) {
    n += 1.0;
    sa += a;
    sb += b;
    saa += a * a;
    sbb += b * b;
    sab += a * b;
  }
  double value() const {
    if (n == 0) return 0.0;
    const double va = saa / n - (sa / n) * (sa / n), vb = sbb / n - (sb / n) * (sb / n);
    return va > 0 && vb > 0 ? (sab / n - (sa / n) * (sb / n)) / std::sqrt(va * vb) : 0.0;
  }
};

}  // namespace unfurl
