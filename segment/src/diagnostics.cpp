#include "unfurl/segment/diagnostics.hpp"

#include <algorithm>
#include <charconv>
#include <cstdint>
#include <functional>
#include <string>
#include <system_error>
#include <vector>

#include "mesh_topology.hpp"

namespace unfurl::segment {

namespace {

using topology::kNone;

/// Boundary loops: maximal sets of boundary edges connected through shared vertices. On a
/// manifold mesh each is one simple closed loop. Where several boundary edges meet at a vertex
/// (a bowtie, or the faces of a non-manifold edge) a walk along the boundary goes on through the
/// vertex, so loops touching there count as one, which is how the data table counts them
/// (cgal_pig.stl: 5 loops; gc_fan3.obj: 1 loop of 6 edges). The edges are taken undirected, so
/// inconsistently oriented faces do not break a loop.
struct BoundaryLoops {
  std::vector<std::size_t> lengths;         ///< in edges, in order of first edge
  std::vector<std::uint32_t> lowestVertex;  ///< per loop
};

BoundaryLoops findBoundaryLoops(const topology::EdgeTable& edges, std::size_t vertexCount) {
  topology::UnionFind sets(vertexCount);
  for (std::size_t e = 0; e < edges.size(); ++e) {
    if (edges.faceCount(e) == 1) sets.unite(edges.ends[e][0], edges.ends[e][1]);
  }
  std::vector<std::uint32_t> loopOfRoot(vertexCount, kNone);
  BoundaryLoops loops;
  for (std::size_t e = 0; e < edges.size(); ++e) {
    if (edges.faceCount(e) != 1) continue;
    const std::uint32_t root = sets.find(edges.ends[e][0]);
    if (loopOfRoot[root] == kNone) {
      loopOfRoot[root] = std::uint32_t(loops.lengths.size());
      loops.lengths.push_back(0);
      loops.lowestVertex.push_back(root);
    }
    ++loops.lengths[loopOfRoot[root]];
  }
  return loops;
}

void appendNumber(std::string& out, double value) {
  char buffer[32];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, value);
  out.append(buffer, result.ptr);
}

}  // namespace

const char* verdictName(Verdict verdict) noexcept {
  switch (verdict) {
    case Verdict::Empty: return "empty";
    case Verdict::Disk: return "disk";
    case Verdict::DiskWithHoles: return "disk_with_holes";
    case Verdict::Closed: return "closed";
    case Verdict::HigherGenus: return "higher_genus";
    case Verdict::SeveralComponents: return "several_components";
    case Verdict::NonManifold: return "non_manifold";
  }
  return "unknown";
}

MeshDiagnostics diagnose(const Mesh& mesh) {
  const std::vector<Face>& faces = mesh.faces;
  const std::size_t vertexCount = mesh.positions.size();
  topology::checkFaces(faces, vertexCount, "mesh");

  MeshDiagnostics d;
  d.storedVertices = vertexCount;
  d.faces = faces.size();
  for (const Vec3d& p : mesh.positions) d.nonfiniteVertices += !isFinite(p);

  const std::vector<std::uint8_t> referenced = topology::referencedVertices(faces, vertexCount);
  for (std::size_t v = 0; v < vertexCount; ++v) {
    if (!referenced[v]) continue;
    ++d.vertices;
    if (isFinite(mesh.positions[v])) d.bbox.add(mesh.positions[v]);
  }
  d.unreferencedVertices = vertexCount - d.vertices;
  if (faces.empty()) {
    d.verdict = Verdict::Empty;
    return d;
  }

  // Edges and their classification.
  const topology::EdgeTable edges = topology::buildEdgeTable(faces, vertexCount);
  d.edges = edges.size();
  d.eulerCharacteristic = std::int64_t(d.vertices) - std::int64_t(d.edges) + std::int64_t(d.faces);
  for (std::size_t e = 0; e < edges.size(); ++e) {
    const std::uint32_t n = edges.faceCount(e);
    d.boundaryEdges += n == 1;
    d.nonManifoldEdges += n > 2;
  }
  for (std::uint32_t h = 0; h < edges.mate.size(); ++h) {
    const std::uint32_t m = edges.mate[h];
    if (m != kNone && m > h && edges.forward[h] == edges.forward[m]) ++d.inconsistentEdges;
  }
  const std::vector<std::uint8_t> nonManifold = topology::nonManifoldVertices(faces, vertexCount, edges);
  for (std::uint8_t flag : nonManifold) d.nonManifoldVertices += flag;

  // Components, boundary loops, orientability and genus per component.
  const topology::Components components = topology::findComponents(faces, vertexCount);
  d.components = components.count;
  const BoundaryLoops loops = findBoundaryLoops(edges, vertexCount);
  d.boundaryLoops = loops.lengths.size();
  d.boundaryLoopLengths = loops.lengths;
  std::sort(d.boundaryLoopLengths.begin(), d.boundaryLoopLengths.end(), std::greater<>());

  const topology::Orientation orientation = topology::orientFaces(faces, edges, false);
  struct PerComponent {
    std::int64_t chi = 0;
    std::int64_t loops = 0;
    bool orientable = true;
  };
  std::vector<PerComponent> perComponent(components.count);
  for (std::size_t v = 0; v < vertexCount; ++v) {
    if (components.ofVertex[v] != kNone) ++perComponent[components.ofVertex[v]].chi;
  }
  for (const auto& [a, b] : edges.ends) --perComponent[components.ofVertex[a]].chi;
  for (std::size_t f = 0; f < faces.size(); ++f) {
    PerComponent& c = perComponent[components.ofFace(faces, f)];
    ++c.chi;
    if (orientation.patchContradiction[orientation.patchOf[f]]) c.orientable = false;
  }
  for (std::uint32_t v : loops.lowestVertex) ++perComponent[components.ofVertex[v]].loops;
  for (const PerComponent& c : perComponent) {
    // 2g (orientable) or k (cross-caps); only non-manifold pieces, where the formula means
    // nothing, can make it negative.
    const std::int64_t deficit = std::max<std::int64_t>(0, 2 - c.loops - c.chi);
    d.genus += c.orientable ? deficit / 2 : deficit;
    if (!c.orientable) d.orientable = false;
  }

  // Geometry.
  d.meanEdgeLength = topology::meanEdgeLength(mesh.positions, edges);
  for (std::size_t f = 0; f < faces.size(); ++f) {
    const double area = topology::triangleArea(mesh.positions, faces[f]);
    if (std::isfinite(area)) d.area += area;
  }
  for (std::uint8_t flag : topology::degenerateFaces(mesh.positions, faces, d.meanEdgeLength))
    d.degenerateFaces += flag;
  for (std::uint8_t flag : topology::duplicateFaces(faces, vertexCount)) d.duplicateFaces += flag;

  if (d.nonManifoldEdges > 0 || d.nonManifoldVertices > 0) {
    d.verdict = Verdict::NonManifold;
  } else if (d.components > 1) {
    d.verdict = Verdict::SeveralComponents;
  } else if (!d.orientable || d.genus > 0) {
    d.verdict = Verdict::HigherGenus;
  } else if (d.boundaryLoops == 0) {
    d.verdict = Verdict::Closed;
  } else if (d.boundaryLoops == 1) {
    d.verdict = Verdict::Disk;
  } else {
    d.verdict = Verdict::DiskWithHoles;
  }
  return d;
}

std::string describe(const MeshDiagnostics& d) {
  std::string out;
  const auto line = [&out](const std::string& text) {
    out += text;
    out += '\n';
  };
  const auto count = [](std::size_t n) { return std::to_string(n); };

  line("vertices: " + count(d.vertices) + " referenced of " + count(d.storedVertices) + " stored");
  line("faces: " + count(d.faces) + ", edges: " + count(d.edges));
  line("components: " + count(d.components));
  if (d.boundaryLoops == 0) {
    line("boundary loops: 0");
  } else {
    std::string text =
        "boundary loops: " + count(d.boundaryLoops) + " (longest " + count(d.boundaryLoopLengths.front()) + " edges";
    if (d.boundaryLoops > 1) text += ", shortest " + count(d.boundaryLoopLengths.back());
    line(text + ")");
  }
  line("euler characteristic: " + std::to_string(d.eulerCharacteristic));
  if (d.orientable) {
    line("genus: " + std::to_string(d.genus));
  } else {
    line("not orientable: " + std::to_string(d.genus) + (d.genus == 1 ? " cross-cap" : " cross-caps"));
  }
  if (d.nonManifoldEdges > 0) line("non-manifold edges: " + count(d.nonManifoldEdges) + " (more than two faces)");
  if (d.nonManifoldVertices > 0) line("non-manifold vertices: " + count(d.nonManifoldVertices));
  if (d.inconsistentEdges > 0) {
    line("inconsistently oriented edges: " + count(d.inconsistentEdges) + " (both faces run the same way)");
  }
  if (d.degenerateFaces > 0) line("degenerate faces: " + count(d.degenerateFaces));
  if (d.duplicateFaces > 0) line("duplicate faces: " + count(d.duplicateFaces));
  if (d.unreferencedVertices > 0) line("unreferenced vertices: " + count(d.unreferencedVertices));
  if (d.nonfiniteVertices > 0) line("non-finite vertices: " + count(d.nonfiniteVertices) + " (NaN or Inf)");
  if (!d.bbox.empty()) {
    std::string text = "bbox: [";
    for (int i = 0; i < 3; ++i) {
      if (i > 0) text += ", ";
      appendNumber(text, d.bbox.min[i]);
    }
    text += "] .. [";
    for (int i = 0; i < 3; ++i) {
      if (i > 0) text += ", ";
      appendNumber(text, d.bbox.max[i]);
    }
    line(text + "]");
  }
  std::string geometry = "area: ";
  appendNumber(geometry, d.area);
  geometry += ", mean edge length: ";
  appendNumber(geometry, d.meanEdgeLength);
  line(geometry);
  line(std::string("verdict: ") + verdictName(d.verdict));
  return out;
}

}  // namespace unfurl::segment
