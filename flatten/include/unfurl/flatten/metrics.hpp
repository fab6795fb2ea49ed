#pragma once
// Distortion metrics of a parameterization, exactly as docs/METRICS.md defines them:
// Sander et al. L2/L∞ stretch, the ABF angle error F(M) (two forms), Blender's area error E(M),
// flips, degenerates, angle errors and area-ratio percentiles, with per-face values.

#include <cstddef>
#include <vector>

#include "unfurl/core/math.hpp"
#include "unfurl/segment/mesh.hpp"

namespace unfurl::flatten {

struct MetricsOptions {
  bool perFace = true;  ///< fill the per-face arrays
};

struct DistortionMetrics {
  double scale = 1.0;                                      ///< factor applied to uv so Σ|A2| = Σ A3 before measuring
  double l2 = 0.0;                                         ///< L2(M); +inf if a degenerate face exists
  double linf = 0.0;                                       ///< L∞(M) = max Γ; +inf if a degenerate face exists
  double fDeg = 0.0;                                       ///< F(M) with w = 1, angles in degrees (the paper's tables)
  double fAbf = 0.0;                                       ///< F(M) with w = φ⁻², radians (ABF's energy / 3#T)
  double e = 0.0;                                          ///< E(M): mean Blender area error
  std::size_t flips = 0;                                   ///< faces with signed 2D area < 0
  std::size_t degenerate = 0;                              ///< |A2| < 1e-12 × mean |A2|
  double angleErrorMeanDeg = 0.0, angleErrorMaxDeg = 0.0;  ///< |α − β|, β the 3D angles
  double areaRatioP1 = 0.0, areaRatioP50 = 0.0, areaRatioP99 = 0.0;  ///< A2/A3 after scaling

  // Per face (when MetricsOptions::perFace): L2(T), Γ(T), E(T), mean |α − β| (degrees), A2/A3.
  std::vector<double> faceL2, faceLinf, faceAreaError, faceAngleErrorDeg, faceAreaRatio;
};

/// \throw InvalidInputError if uv.size() != vertex count, uv is non-finite, or the total area is 0.
DistortionMetrics computeMetrics(const segment::Mesh& mesh, const std::vector<Vec2d>& uv,
                                 const MetricsOptions& options = {});

/// Singular values (Γ ≥ γ) of the Jacobian of the affine map from a 2D triangle to a 3D triangle.
/// Γ = γ = +inf for a degenerate 2D triangle.
void stretchSingularValues(Vec3d q1, Vec3d q2, Vec3d q3, Vec2d p1, Vec2d p2, Vec2d p3, double& big, double& small);

}  // namespace unfurl::flatten
