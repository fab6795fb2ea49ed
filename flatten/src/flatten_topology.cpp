// What flatten() checks and prepares before it flattens (flatten_topology.hpp).

#include "flatten_topology.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <string>

#include "unfurl/core/error.hpp"
#include "unfurl/segment/topology.hpp"

namespace unfurl::flatten::detail {

std::vector<Component> splitComponents(const segment::Mesh& mesh) {
  std::vector<std::uint32_t> label;
  std::vector<Component> components(segment::faceComponents(mesh, &label));
  std::vector<std::int64_t> local(mesh.positions.size(), -1);  // vertex index within its component
  for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
    Component& c = components[label[f]];
    segment::Face face{};
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t v = mesh.faces[f][k];
      if (local[v] < 0) {
        local[v] = std::int64_t(c.vertices.size());
        c.vertices.push_back(v);
        c.mesh.positions.push_back(mesh.positions[v]);
      }
      face[k] = std::uint32_t(local[v]);
    }
    c.mesh.faces.push_back(face);
  }
  return components;
}

void checkTopology(const segment::MeshDiagnostics& d) {
  using segment::Verdict;
  if (d.verdict == Verdict::Empty) throw InvalidInputError("cannot flatten: the mesh has no faces");
  if (d.nonfiniteVertices > 0) {
    throw InvalidInputError("cannot flatten: " + std::to_string(d.nonfiniteVertices) + " vertices are not finite");
  }
  if (d.verdict == Verdict::NonManifold) {
    throw TopologyError("cannot flatten a non-manifold mesh: " + std::to_string(d.nonManifoldEdges) +
                        " non-manifold edges, " + std::to_string(d.nonManifoldVertices) +
                        " non-manifold vertices (split or clean it first)");
  }
  if (!d.orientable) {
    throw TopologyError("cannot flatten a non-orientable mesh (Möbius-like: no consistent face orientation exists)");
  }
  if (d.degenerateFaces > 0) {
    throw InvalidInputError("cannot flatten: " + std::to_string(d.degenerateFaces) +
                            " degenerate faces (zero area or repeated vertex); run cleanup first");
  }
  if (d.duplicateFaces > 0) {
    throw InvalidInputError("cannot flatten: " + std::to_string(d.duplicateFaces) +
                            " duplicate faces; run cleanup first");
  }
}

void checkComponentTopology(const segment::MeshDiagnostics& d, std::size_t index, std::size_t count) {
  const std::string which = count > 1 ? "component " + std::to_string(index) + " of the mesh" : "the mesh";
  if (d.boundaryLoops == 0) {
    throw TopologyError("cannot flatten: " + which + " is closed (genus " + std::to_string(d.genus) +
                        ", no boundary); cut it open first");
  }
  if (d.genus > 0) {
    throw TopologyError("cannot flatten: " + which + " has genus " + std::to_string(d.genus) + " (" +
                        std::to_string(d.boundaryLoops) + " boundary loops, Euler characteristic " +
                        std::to_string(d.eulerCharacteristic) + "); cut its handles first");
  }
}

std::vector<BoundaryLoop> boundaryLoops(const segment::Mesh& mesh) {
  constexpr std::uint32_t kNone = 0xffffffffu;
  const std::vector<std::uint8_t> edgeFaces = segment::edgeFaceCounts(mesh);
  std::vector<std::uint32_t> next(mesh.positions.size(), kNone);
  for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
    for (int k = 0; k < 3; ++k) {
      if (edgeFaces[3 * f + std::size_t(k)] == 1) next[mesh.faces[f][k]] = mesh.faces[f][(k + 1) % 3];
    }
  }
  std::vector<BoundaryLoop> loops;
  std::vector<std::uint8_t> seen(mesh.positions.size(), 0);
  for (std::size_t start = 0; start < next.size(); ++start) {
    if (next[start] == kNone || seen[start]) continue;
    BoundaryLoop loop;
    for (auto v = std::uint32_t(start); v != kNone && !seen[v]; v = next[v]) {
      seen[v] = 1;
      loop.vertices.push_back(v);
      if (next[v] != kNone) loop.length += norm(mesh.positions[next[v]] - mesh.positions[v]);
    }
    loops.push_back(std::move(loop));
  }
  std::stable_sort(loops.begin(), loops.end(), [](const auto& a, const auto& b) { return a.length > b.length; });
  return loops;
}

// A closed surface with a pinhole has no usable flattening: any planar map of area A whose
// boundary is as short as L needs L² ≥ 4πA (isoperimetric inequality), so L²/(4πA) ≪ 1 forces
// extreme distortion. Refuse it with the numbers instead of producing a crumpled map.
void checkNotNearlyClosed(const segment::Mesh& mesh, const BoundaryLoop& outer, double minRatio,
                          const std::string& which) {
  const double area = segment::totalArea(mesh);
  const double ratio = outer.length * outer.length / (4.0 * kPi * area);
  if (ratio < minRatio) {
    char text[400];
    std::snprintf(text, sizeof text,
                  "cannot flatten: %s is nearly closed: its longest boundary loop (%zu edges, length %.4g) is tiny "
                  "for its area %.4g (L²/(4πA) = %.3g < %.3g); cut it open first",
                  which.c_str(), outer.vertices.size(), outer.length, area, ratio, minRatio);
    throw TopologyError(text);
  }
}

// Fills every boundary loop but the outer one with a fan around a new vertex at the loop's
// centroid (Blender's "fill holes"): the hole's rim then gets interior-vertex constraints, so the
// flattened holes cannot overlap the rest. Returns how many vertices were added (appended last).
std::size_t fillHoles(segment::Mesh& mesh, const std::vector<BoundaryLoop>& loops) {
  const std::size_t before = mesh.positions.size();
  for (std::size_t l = 1; l < loops.size(); ++l) {
    Vec3d centroid;
    for (auto v : loops[l].vertices) centroid += mesh.positions[v];
    const auto center = std::uint32_t(mesh.positions.size());
    mesh.positions.push_back(centroid / double(loops[l].vertices.size()));
    const auto& ring = loops[l].vertices;
    for (std::size_t k = 0; k < ring.size(); ++k) {
      // The rim edge a → b belongs to a face; the fill face runs b → a.
      mesh.faces.push_back({ring[(k + 1) % ring.size()], ring[k], center});
    }
  }
  return mesh.positions.size() - before;
}

}  // namespace unfurl::flatten::detail
