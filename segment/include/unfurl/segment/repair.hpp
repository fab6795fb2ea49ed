#pragma once
// Topology repair before flattening: turns a non-manifold, non-orientable, closed or
// higher-genus triangle mesh into one or more topological disks (possibly with holes) that every
// flattener accepts, and lists every change it made.
//
// Steps, in this order (each optional):
//  1. drop faces that cannot be flattened at all: a repeated vertex index, zero area (below
//     1e-12 × mean edge²), or the same vertex set as an earlier face;
//  2. non-manifold edges (more than two faces): drop the fewest faces that leave every edge with
//     at most two (greedy: the face on the most over-full edges first, ties to the higher index);
//  3. orient every component consistently (breadth-first over two-face edges, the majority of a
//     patch keeps its stored orientation); a non-orientable (Möbius-like) patch is cut along the
//     edges where the search meets itself with the wrong orientation, which makes it orientable;
//  4. split non-manifold vertices (run before step 3, so orientation sees manifold fans): a vertex whose faces form
//  several fans gets one copy per fan
//     beyond the first (also what cuts open the edges of step 3 and 5);
//  5. cut open, per component: a closed genus-0 surface along the shortest edge path between two
//     far vertices (two Dijkstra sweeps); a surface with handles along a cut graph (tree-cotree:
//     a shortest-path tree, a dual spanning tree over the other edges, the 2g leftover edges
//     closing the handle loops, dangling tree branches pruned), with each boundary loop filled
//     virtually so the cuts close the handles only; a nearly closed genus-0 surface (longest
//     boundary L with L²/(4πA) below minBoundaryRatio) along the shortest path from its boundary
//     to the vertex farthest from it.
// Every connected piece of the result stays its own chart. The repaired mesh keeps the input's
// vertices at their indices (unreferenced ones included) and appends the copies made by splits
// and cuts; vertexOrigin maps every vertex back.

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "unfurl/segment/mesh.hpp"

namespace unfurl::segment {

struct RepairOptions {
  bool dropDegenerateFaces = true;       ///< step 1: repeated index or zero area
  bool dropDuplicateFaces = true;        ///< step 1: same vertex set as an earlier face (first kept)
  bool fixNonManifoldEdges = true;       ///< step 2
  bool orient = true;                    ///< step 3 (with the cuts of non-orientable patches)
  bool splitNonManifoldVertices = true;  ///< step 4
  bool cutClosed = true;                 ///< step 5 for closed genus-0 components
  bool cutHandles = true;                ///< step 5 for components with genus > 0
  /// Step 5 for nearly closed components (see flatten's minBoundaryRatio); 0 disables.
  double minBoundaryRatio = 0.01;
};

/// Why edges were cut (RepairCut::reason).
enum class CutReason {
  NonOrientable,  ///< a Möbius-like patch, cut where its orientation contradicts itself
  Closed,         ///< a closed genus-0 component
  Handles,        ///< a component with genus > 0 (tree-cotree cut graph)
  NearlyClosed,   ///< a genus-0 component whose boundary is tiny for its area
};
/// "non_orientable", "closed", "handles", "nearly_closed".
const char* cutReasonName(CutReason reason) noexcept;

struct RepairCut {
  CutReason reason = CutReason::Closed;
  std::size_t genus = 0;  ///< of the component before the cut (Handles), else 0
  /// The cut edges, as pairs of input vertex indices.
  std::vector<std::array<std::uint32_t, 2>> edges;
  double length = 0.0;  ///< total 3D length of the cut edges
};

struct VertexSplit {
  std::uint32_t vertex = 0;  ///< input vertex
  std::size_t copies = 0;    ///< new vertices made for it (its fans − 1)
};

struct RepairResult {
  Mesh mesh;  ///< positions (input ones first, then the copies) and faces; normals/uvs follow
  std::vector<std::uint32_t> vertexOrigin;             ///< per repaired vertex: the input vertex it copies
  std::vector<std::uint32_t> faceOrigin;               ///< per repaired face: the input face it is
  std::vector<std::uint32_t> droppedDegenerateFaces;   ///< input face indices
  std::vector<std::uint32_t> droppedDuplicateFaces;    ///< input face indices
  std::vector<std::uint32_t> droppedNonManifoldFaces;  ///< input face indices (step 2)
  std::size_t nonManifoldEdges = 0;                    ///< before step 2
  std::vector<std::uint32_t> flippedFaces;             ///< input face indices reoriented
  std::vector<VertexSplit> splitVertices;              ///< step 4, non-manifold vertices of the input
  std::vector<RepairCut> cuts;                         ///< steps 3 and 5
  std::size_t addedVertices = 0;                       ///< copies appended (splits and cuts)
  std::size_t components = 0;                          ///< connected pieces (charts) of the result

  bool changed() const noexcept;
  /// One line per change ("split 1 non-manifold vertex: 4 (+1 copy)"), naming indices (the
  /// first few) and counts; empty when nothing changed.
  std::vector<std::string> describe() const;
};

/// Repairs a copy of `mesh`. Never throws for bad topology (that is what it repairs).
/// \throw InvalidInputError for face indices out of range or non-finite positions.
RepairResult repairMesh(const Mesh& mesh, const RepairOptions& options = {});

}  // namespace unfurl::segment
