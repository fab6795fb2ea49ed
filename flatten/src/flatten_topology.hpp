#pragma once
// Internal: what flatten() checks and prepares before it flattens (flatten.cpp): the mesh's
// connected components, the topology flattening needs (manifold, oriented, open, genus 0), the
// boundary loops, the "nearly closed" refusal and the filling of inner holes.

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "unfurl/segment/diagnostics.hpp"
#include "unfurl/segment/mesh.hpp"

namespace unfurl::flatten::detail {

/// One connected component (by faces) as its own mesh.
struct Component {
  segment::Mesh mesh;
  std::vector<std::uint32_t> vertices;  ///< component vertex → input vertex
};
std::vector<Component> splitComponents(const segment::Mesh& mesh);

/// \throw InvalidInputError (no faces, non-finite vertices, degenerate or duplicate faces),
/// TopologyError (non-manifold, non-orientable), each saying what to do.
void checkTopology(const segment::MeshDiagnostics& d);
/// \throw TopologyError for a closed or higher-genus component (`index` of `count` named).
void checkComponentTopology(const segment::MeshDiagnostics& d, std::size_t index, std::size_t count);

/// A boundary loop as a vertex cycle following the faces' orientation, and its 3D length.
struct BoundaryLoop {
  std::vector<std::uint32_t> vertices;
  double length = 0.0;
};
/// The boundary loops (edges of one face, followed along the faces' orientation), longest first
/// (3D length; equal lengths in order of their lowest vertex), each started at its lowest vertex.
/// Meant for a manifold, consistently oriented component; elsewhere a loop may be an open chain.
std::vector<BoundaryLoop> boundaryLoops(const segment::Mesh& mesh);

/// A closed surface with a pinhole has no usable flattening (L² ≥ 4πA for a boundary of length L
/// around area A): \throw TopologyError with the numbers when L²/(4πA) < minRatio.
void checkNotNearlyClosed(const segment::Mesh& mesh, const BoundaryLoop& outer, double minRatio,
                          const std::string& which);

/// Fills every loop but the outer one (loops[0]) with a fan around a new vertex at its centroid;
/// returns how many vertices were added (appended last).
std::size_t fillHoles(segment::Mesh& mesh, const std::vector<BoundaryLoop>& loops);

}  // namespace unfurl::flatten::detail
