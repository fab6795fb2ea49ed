#pragma once
// Test meshes and helpers the LSCM tests share (lscm_test.cpp, lscm_spectral_test.cpp).

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "test_support.hpp"
#include "unfurl/core/math.hpp"
#include "unfurl/segment/mesh.hpp"

namespace unfurl::test::lscm {

using unfurl::Vec2d;
using unfurl::Vec3d;
using unfurl::segment::Mesh;

/// Deterministic value in [-1, 1] from an integer.
inline double hashUnit(std::uint32_t k) {
  std::uint32_t h = k * 2654435761u;
  h ^= h >> 15;
  h *= 2246822519u;
  h ^= h >> 13;
  return double(h % 20001u) / 10000.0 - 1.0;
}

/// A planar grid whose interior vertices are moved in the plane (still a valid planar mesh).
inline Mesh jitteredGrid(int nx, int ny, double h, double jitter) {
  Mesh mesh = unfurl::test::makeGrid(nx, ny, h);
  for (int j = 1; j < ny; ++j) {
    for (int i = 1; i < nx; ++i) {
      const std::uint32_t k = std::uint32_t(j * (nx + 1) + i);
      mesh.positions[k].x += jitter * h * hashUnit(2 * k);
      mesh.positions[k].y += jitter * h * hashUnit(2 * k + 1);
    }
  }
  return mesh;
}

/// A cylinder patch: (θ, z) grid, faces counter-clockwise seen from outside. Every grid quad is a
/// planar rectangle, so the triangle mesh is exactly developable.
inline Mesh cylinderPatch(int nu, int nv, double radius, double angle, double height) {
  Mesh mesh = unfurl::test::makeGrid(nu, nv, 1.0);
  for (Vec3d& p : mesh.positions) {
    const double theta = 0.3 + angle * p.x / nu, z = height * p.y / nv;
    p = {radius * std::cos(theta), radius * std::sin(theta), z};
  }
  return mesh;
}

inline double uvExtent(const std::vector<Vec2d>& uv) {
  double lo = INFINITY, hi = -INFINITY;
  for (const Vec2d& p : uv) {
    lo = std::min({lo, p.x, p.y});
    hi = std::max({hi, p.x, p.y});
  }
  return hi - lo;
}

/// The mesh with its vertices renumbered (new index = perm[old]), its faces shuffled and each
/// face's corners rotated (orientation kept), then rotated about two axes and translated.
inline Mesh renumberedAndMoved(const Mesh& mesh, std::vector<std::uint32_t>& perm) {
  const std::size_t n = mesh.vertexCount();
  perm.resize(n);
  for (std::size_t v = 0; v < n; ++v) perm[v] = std::uint32_t(v);
  std::mt19937 random(11);
  std::shuffle(perm.begin(), perm.end(), random);
  Mesh out;
  out.positions.resize(n);
  const double c = std::cos(1.1), s = std::sin(1.1);
  for (std::size_t v = 0; v < n; ++v) {
    const Vec3d p = mesh.positions[v];
    Vec3d q{c * p.x - s * p.y, s * p.x + c * p.y, p.z};
    q = {q.x, c * q.y - s * q.z, s * q.y + c * q.z};
    out.positions[perm[v]] = q + Vec3d{37.0, -12.5, 250.0};
  }
  std::vector<std::size_t> order(mesh.faceCount());
  for (std::size_t f = 0; f < order.size(); ++f) order[f] = f;
  std::shuffle(order.begin(), order.end(), random);
  for (std::size_t k = 0; k < order.size(); ++k) {
    const auto& t = mesh.faces[order[k]];
    const int r = int(k % 3);
    out.faces.push_back({perm[t[r]], perm[t[(r + 1) % 3]], perm[t[(r + 2) % 3]]});
  }
  return out;
}

}  // namespace unfurl::test::lscm
