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

namespace {

/// Eigen-decomposition of a symmetric 3×3 matrix by cyclic Jacobi rotations: values ascending,
/// vectors[i] the unit eigenvector of values[i].
void symmetricEigen3(double a[3][3], double values[3], Vec3d vectors[3]) {
  double v[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  for (int sweep = 0; sweep < 50; ++sweep) {
    const double off = a[0][1] * a[0][1] + a[0][2] * a[0][2] + a[1][2] * a[1][2];
    if (off < 1e-30 * (a[0][0] * a[0][0] + a[1][1] * a[1][1] + a[2][2] * a[2][2]) || off == 0.0) break;
    for (int p = 0; p < 2; ++p) {
      for (int q = p + 1; q < 3; ++q) {
        if (a[p][q] == 0.0) continue;
        const double theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
        const double t = (theta >= 0 ? 1.0 : -1.0) / (std::abs(theta) + std::sqrt(theta * theta + 1.0));
        const double c = 1.0 / std::sqrt(t * t + 1.0), s = t * c;
        for (int k = 0; k < 3; ++k) {  // A ← Jᵀ A J
          const double akp = a[k][p], akq = a[k][q];
          a[k][p] = c * akp - s * akq;
          a[k][q] = s * akp + c * akq;
        }
        for (int k = 0; k < 3; ++k) {
          const double apk = a[p][k], aqk = a[q][k];
          a[p][k] = c * apk - s * aqk;
          a[q][k] = s * apk + c * aqk;
        }
        for (int k = 0; k < 3; ++k) {
          const double vkp = v[k][p], vkq = v[k][q];
          v[k][p] = c * vkp - s * vkq;
          v[k][q] = s * vkp + c * vkq;
        }
      }
    }
  }
  int order[3] = {0, 1, 2};
  for (int i = 0; i < 3; ++i) {
    for (int j = i + 1; j < 3; ++j) {
      if (a[order[j]][order[j]] < a[order[i]][order[i]]) std::swap(order[i], order[j]);
    }
  }
  for (int i = 0; i < 3; ++i) {
    values[i] = a[order[i]][order[i]];
    vectors[i] = {v[0][order[i]], v[1][order[i]], v[2][order[i]]};
  }
}

/// Per face: centroid, area and unit normal (the mean of the vertex normals when the mesh has them).
struct FaceSample {
  Vec3d centre, normal;
  double area = 0.0;
};

std::vector<FaceSample> faceSamples(const Mesh& mesh) {
  std::vector<FaceSample> out;
  out.reserve(mesh.faces.size());
  for (const Face& f : mesh.faces) {
    const Vec3d a = mesh.positions[f[0]], b = mesh.positions[f[1]], c = mesh.positions[f[2]];
    const Vec3d n = cross(b - a, c - a);
    const double len = std::sqrt(dot(n, n));
    if (!(len > 0.0) || !std::isfinite(len)) continue;
    Vec3d normal = n / len;
    if (mesh.hasNormals()) {
      const Vec3d m = mesh.normals[f[0]] + mesh.normals[f[1]] + mesh.normals[f[2]];
      const double ml = std::sqrt(dot(m, m));
      if (ml > 0.0 && std::isfinite(ml)) normal = m / ml;
    }
    out.push_back({(a + b + c) / 3.0, normal, 0.5 * len});
  }
  return out;
}

}  // namespace

AxisEstimate estimateScrollAxis(const Mesh& mesh) {
  const std::vector<FaceSample> faces = faceSamples(mesh);
  if (faces.empty()) throw InvalidInputError("scroll axis: the mesh has no non-degenerate face");
  double m[3][3] = {};
  for (const FaceSample& f : faces) {
    const double n[3] = {f.normal.x, f.normal.y, f.normal.z};
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) m[i][j] += f.area * n[i] * n[j];
    }
  }
  double values[3];
  Vec3d vectors[3];
  symmetricEigen3(m, values, vectors);
  AxisEstimate e;
  Vec3d d = vectors[0];
  // A stable sign: the axis points along the largest of its components' positive direction.
  const double big = std::abs(d.x) >= std::abs(d.y) && std::abs(d.x) >= std::abs(d.z) ? d.x
                     : std::abs(d.y) >= std::abs(d.z)                                 ? d.y
                                                                                      : d.z;
  if (big < 0.0) d = -d;
  e.axis.direction = d;
  e.flatness = values[1] > 1e-9 * values[2] ? values[0] / values[1] : 1.0;
  // The centre: least-squares meeting point of the normal lines, projected across the axis.
  const Vec3d e1 = vectors[1], e2 = vectors[2];
  double a11 = 0.0, a12 = 0.0, a22 = 0.0, b1 = 0.0, b2 = 0.0;
  Vec3d mean{};
  double total = 0.0;
  for (const FaceSample& f : faces) {
    const double qx = dot(f.centre, e1), qy = dot(f.centre, e2);
    double mx = dot(f.normal, e1), my = dot(f.normal, e2);
    const double ml = std::sqrt(mx * mx + my * my);
    mean += f.centre * f.area;
    total += f.area;
    if (!(ml > 1e-9)) continue;
    mx /= ml;
    my /= ml;
    const double p11 = 1.0 - mx * mx, p12 = -mx * my, p22 = 1.0 - my * my;  // I − m mᵀ
    a11 += f.area * p11;
    a12 += f.area * p12;
    a22 += f.area * p22;
    b1 += f.area * (p11 * qx + p12 * qy);
    b2 += f.area * (p12 * qx + p22 * qy);
  }
  mean = mean / total;
  const double det = a11 * a22 - a12 * a12, tr = a11 + a22;
  const bool centred = tr > 0.0 && det > 1e-6 * tr * tr;
  if (centred) {
    const double cx = (a22 * b1 - a12 * b2) / det, cy = (a11 * b2 - a12 * b1) / det;
    e.axis.point = e1 * cx + e2 * cy + d * dot(mean, d);
  } else {
    e.axis.point = mean;
  }
  e.reliable = centred && e.flatness < 0.1;
  return e;
}

double outwardFraction(const Mesh& mesh, const ScrollAxis& axis) {
  const std::vector<FaceSample> faces = faceSamples(mesh);
  const double dl = std::sqrt(dot(axis.direction, axis.direction));
  if (!(dl > 0.0) || !std::isfinite(dl)) throw InvalidInputError("scroll axis: the direction is zero or not finite");
  const Vec3d d = axis.direction / dl;
  double out = 0.0, total = 0.0;
  for (const FaceSample& f : faces) {
    Vec3d r = f.centre - axis.point;
    r = r - d * dot(r, d);  // from the axis, across it
    total += f.area;
    if (dot(f.normal, r) > 0.0) out += f.area;
  }
  return total > 0.0 ? out / total : 0.0;
}

}  // namespace unfurl::segment
