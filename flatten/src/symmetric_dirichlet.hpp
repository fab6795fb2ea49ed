#pragma once
// Internal: what the two symmetric-Dirichlet solvers (isometric.cpp: the constant-proxy gradient
// iterations; slim.cpp: SLIM's reweighted local/global steps) share — the faces' frames and
// Jacobians, the per-face energy written to stay accurate near an isometry, its gradient and
// projected Hessian, the flip-free step bound and a sum over faces that gives the same bits on
// any number of threads (symmetric_dirichlet.cpp: the frames and the mesh's energy).
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <vector>

#include "unfurl/core/math.hpp"
#include "unfurl/segment/mesh.hpp"

namespace unfurl::flatten::detail {

/// A face's Jacobian (uv over its 3D frame).
struct Jacobian2 {
  double a, b, c, d;  ///< [[a, b], [c, d]]
};

/// A face's 3D triangle in a 2D frame of its plane (x0 = (0, 0), x1 = (l, 0), x2 = (x, y), y > 0):
/// the barycentric gradients g1, g2 (the rows of [x1 − x0, x2 − x0]⁻¹) and g0 = −g1 − g2.
struct FaceFrame {
  Vec2d g[3];   ///< barycentric gradients of the corners
  double area;  ///< 3D area (0: degenerate)
};

/// Every face's frame (TBB parallel); a degenerate face gets area 0 and zero gradients.
std::vector<FaceFrame> faceFrames(const segment::Mesh& mesh);

/// J = Σ_i U_i g_iᵀ for the corners' uv U_i.
inline Jacobian2 jacobian(const FaceFrame& fr, Vec2d u0, Vec2d u1, Vec2d u2) {
  const Vec2d e1 = u1 - u0, e2 = u2 - u0;
  const Vec2d g1 = fr.g[1], g2 = fr.g[2];
  return {e1.x * g1.x + e2.x * g2.x, e1.x * g1.y + e2.x * g2.y, e1.y * g1.x + e2.y * g2.x, e1.y * g1.y + e2.y * g2.y};
}

/// ‖J‖² + ‖J⁻¹‖² − 4 for det J > 0, written as a sum of non-negative terms so it stays accurate
/// near an isometry: (‖J‖² − 2 det)(1 + det⁻²) + 2 (det − 1)² / det, with
/// ‖J‖² − 2 det = (a − d)² + (b + c)².
inline double symmetricDirichletExcess(const Jacobian2& j) {
  const double det = j.a * j.d - j.b * j.c;
  const double conformal = (j.a - j.d) * (j.a - j.d) + (j.b + j.c) * (j.b + j.c);
  return conformal * (1.0 + 1.0 / (det * det)) + 2.0 * (det - 1.0) * (det - 1.0) / det;
}

/// ∂/∂J of ‖J‖² (1 + det⁻²): 2 J (1 + det⁻²) − 2 ‖J‖² det⁻³ cof J, cof J = [[d, −c], [−b, a]].
inline Jacobian2 symmetricDirichletGradient(const Jacobian2& j) {
  const double det = j.a * j.d - j.b * j.c;
  const double norm2 = j.a * j.a + j.b * j.b + j.c * j.c + j.d * j.d;
  const double s = 2.0 * (1.0 + 1.0 / (det * det)), w = 2.0 * norm2 / (det * det * det);
  return {s * j.a - w * j.d, s * j.b + w * j.c, s * j.c + w * j.b, s * j.d - w * j.a};
}

/// The Hessian of ‖J‖² (1 + det⁻²) with respect to (a, b, c, d), projected onto the positive
/// semidefinite matrices (negative eigenvalues set to 0: the projected-Newton model of Teran et al.
/// 2005). With s = ‖J‖², D = det J, ∇s = 2 (a, b, c, d), ∇D = (d, −c, −b, a) and ∇²D the constant
/// matrix with ∂²D/∂a∂d = 1, ∂²D/∂b∂c = −1:
///   ∇² = 2 (1 + D⁻²) I − 2 D⁻³ (∇s ∇Dᵀ + ∇D ∇sᵀ) + 6 s D⁻⁴ ∇D ∇Dᵀ − 2 s D⁻³ ∇²D.
/// `h` is row-major 4 × 4.
inline void symmetricDirichletHessianPsd(const Jacobian2& j, double h[16]) {
  const double x[4] = {j.a, j.b, j.c, j.d};
  const double det = j.a * j.d - j.b * j.c, s = j.a * j.a + j.b * j.b + j.c * j.c + j.d * j.d;
  const double gd[4] = {j.d, -j.c, -j.b, j.a};
  const double i2 = 1.0 / (det * det), i3 = i2 / det, i4 = i2 * i2;
  Eigen::Matrix4d m;
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) {
      m(r, c) = -2.0 * i3 * (2.0 * x[r] * gd[c] + gd[r] * 2.0 * x[c]) + 6.0 * s * i4 * gd[r] * gd[c];
    }
    m(r, r) += 2.0 * (1.0 + i2);
  }
  m(0, 3) -= 2.0 * s * i3;
  m(3, 0) -= 2.0 * s * i3;
  m(1, 2) += 2.0 * s * i3;
  m(2, 1) += 2.0 * s * i3;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> eig(m);
  const Eigen::Vector4d lambda = eig.eigenvalues().cwiseMax(0.0);
  const Eigen::Matrix4d p = eig.eigenvectors() * lambda.asDiagonal() * eig.eigenvectors().transpose();
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) h[4 * r + c] = p(r, c);
  }
}

/// Sums f(face) over faces: sums of `chunk` faces in parallel, combined in chunk order (the same
/// bits for any thread count).
template <typename F>
double deterministicSum(std::size_t faceCount, std::size_t chunk, const F& f) {
  const std::size_t chunks = (faceCount + chunk - 1) / chunk;
  std::vector<double> partial(chunks, 0.0);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, chunks, 1), [&](const tbb::blocked_range<std::size_t>& r) {
    for (std::size_t c = r.begin(); c != r.end(); ++c) {
      double s = 0.0;
      const std::size_t end = std::min(faceCount, (c + 1) * chunk);
      for (std::size_t i = c * chunk; i < end; ++i) s += f(i);
      partial[c] = s;
    }
  });
  double sum = 0.0;
  for (const double p : partial) sum += p;
  return sum;
}

/// Smallest positive root of a t² + b t + c (c > 0), +inf if none: where a face's signed area,
/// a quadratic in the step length, first reaches zero (the flip-free step bound).
inline double smallestPositiveRoot(double a, double b, double c) {
  constexpr double inf = std::numeric_limits<double>::infinity();
  if (a == 0.0) return b < 0.0 ? -c / b : inf;
  const double disc = b * b - 4.0 * a * c;
  if (disc < 0.0) return inf;
  const double s = std::sqrt(disc);
  // Stable roots: q = −(b + sign(b) s)/2, t1 = q / a, t2 = c / q.
  const double q = -0.5 * (b + (b >= 0.0 ? s : -s));
  double best = inf;
  if (q != 0.0) {
    const double t1 = q / a, t2 = c / q;
    if (t1 > 0.0) best = std::min(best, t1);
    if (t2 > 0.0) best = std::min(best, t2);
  }
  return best;
}

/// The largest t with every face's signed area positive along x + t dir (+inf if none vanishes):
/// the flip-free step bound, the minimum over faces of smallestPositiveRoot, taken over chunks of
/// `chunk` faces in parallel (a minimum: the same on any thread count).
inline double flipFreeStepBound(const std::vector<segment::Face>& faces, const std::vector<Vec2d>& x,
                                const std::vector<Vec2d>& dir, std::size_t chunk) {
  const std::size_t faceCount = faces.size(), chunks = (faceCount + chunk - 1) / chunk;
  std::vector<double> chunkBound(chunks, std::numeric_limits<double>::infinity());
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, chunks, 1), [&](const tbb::blocked_range<std::size_t>& r) {
    for (std::size_t c = r.begin(); c != r.end(); ++c) {
      double bound = std::numeric_limits<double>::infinity();
      const std::size_t end = std::min(faceCount, (c + 1) * chunk);
      for (std::size_t f = c * chunk; f < end; ++f) {
        const segment::Face& face = faces[f];
        const Vec2d e1 = x[face[1]] - x[face[0]], e2 = x[face[2]] - x[face[0]];
        const Vec2d d1 = dir[face[1]] - dir[face[0]], d2 = dir[face[2]] - dir[face[0]];
        bound = std::min(bound, smallestPositiveRoot(cross(d1, d2), cross(e1, d2) + cross(d1, e2), cross(e1, e2)));
      }
      chunkBound[c] = bound;
    }
  });
  return chunks ? *std::min_element(chunkBound.begin(), chunkBound.end()) : std::numeric_limits<double>::infinity();
}

}  // namespace unfurl::flatten::detail
