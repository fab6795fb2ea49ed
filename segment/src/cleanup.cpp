#include "unfurl/segment/cleanup.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "mesh_topology.hpp"
#include "unfurl/core/error.hpp"

namespace unfurl::segment {

namespace {

using topology::kNone;

/// Cells of the welding grid are clamped to this range so that huge coordinates over a tiny
/// tolerance cannot overflow; clamping is monotone, so points within the tolerance still land in
/// the same or adjacent cells (clamped cells only get fuller).
constexpr double kCellLimit = 4.0e18;
/// How often the welding loop looks for a cancel.
constexpr std::size_t kCellsPerCheck = 1 << 14;

std::string plural(std::size_t n, const char* one, const char* many) {
  return std::to_string(n) + " " + (n == 1 ? one : many);
}

bool lexicographicLess(const Vec3d& a, const Vec3d& b) {
  if (a.x != b.x) return a.x < b.x;
  if (a.y != b.y) return a.y < b.y;
  return a.z < b.z;
}

/// Representative per vertex: bit-identical (==) finite positions weld to their lowest index.
std::vector<std::uint32_t> weldExact(const std::vector<Vec3d>& positions) {
  const std::size_t n = positions.size();
  std::vector<std::uint32_t> representative(n);
  std::vector<std::uint32_t> order;
  order.reserve(n);
  for (std::uint32_t v = 0; v < n; ++v) {
    representative[v] = v;
    if (isFinite(positions[v])) order.push_back(v);
  }
  std::sort(order.begin(), order.end(), [&](std::uint32_t a, std::uint32_t b) {
    if (lexicographicLess(positions[a], positions[b])) return true;
    if (lexicographicLess(positions[b], positions[a])) return false;
    return a < b;
  });
  for (std::size_t i = 1; i < order.size(); ++i) {
    const std::uint32_t previous = order[i - 1], v = order[i];
    // Equal positions are sorted by index, so the group's first vertex is its lowest index.
    if (positions[previous] == positions[v]) representative[v] = representative[previous];
  }
  return representative;
}

/// Representative per vertex: finite vertices closer than or as close as `tolerance` are joined
/// (transitively, so chains of close points weld into one), each group to its lowest index.
/// Uses a uniform grid of cell size `tolerance`, stored as vertices sorted by cell.
std::vector<std::uint32_t> weldWithinTolerance(const std::vector<Vec3d>& positions, double tolerance,
                                               const Progress& progress) {
  using Cell = std::array<std::int64_t, 3>;
  const std::size_t n = positions.size();
  const double tolerance2 = tolerance * tolerance;
  const auto cellOf = [tolerance](const Vec3d& p) {
    Cell cell;
    for (int i = 0; i < 3; ++i)
      cell[i] = std::int64_t(std::clamp(std::floor(p[i] / tolerance), -kCellLimit, kCellLimit));
    return cell;
  };
  struct Entry {
    Cell cell;
    std::uint32_t vertex;
    bool operator<(const Entry& o) const { return cell != o.cell ? cell < o.cell : vertex < o.vertex; }
  };
  std::vector<Entry> entries;
  entries.reserve(n);
  for (std::uint32_t v = 0; v < n; ++v) {
    if (isFinite(positions[v])) entries.push_back({cellOf(positions[v]), v});
  }
  std::sort(entries.begin(), entries.end());
  progress.check();

  topology::UnionFind sets(n);
  const auto cellLess = [](const Entry& e, const Cell& c) { return e.cell < c; };
  std::size_t cellsDone = 0;
  for (std::size_t begin = 0; begin < entries.size();) {
    if (++cellsDone % kCellsPerCheck == 0) progress.check();
    const Cell cell = entries[begin].cell;
    std::size_t end = begin + 1;
    while (end < entries.size() && entries[end].cell == cell) ++end;
    // Neighbour cells (x + dx, y + dy, z - 1 .. z + 1) are contiguous in the sorted order. Pairs
    // are checked from both of their cells; unite() is idempotent.
    for (std::int64_t dx = -1; dx <= 1; ++dx) {
      for (std::int64_t dy = -1; dy <= 1; ++dy) {
        const Cell low{cell[0] + dx, cell[1] + dy, cell[2] - 1};
        const Cell high{cell[0] + dx, cell[1] + dy, cell[2] + 2};
        const auto first = std::lower_bound(entries.begin(), entries.end(), low, cellLess);
        const auto last = std::lower_bound(first, entries.end(), high, cellLess);
        for (auto other = first; other != last; ++other) {
          for (std::size_t i = begin; i < end; ++i) {
            const std::uint32_t a = entries[i].vertex, b = other->vertex;
            if (a != b && squaredNorm(positions[a] - positions[b]) <= tolerance2) sets.unite(a, b);
          }
        }
      }
    }
    begin = end;
  }
  std::vector<std::uint32_t> representative(n);
  for (std::uint32_t v = 0; v < n; ++v) representative[v] = sets.find(v);
  return representative;
}

/// Removes the faces whose flag is set, keeping the order of the others.
std::size_t eraseFlagged(std::vector<Face>& faces, const std::vector<std::uint8_t>& flags) {
  std::size_t kept = 0;
  for (std::size_t f = 0; f < faces.size(); ++f) {
    if (!flags[f]) faces[kept++] = faces[f];
  }
  const std::size_t dropped = faces.size() - kept;
  faces.resize(kept);
  return dropped;
}

double meanEdgeLength(const std::vector<Vec3d>& positions, const std::vector<Face>& faces) {
  return topology::meanEdgeLength(positions, topology::buildEdgeTable(faces, positions.size()));
}

}  // namespace

bool CleanupReport::changedAnything() const noexcept {
  return weldedVertices > 0 || droppedDegenerateFaces > 0 || droppedDuplicateFaces > 0 || flippedFaces > 0 ||
         droppedComponents > 0 || droppedUnreferencedVertices > 0;
}

std::string CleanupReport::describe() const {
  std::string out;
  const auto line = [&out](const std::string& text) {
    out += text;
    out += '\n';
  };
  if (weldedVertices > 0) line("welded " + plural(weldedVertices, "vertex", "vertices") + " into others");
  if (droppedDegenerateFaces > 0) {
    line("dropped " + plural(droppedDegenerateFaces, "degenerate face", "degenerate faces"));
  }
  if (droppedDuplicateFaces > 0) line("dropped " + plural(droppedDuplicateFaces, "duplicate face", "duplicate faces"));
  if (flippedFaces > 0) line("flipped " + plural(flippedFaces, "face", "faces") + " to a consistent orientation");
  if (nonOrientableComponents > 0) {
    line(plural(nonOrientableComponents, "component", "components") +
         " could not be oriented consistently (non-orientable or non-manifold)");
  }
  if (droppedComponents > 0) {
    line("dropped " + plural(droppedComponents, "smaller component", "smaller components") + " (" +
         plural(droppedComponentFaces, "face", "faces") + ")");
  }
  if (droppedUnreferencedVertices > 0) {
    line("dropped " + plural(droppedUnreferencedVertices, "unreferenced vertex", "unreferenced vertices"));
  }
  return out;
}

CleanupReport cleanup(Mesh& mesh, const CleanupOptions& options) {
  if (!std::isfinite(options.weldTolerance) || options.weldTolerance < 0.0) {
    throw InvalidInputError("cleanup: weld tolerance must be a finite number >= 0, got " +
                            std::to_string(options.weldTolerance));
  }
  mesh.validate("mesh");
  const std::size_t vertexCount = mesh.positions.size();
  topology::checkFaces(mesh.faces, vertexCount, "mesh");
  const Progress& progress = options.progress;
  CleanupReport report;

  // Every step works on a copy of the faces; the mesh changes only at the end, so a cancel
  // (CancelledError from progress) leaves it as it was.
  std::vector<Face> faces = mesh.faces;

  if (options.weldVertices) {
    progress.report(0.0, "weld vertices");
    const std::vector<std::uint32_t> representative =
        options.weldTolerance > 0.0 ? weldWithinTolerance(mesh.positions, options.weldTolerance, progress)
                                    : weldExact(mesh.positions);
    for (std::uint32_t v = 0; v < vertexCount; ++v) report.weldedVertices += representative[v] != v;
    for (Face& f : faces) {
      for (std::uint32_t& index : f) index = representative[index];
    }
  }

  if (options.dropDegenerateFaces) {
    progress.report(0.2, "drop degenerate faces");
    const double meanEdge = meanEdgeLength(mesh.positions, faces);
    report.droppedDegenerateFaces = eraseFlagged(faces, topology::degenerateFaces(mesh.positions, faces, meanEdge));
  }

  if (options.dropDuplicateFaces) {
    progress.report(0.35, "drop duplicate faces");
    report.droppedDuplicateFaces = eraseFlagged(faces, topology::duplicateFaces(faces, vertexCount));
  }

  if (options.orientConsistently) {
    progress.report(0.45, "orient faces");
    const topology::EdgeTable edges = topology::buildEdgeTable(faces, vertexCount);
    const topology::Orientation orientation = topology::orientFaces(faces, edges, true);
    const topology::Components components = topology::findComponents(faces, vertexCount);
    std::vector<std::uint8_t> troubled(components.count, 0);
    for (std::size_t f = 0; f < faces.size(); ++f) {
      if (orientation.patchContradiction[orientation.patchOf[f]]) troubled[components.ofFace(faces, f)] = 1;
      if (orientation.flipped[f]) {
        std::swap(faces[f][1], faces[f][2]);
        ++report.flippedFaces;
      }
    }
    for (std::size_t e = 0; e < edges.size(); ++e) {
      if (edges.faceCount(e) > 2) troubled[components.ofVertex[edges.ends[e][0]]] = 1;
    }
    for (std::uint8_t flag : troubled) report.nonOrientableComponents += flag;
  }

  if (options.keepLargestComponent && !faces.empty()) {
    progress.report(0.65, "keep the largest component");
    const topology::Components components = topology::findComponents(faces, vertexCount);
    struct Size {
      std::size_t faces = 0;
      double area = 0.0;
      std::size_t firstFace = kNone;
    };
    std::vector<Size> sizes(components.count);
    for (std::size_t f = 0; f < faces.size(); ++f) {
      Size& size = sizes[components.ofFace(faces, f)];
      if (size.faces++ == 0) size.firstFace = f;
      const double area = topology::triangleArea(mesh.positions, faces[f]);
      if (std::isfinite(area)) size.area += area;
    }
    std::size_t best = 0;
    for (std::size_t c = 1; c < sizes.size(); ++c) {
      const Size& a = sizes[c];
      const Size& b = sizes[best];
      if (a.faces != b.faces ? a.faces > b.faces : (a.area != b.area ? a.area > b.area : a.firstFace < b.firstFace)) {
        best = c;
      }
    }
    std::vector<std::uint8_t> drop(faces.size(), 0);
    for (std::size_t f = 0; f < faces.size(); ++f) drop[f] = components.ofFace(faces, f) != best;
    report.droppedComponents = components.count - 1;
    report.droppedComponentFaces = eraseFlagged(faces, drop);
  }

  std::vector<std::uint32_t> newIndex;
  std::size_t keptVertices = vertexCount;
  if (options.dropUnreferencedVertices) {
    progress.report(0.85, "drop unreferenced vertices");
    const std::vector<std::uint8_t> referenced = topology::referencedVertices(faces, vertexCount);
    newIndex.assign(vertexCount, kNone);
    keptVertices = 0;
    for (std::uint32_t v = 0; v < vertexCount; ++v) {
      if (referenced[v]) newIndex[v] = std::uint32_t(keptVertices++);
    }
    report.droppedUnreferencedVertices = vertexCount - keptVertices;
  }
  progress.report(1.0, "update the mesh");

  // Commit: the last point that can throw is an allocation before the first move.
  if (report.droppedUnreferencedVertices > 0) {
    std::vector<Vec3d> positions(keptVertices);
    std::vector<Vec3d> normals(mesh.hasNormals() ? keptVertices : 0);
    std::vector<Vec2d> uvs(mesh.hasUvs() ? keptVertices : 0);
    for (std::size_t v = 0; v < vertexCount; ++v) {
      const std::uint32_t to = newIndex[v];
      if (to == kNone) continue;
      positions[to] = mesh.positions[v];
      if (!normals.empty()) normals[to] = mesh.normals[v];
      if (!uvs.empty()) uvs[to] = mesh.uvs[v];
    }
    for (Face& f : faces) {
      for (std::uint32_t& index : f) index = newIndex[index];
    }
    mesh.positions = std::move(positions);
    mesh.normals = std::move(normals);
    mesh.uvs = std::move(uvs);
  }
  mesh.faces = std::move(faces);
  return report;
}

}  // namespace unfurl::segment
