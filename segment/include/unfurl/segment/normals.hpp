#pragma once
// Per-vertex normals.

#include "unfurl/core/progress.hpp"
#include "unfurl/segment/mesh.hpp"

namespace unfurl::segment {

enum class NormalWeighting {
  Area,   ///< face normals weighted by face area
  Angle,  ///< face normals weighted by the corner angle at the vertex (Thürmer & Wüthrich)
};

struct NormalOptions {
  NormalWeighting weighting = NormalWeighting::Angle;
  /// Faces are first given a consistent orientation per component (the mesh is not modified),
  /// so normals never flip across an inconsistently oriented edge. The orientation of each
  /// component follows the majority of its faces as stored.
  bool orientConsistently = true;
  /// If > 0, each normal is replaced by a weighted mean of the normals of vertices reachable
  /// over the mesh within this Euclidean radius (voxels), weight (1 − d²/r²)². Reaching over the
  /// mesh (not over space) keeps neighbouring scroll wraps apart.
  double smoothingRadius = 0.0;
  Progress progress;
};

/// Sets mesh.normals (unit length; zero for vertices without non-degenerate faces).
void computeVertexNormals(Mesh& mesh, const NormalOptions& options = {});

/// A scroll's axis: the line point + t · direction (direction unit length).
struct ScrollAxis {
  Vec3d point;
  Vec3d direction{0.0, 0.0, 1.0};
};

struct AxisEstimate {
  ScrollAxis axis;
  /// false when the segment is too flat to say where its axis is (the normals hardly turn about
  /// any direction, or the centre is ill-conditioned); the axis is then only a guess.
  bool reliable = false;
  /// Smallest over middle eigenvalue of Σ a n nᵀ: near 0 for a cylinder patch, near 1 for a sphere.
  double flatness = 0.0;
};

/// Estimates the axis of the scroll a segment lies on: its direction is the direction of least
/// variance of the area-weighted normals (a cylinder's normals all lie perpendicular to its axis),
/// its point the least-squares meeting point of the normal lines in the plane across the axis
/// (the centre of a cylinder fit). Uses the mesh's normals, or face normals when it has none.
/// \throw InvalidInputError if the mesh has no non-degenerate face.
AxisEstimate estimateScrollAxis(const Mesh& mesh);

/// Area-weighted fraction of the surface whose normal points away from the axis (outward).
double outwardFraction(const Mesh& mesh, const ScrollAxis& axis);

}  // namespace unfurl::segment
