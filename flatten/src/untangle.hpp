#pragma once
// Internal: convex-combination (Tutte) embeddings with uniform weights, the flip-free fallback of
// flatten --repair and the untangling pass of the mass-spring model.
//
// Tutte's theorem: with the boundary of a disk-like mesh fixed on a convex polygon and every other
// vertex at the average of its neighbours, no face flips (in exact arithmetic).

#include <cstdint>
#include <vector>

#include "unfurl/core/math.hpp"
#include "unfurl/segment/mesh.hpp"

namespace unfurl::flatten::detail {

/// Moves every vertex with free[v] != 0 to the average of its edge neighbours (one sparse SPD
/// solve); the others keep their uv. Every free vertex must be connected to a fixed one through
/// free vertices. \throw SolverError if the system is singular.
void tutteRelax(const segment::Mesh& mesh, std::vector<Vec2d>& uv, const std::vector<std::uint8_t>& free);

/// A disk-like mesh (one boundary loop, oriented): the boundary on a circle of the mesh's 3D area
/// (spaced by 3D arc length, counter-clockwise along the faces' orientation), the rest by
/// tutteRelax. \throw TopologyError without a boundary.
std::vector<Vec2d> tutteDisk(const segment::Mesh& mesh);

/// What untangle() did.
struct UntangleReport {
  std::size_t flippedBefore = 0, flippedAfter = 0;  ///< faces with signed uv area <= 0
  std::size_t movedVertices = 0;                    ///< re-embedded, summed over rounds
  int rounds = 0;                                   ///< re-embeddings run
  int rings = 0;                                    ///< neighbourhood size of the last round
};

/// Untangles folds locally: the faces with signed uv area <= 0, grown by `rings` vertex rings, are
/// re-embedded by tutteRelax with the region's rim fixed (mesh boundary vertices stay fixed too);
/// the rings double each round while faces stay flipped, up to maxRounds rounds. Deterministic.
UntangleReport untangle(const segment::Mesh& mesh, std::vector<Vec2d>& uv, int rings, int maxRounds);

}  // namespace unfurl::flatten::detail
