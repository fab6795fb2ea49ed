#pragma once
// Tutte / harmonic embedding of a disk: the boundary loop is fixed on a circle whose area equals
// the mesh's 3D area (boundary vertices spaced by 3D edge length), every interior vertex is the
// weighted mean of its neighbours. With positive weights the map is flip-free (Tutte 1963,
// Floater 2003: a convex combination map onto a convex polygon is a bijection), which makes it a
// flip-free start for the isometric solver (slim.hpp).
//  - Uniform: weight 1 per edge (Tutte's barycentric map).
//  - CotanClamped: the cotangent (harmonic) weights, (cot α + cot β) / 2, floored at
//    minWeightFraction × the mean edge weight so that all are positive (obtuse meshes have
//    negative cotangent weights, which may fold the map).

#include <cstddef>
#include <vector>

#include "unfurl/core/math.hpp"
#include "unfurl/core/progress.hpp"
#include "unfurl/segment/mesh.hpp"

namespace unfurl::flatten {

enum class TutteWeights { Uniform, CotanClamped };
/// "tutte-uniform", "tutte-cotan".
const char* tutteWeightsName(TutteWeights weights) noexcept;

struct TutteOptions {
  TutteWeights weights = TutteWeights::CotanClamped;
  /// CotanClamped: each edge weight is at least this fraction of the mean edge weight (> 0).
  double minWeightFraction = 1e-3;
  Progress progress;
};

struct TutteResult {
  std::vector<Vec2d> uv;  ///< per vertex, counter-clockwise boundary (unreferenced vertices: (0, 0))
  double radius = 0.0;    ///< of the boundary circle, sqrt(3D area / π)
  std::size_t boundaryVertices = 0;
  std::size_t clampedEdges = 0;  ///< CotanClamped: edges whose weight was raised to the floor
  double seconds = 0.0;
};

/// \pre a connected, consistently oriented, manifold triangle mesh without degenerate faces.
/// \throw TopologyError unless the mesh has exactly one boundary loop (fill holes first);
///        InvalidInputError for out-of-range indices or a zero area; SolverError if the
///        factorization fails; CancelledError.
TutteResult tutteMap(const segment::Mesh& mesh, const TutteOptions& options = {});

}  // namespace unfurl::flatten
