#pragma once
// Mesh cleanup. Each step is optional and reports what it did; the steps run in the order of the
// fields of CleanupOptions.

#include <cstddef>
#include <string>

#include "unfurl/core/progress.hpp"
#include "unfurl/segment/mesh.hpp"

namespace unfurl::segment {

struct CleanupOptions {
  bool weldVertices = true;              ///< merge vertices closer than weldTolerance
  double weldTolerance = 0.0;            ///< voxels; 0 merges identical positions only
  bool dropDegenerateFaces = true;       ///< repeated index or zero area (< 1e-12 × mean edge²)
  bool dropDuplicateFaces = true;        ///< same vertex set as an earlier face (first one kept)
  bool orientConsistently = true;        ///< flip faces so every manifold edge is traversed both ways
  bool keepLargestComponent = false;     ///< by face count (ties: larger area, then lower index)
  bool dropUnreferencedVertices = true;  ///< and compact the arrays
  Progress progress;
};

struct CleanupReport {
  std::size_t weldedVertices = 0;  ///< vertices merged into another
  std::size_t droppedDegenerateFaces = 0;
  std::size_t droppedDuplicateFaces = 0;
  std::size_t flippedFaces = 0;
  /// Components whose orientation could not be made consistent (Möbius-like or non-manifold).
  std::size_t nonOrientableComponents = 0;
  std::size_t droppedComponents = 0;
  std::size_t droppedComponentFaces = 0;
  std::size_t droppedUnreferencedVertices = 0;

  bool changedAnything() const noexcept;
  /// One line per step that changed something.
  std::string describe() const;
};

/// Cleans `mesh` in place (normals and uvs follow their vertices; welded vertices keep the
/// attributes of the lowest-index vertex of their group).
CleanupReport cleanup(Mesh& mesh, const CleanupOptions& options = {});

}  // namespace unfurl::segment
