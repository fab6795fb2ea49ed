#pragma once
// Internal: candidate pin pairs for free-boundary LSCM (see lscm.hpp, LscmPins). Every candidate
// is defined by the geometry alone (3D distances, boundary arc length, edge-graph distances), so it
// does not depend on the vertex order or on a rigid motion of the mesh (up to exact ties).

#include <array>
#include <cstdint>
#include <vector>

#include "unfurl/flatten/lscm.hpp"
#include "unfurl/segment/mesh.hpp"

namespace unfurl::flatten::detail {

struct PinCandidate {
  LscmPins strategy;
  std::array<std::uint32_t, 2> pins;
};

/// The candidates of `strategies` (Best: all of them, in the order Farthest3d, Geodesic,
/// ArcHalfway, ArcHalfwayOther, CountHalfway, Rotated), duplicates of an earlier pair dropped,
/// with `loop` the mesh's longest boundary loop (boundaryLoops(mesh).front().vertices).
/// \throw TopologyError if the loop is empty; InvalidInputError if every boundary vertex is at
///        the same 3D position.
std::vector<PinCandidate> pinCandidates(const segment::Mesh& mesh, LscmPins strategy,
                                        const std::vector<std::uint32_t>& loop);

}  // namespace unfurl::flatten::detail
