#include "unfurl/segment/normals.hpp"

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "mesh_topology.hpp"
#include "unfurl/core/error.hpp"

namespace unfurl::segment {

namespace {

/// Vertices per parallel work unit of the smoothing (and per cancellation check).
constexpr std::size_t kSmoothingGrain = 1024;

/// Face normals, area- or angle-weighted, summed per vertex and normalized.
std::vector<Vec3d> accumulateFaceNormals(const Mesh& mesh, const std::vector<std::uint8_t>& flipped,
                                         NormalWeighting weighting) {
  std::vector<Vec3d> sum(mesh.positions.size());
  for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
    const Face& t = mesh.faces[f];
    if (topology::hasRepeatedIndex(t)) continue;
    const Vec3d p[3] = {mesh.positions[t[0]], mesh.positions[t[1]], mesh.positions[t[2]]};
    Vec3d n = cross(p[1] - p[0], p[2] - p[0]);  // |n| = 2 × area
    const double length = norm(n);
    if (!(length > 0.0) || !std::isfinite(length)) continue;
    if (!flipped.empty() && flipped[f]) n = -n;
    if (weighting == NormalWeighting::Area) {
      for (std::uint32_t v : t) sum[v] += n;
      continue;
    }
    const Vec3d unit = n / length;
    for (int c = 0; c < 3; ++c) {
      const Vec3d a = p[(c + 1) % 3] - p[c];
      const Vec3d b = p[(c + 2) % 3] - p[c];
      const double angle = std::atan2(norm(cross(a, b)), dot(a, b));  // stable also near 0 and π
      sum[t[c]] += unit * angle;
    }
  }
  for (Vec3d& n : sum) n = normalized(n);
  return sum;
}

/// Per-thread scratch of the smoothing search: visit stamps (no clearing between searches).
struct SearchScratch {
  std::vector<std::uint32_t> stamp;
  std::uint32_t current = 0;
  std::vector<std::uint32_t> queue;
};

/// Weighted mean of the normals of the vertices reachable from each vertex over mesh edges
/// without leaving the ball of radius r around it, weight (1 − d²/r²)².
std::vector<Vec3d> smoothNormals(const Mesh& mesh, const std::vector<Vec3d>& normals,
                                 const topology::VertexAdjacency& adjacency, double radius, const Progress& progress) {
  const std::size_t n = mesh.positions.size();
  const double radius2 = radius * radius;
  std::vector<Vec3d> smoothed(n);
  tbb::enumerable_thread_specific<SearchScratch> scratches;
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, kSmoothingGrain),
                    [&](const tbb::blocked_range<std::size_t>& r) {
                      progress.check();
                      SearchScratch& s = scratches.local();
                      if (s.stamp.size() != n) s.stamp.assign(n, 0);
                      for (std::size_t i = r.begin(); i != r.end(); ++i) {
                        if (normals[i] == Vec3d{}) continue;  // no non-degenerate face: stays zero
                        const Vec3d centre = mesh.positions[i];
                        ++s.current;
                        s.queue.clear();
                        s.queue.push_back(std::uint32_t(i));
                        s.stamp[i] = s.current;
                        Vec3d sum{};
                        for (std::size_t next = 0; next < s.queue.size(); ++next) {
                          const std::uint32_t v = s.queue[next];
                          const double ratio = squaredNorm(mesh.positions[v] - centre) / radius2;
                          const double weight = (1.0 - ratio) * (1.0 - ratio);
                          sum += normals[v] * weight;
                          for (std::uint32_t k = adjacency.first[v]; k < adjacency.first[v + 1]; ++k) {
                            const std::uint32_t w = adjacency.neighbours[k];
                            if (s.stamp[w] == s.current) continue;
                            s.stamp[w] = s.current;  // its distance to the centre does not depend on the path
                            if (squaredNorm(mesh.positions[w] - centre) <= radius2) s.queue.push_back(w);
                          }
                        }
                        const Vec3d unit = normalized(sum);
                        smoothed[i] = unit == Vec3d{} ? normals[i] : unit;  // opposite normals cancelling: keep own
                      }
                    });
  return smoothed;
}

}  // namespace

void computeVertexNormals(Mesh& mesh, const NormalOptions& options) {
  if (!std::isfinite(options.smoothingRadius) || options.smoothingRadius < 0.0) {
    throw InvalidInputError("normals: smoothing radius must be a finite number >= 0, got " +
                            std::to_string(options.smoothingRadius));
  }
  const std::size_t vertexCount = mesh.positions.size();
  topology::checkFaces(mesh.faces, vertexCount, "mesh");
  const Progress& progress = options.progress;
  progress.report(0.0, "vertex normals");

  const bool smoothing = options.smoothingRadius > 0.0;
  topology::EdgeTable edges;
  if (options.orientConsistently || smoothing) edges = topology::buildEdgeTable(mesh.faces, vertexCount);
  std::vector<std::uint8_t> flipped;
  if (options.orientConsistently) flipped = topology::orientFaces(mesh.faces, edges, true).flipped;
  progress.report(0.3, "vertex normals");

  std::vector<Vec3d> normals = accumulateFaceNormals(mesh, flipped, options.weighting);
  if (smoothing) {
    progress.report(0.4, "smooth normals");
    const topology::VertexAdjacency adjacency = topology::buildVertexAdjacency(edges, vertexCount);
    normals = smoothNormals(mesh, normals, adjacency, options.smoothingRadius, progress);
  }
  progress.report(1.0, "vertex normals");
  mesh.normals = std::move(normals);
}

}  // namespace unfurl::segment
