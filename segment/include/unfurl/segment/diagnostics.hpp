#pragma once
// Topology and geometry diagnostics of a mesh, and a verdict on whether it is a disk that can be
// flattened. Works on any index soup (non-manifold, inconsistently oriented, degenerate).

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "unfurl/core/math.hpp"
#include "unfurl/segment/mesh.hpp"

namespace unfurl::segment {

enum class Verdict {
  Empty,              ///< no faces
  Disk,               ///< one component, one boundary loop, genus 0: flattens as is
  DiskWithHoles,      ///< one component, genus 0, several boundary loops
  Closed,             ///< one component, no boundary, genus 0 (sphere)
  HigherGenus,        ///< one component with handles, or non-orientable (see `orientable`)
  SeveralComponents,  ///< more than one connected component
  NonManifold,        ///< non-manifold edges or vertices
};

/// "disk", "disk_with_holes", "closed", "higher_genus", "several_components", "non_manifold",
/// "empty" (the CLI's --json contract).
const char* verdictName(Verdict verdict) noexcept;

struct MeshDiagnostics {
  std::size_t vertices = 0;        ///< referenced vertices (as in the data table's V)
  std::size_t storedVertices = 0;  ///< all stored vertices
  std::size_t faces = 0;
  std::size_t edges = 0;       ///< unique undirected edges
  std::size_t components = 0;  ///< connected through shared vertices
  std::size_t boundaryLoops = 0;
  std::vector<std::size_t> boundaryLoopLengths;  ///< in edges, longest first
  std::int64_t eulerCharacteristic = 0;          ///< V - E + F over referenced vertices
  /// Orientable genus (from χ = 2 − 2g − b per component, summed), or for a non-orientable mesh
  /// the non-orientable genus (number of cross-caps, χ = 2 − k − b).
  std::int64_t genus = 0;
  bool orientable = true;               ///< a consistent orientation exists (manifold part)
  std::size_t nonManifoldEdges = 0;     ///< edges with more than two faces
  std::size_t nonManifoldVertices = 0;  ///< on a non-manifold edge, or whose faces form several fans
  std::size_t inconsistentEdges = 0;    ///< two-face edges traversed in the same direction by both
  std::size_t boundaryEdges = 0;        ///< edges with exactly one face
  std::size_t degenerateFaces = 0;      ///< repeated index or zero area (< 1e-12 × mean edge²)
  std::size_t duplicateFaces = 0;       ///< same vertex set as an earlier face
  std::size_t unreferencedVertices = 0;
  std::size_t nonfiniteVertices = 0;  ///< NaN or Inf coordinate
  Box3d bbox;                         ///< over referenced, finite vertices
  double area = 0.0;                  ///< total 3D area
  double meanEdgeLength = 0.0;
  Verdict verdict = Verdict::Empty;
};

/// Never throws for bad topology (that is what it reports); faces with indices out of range
/// throw InvalidInputError (run Mesh::validate first for a nicer message).
MeshDiagnostics diagnose(const Mesh& mesh);

/// One line per finding, for humans ("boundary loops: 3 (longest 120 edges)").
std::string describe(const MeshDiagnostics& diagnostics);

}  // namespace unfurl::segment
