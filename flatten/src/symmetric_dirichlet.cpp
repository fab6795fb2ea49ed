// The faces' frames for the symmetric-Dirichlet solvers and the mesh's symmetric Dirichlet energy
// (slim.hpp). The energy sums by fixed blocks of faces: the same bits on any number of threads.

#include "symmetric_dirichlet.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "unfurl/core/error.hpp"
#include "unfurl/flatten/slim.hpp"

namespace unfurl::flatten {
namespace {

constexpr std::size_t kChunk = 4096;  // faces per block of a sum (slim.cpp sums with the same)
constexpr double kInf = std::numeric_limits<double>::infinity();

}  // namespace

namespace detail {

std::vector<FaceFrame> faceFrames(const segment::Mesh& mesh) {
  const std::size_t faceCount = mesh.faceCount();
  std::vector<FaceFrame> frames(faceCount);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, faceCount, kChunk),
                    [&](const tbb::blocked_range<std::size_t>& r) {
                      for (std::size_t f = r.begin(); f != r.end(); ++f) {
                        const segment::Face& face = mesh.faces[f];
                        const Vec3d q0 = mesh.positions[face[0]];
                        const Vec3d a = mesh.positions[face[1]] - q0, b = mesh.positions[face[2]] - q0;
                        const double l = std::sqrt(dot(a, a));
                        const Vec3d n = cross(a, b);
                        const double twiceArea = std::sqrt(dot(n, n));
                        FaceFrame& fr = frames[f];
                        if (!(l > 0.0) || !(twiceArea > 0.0) || !std::isfinite(twiceArea)) {
                          fr = FaceFrame{{{0.0, 0.0}, {0.0, 0.0}, {0.0, 0.0}}, 0.0};
                          continue;
                        }
                        const double x = dot(a, b) / l, y = twiceArea / l;
                        fr.area = 0.5 * twiceArea;
                        fr.g[1] = {1.0 / l, -x / (l * y)};
                        fr.g[2] = {0.0, 1.0 / y};
                        fr.g[0] = Vec2d{0.0, 0.0} - fr.g[1] - fr.g[2];
                      }
                    });
  return frames;
}

}  // namespace detail

double symmetricDirichletEnergy(const segment::Mesh& mesh, const std::vector<Vec2d>& uv, double* optimalScale) {
  if (uv.size() != mesh.vertexCount()) {
    throw InvalidInputError("symmetricDirichletEnergy: " + std::to_string(uv.size()) + " uv for " +
                            std::to_string(mesh.vertexCount()) + " vertices");
  }
  const std::vector<detail::FaceFrame> frames = detail::faceFrames(mesh);
  const std::size_t faceCount = mesh.faceCount();
  const double totalArea = detail::deterministicSum(faceCount, kChunk, [&](std::size_t f) { return frames[f].area; });
  if (!(totalArea > 0.0)) return kInf;
  const auto jac = [&](std::size_t f) {
    const segment::Face& face = mesh.faces[f];
    return detail::jacobian(frames[f], uv[face[0]], uv[face[1]], uv[face[2]]);
  };
  const auto positive = [&](std::size_t f) {
    const segment::Face& face = mesh.faces[f];
    return cross(uv[face[1]] - uv[face[0]], uv[face[2]] - uv[face[0]]) > 0.0;
  };
  if (!optimalScale) {
    return detail::deterministicSum(faceCount, kChunk,
                                    [&](std::size_t f) {
                                      if (frames[f].area == 0.0) return 0.0;
                                      return positive(f) ? frames[f].area * detail::symmetricDirichletExcess(jac(f))
                                                         : kInf;
                                    }) /
           totalArea;
  }
  // Σ A ‖J‖² and Σ A ‖J⁻¹‖² (= Σ A ‖J‖² / det²); E(s) = (s² a + b / s² − 4 ΣA) / ΣA.
  const double a = detail::deterministicSum(faceCount, kChunk, [&](std::size_t f) {
    if (frames[f].area == 0.0) return 0.0;
    const detail::Jacobian2 j = jac(f);
    return positive(f) ? frames[f].area * (j.a * j.a + j.b * j.b + j.c * j.c + j.d * j.d) : kInf;
  });
  const double b = detail::deterministicSum(faceCount, kChunk, [&](std::size_t f) {
    if (frames[f].area == 0.0) return 0.0;
    const detail::Jacobian2 j = jac(f);
    const double det = j.a * j.d - j.b * j.c;
    return positive(f) ? frames[f].area * (j.a * j.a + j.b * j.b + j.c * j.c + j.d * j.d) / (det * det) : kInf;
  });
  if (!std::isfinite(a) || !std::isfinite(b) || !(a > 0.0)) {
    *optimalScale = 1.0;
    return kInf;
  }
  *optimalScale = std::pow(b / a, 0.25);
  return std::max(0.0, (2.0 * std::sqrt(a) * std::sqrt(b) - 4.0 * totalArea) / totalArea);
}

}  // namespace unfurl::flatten
