#pragma once
// Small topology queries the flatteners share (diagnostics.hpp has the full report).

#include <cstddef>
#include <cstdint>
#include <vector>

#include "unfurl/segment/mesh.hpp"

namespace unfurl::segment {

/// Connected components of the faces, joined through shared vertices. Returns their number; with
/// `faceLabels`, fills one label per face, numbered 0, 1, ... in order of each component's first face.
std::size_t faceComponents(const Mesh& mesh, std::vector<std::uint32_t>* faceLabels = nullptr);

/// How many faces use each face's edges: counts[3 f + k] for the edge from faces[f][k] to
/// faces[f][(k + 1) % 3], in either direction (1: a boundary edge, 2: an interior edge of a
/// manifold, more: non-manifold; saturates at 255; 0 for a repeated index). No sort: each vertex's
/// faces are listed once (a counting pass) and an edge's faces are those of its first vertex that
/// contain its second, checked in parallel. \throw InvalidInputError for a vertex index out of range.
std::vector<std::uint8_t> edgeFaceCounts(const Mesh& mesh);

/// Per vertex: 1 if it is used by a face and every edge around it has exactly two faces (so it is
/// neither on the boundary nor on a non-manifold edge), else 0.
std::vector<std::uint8_t> interiorVertexFlags(const Mesh& mesh);

/// Per vertex: the distance to the boundary along mesh edges (3D edge lengths; Dijkstra from every
/// vertex interiorVertexFlags calls not interior). 0 for boundary and unreferenced vertices, and
/// for every vertex of a component without boundary.
std::vector<double> boundaryDistances(const Mesh& mesh);

}  // namespace unfurl::segment
