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

}  // namespace unfurl::segment
