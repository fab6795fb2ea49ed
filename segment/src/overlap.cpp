// Overlap between two segments: even barycentric sampling of one, Embree 3 point queries against
// a BVH of the other, closest points in double precision.

#include "unfurl/segment/overlap.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <cfloat>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <mutex>
#include <string>

#include "embree_scene.hpp"  // Embree, through the internal target
#include "mesh_topology.hpp"
#include "unfurl/core/error.hpp"

namespace unfurl::segment {
namespace {

/// Faces of the sampled segment per parallel work unit (and per cancellation check). The blocks
/// are fixed, so the output order and the floating-point sums do not depend on the threads.
constexpr std::size_t kFacesPerBlock = 256;
/// A sample whose closest point lies on the target's boundary counts only if its offset is along
/// the target face's normal within this (voxels); otherwise it lies beyond the target's edge.
constexpr double kBeyondBoundary = 1e-6;
/// Slack on the normal test so that parallel faces pass an angle of 0 despite rounding.
constexpr double kCosineSlack = 1e-12;
/// Coordinates beyond this (voxels) would overflow Embree's single-precision arithmetic.
constexpr double kMaxCoordinate = 1e18;
constexpr const char* kStage = "overlap";

using embree::DenormalsOff;

/// Where on a triangle its closest point to a query lies.
enum class Feature : std::uint8_t { Interior, Edge0, Edge1, Edge2, Vertex0, Vertex1, Vertex2 };

struct ClosestPoint {
  Vec3d point;
  std::array<double, 3> bary{};
  Feature feature = Feature::Interior;
};

/// Closest point of triangle (a, b, c) to p by Voronoi regions (Ericson, Real-Time Collision
/// Detection, 5.1.5). Edge k runs from corner k to corner k + 1. The triangle must not be degenerate.
ClosestPoint closestPointOnTriangle(const Vec3d& p, const Vec3d& a, const Vec3d& b, const Vec3d& c) {
  const Vec3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = dot(ab, ap), d2 = dot(ac, ap);
  if (d1 <= 0.0 && d2 <= 0.0) return {a, {1.0, 0.0, 0.0}, Feature::Vertex0};
  const Vec3d bp = p - b;
  const double d3 = dot(ab, bp), d4 = dot(ac, bp);
  if (d3 >= 0.0 && d4 <= d3) return {b, {0.0, 1.0, 0.0}, Feature::Vertex1};
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) {
    const double v = d1 / (d1 - d3);
    return {a + ab * v, {1.0 - v, v, 0.0}, Feature::Edge0};
  }
  const Vec3d cp = p - c;
  const double d5 = dot(ab, cp), d6 = dot(ac, cp);
  if (d6 >= 0.0 && d5 <= d6) return {c, {0.0, 0.0, 1.0}, Feature::Vertex2};
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) {
    const double w = d2 / (d2 - d6);
    return {a + ac * w, {1.0 - w, 0.0, w}, Feature::Edge2};
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0) {
    const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    return {b + (c - b) * w, {0.0, 1.0 - w, w}, Feature::Edge1};
  }
  const double denominator = 1.0 / (va + vb + vc);
  const double v = vb * denominator, w = vc * denominator;
  return {a + ab * v + ac * w, {1.0 - v - w, v, w}, Feature::Interior};
}

/// What the overlap needs of one segment: unit face normals (zero for degenerate faces), face
/// areas, lattice subdivisions, boundary edges and vertices.
struct Surface {
  const Mesh* mesh = nullptr;
  std::string name;
  std::vector<Vec3d> unitNormals;
  std::vector<double> areas;
  std::vector<std::uint32_t> subdivisions;   ///< n per face: n² samples
  std::vector<std::uint8_t> boundaryEdge;    ///< per half-edge 3f + k (corner k → k + 1)
  std::vector<std::uint8_t> boundaryVertex;  ///< per vertex
  double totalArea = 0.0;
  double samples = 0.0;  ///< Σ n², as a double: it is checked before it is trusted
  Box3d bounds;          ///< of the referenced vertices
};

Surface prepareSurface(const Mesh& mesh, const std::string& name, double spacing) {
  mesh.validate(name);
  topology::checkFaces(mesh.faces, mesh.vertexCount(), name);
  if (mesh.faceCount() == 0) throw InvalidInputError(name + ": the mesh has no faces");
  Surface s;
  s.mesh = &mesh;
  s.name = name;
  const std::size_t faceCount = mesh.faceCount();
  for (const Face& f : mesh.faces) {
    for (std::uint32_t v : f) {
      const Vec3d& p = mesh.positions[v];
      if (!isFinite(p) || std::fabs(p.x) > kMaxCoordinate || std::fabs(p.y) > kMaxCoordinate ||
          std::fabs(p.z) > kMaxCoordinate) {
        throw InvalidInputError(name + ": vertex " + std::to_string(v) +
                                " has a non-finite coordinate or one beyond ±1e18 voxels");
      }
      s.bounds.add(p);
    }
  }
  s.unitNormals.resize(faceCount);
  s.areas.resize(faceCount);
  s.subdivisions.resize(faceCount);
  bool anyArea = false;
  for (std::size_t f = 0; f < faceCount; ++f) {
    const Vec3d n = faceNormalVector(mesh, f);
    const double length = norm(n);
    if (!(length > 0.0) || !std::isfinite(length) || topology::hasRepeatedIndex(mesh.faces[f])) continue;
    anyArea = true;
    s.unitNormals[f] = n / length;
    s.areas[f] = 0.5 * length;
    s.totalArea += s.areas[f];
    const double subdivisions = std::max(1.0, std::ceil(std::sqrt(s.areas[f]) / spacing));
    s.samples += subdivisions * subdivisions;
    // Anything this large fails the sample-count check below; do not convert it.
    s.subdivisions[f] = subdivisions < 1e9 ? std::uint32_t(subdivisions) : 0;
  }
  if (!anyArea) throw InvalidInputError(name + ": no face has a non-zero area");

  const topology::EdgeTable edges = topology::buildEdgeTable(mesh.faces, mesh.vertexCount());
  s.boundaryEdge.assign(3 * faceCount, 0);
  s.boundaryVertex.assign(mesh.vertexCount(), 0);
  for (std::size_t h = 0; h < 3 * faceCount; ++h) {
    // No mate: a boundary edge (one face) or a non-manifold one (three or more).
    if (edges.mate[h] != topology::kNone) continue;
    const Face& f = mesh.faces[h / 3];
    const std::uint32_t from = f[h % 3], to = f[(h % 3 + 1) % 3];
    if (from == to) continue;
    s.boundaryEdge[h] = 1;
    s.boundaryVertex[from] = s.boundaryVertex[to] = 1;
  }
  return s;
}

using embree::Device;

/// A BVH of one surface. Vertices are stored relative to the centre of its bounds, which keeps
/// the single-precision rounding small; `margin` covers that rounding in every query radius.
class Bvh {
public:
  Bvh(Device& device, const Surface& surface, double tolerance, const Progress& progress) : m_progress(progress) {
    const Mesh& mesh = *surface.mesh;
    m_origin = (surface.bounds.min + surface.bounds.max) * 0.5;
    m_margin = 8.0 * FLT_EPSILON * (norm(surface.bounds.extent()) + tolerance) + 1e-30;
    m_scene = embree::newScene(device);
    // Unreferenced vertices were not checked; Embree never reads them, keep them finite anyway.
    embree::attachTriangles(device, m_scene.get(), mesh, m_origin, 0, surface.name, embree::NonFinite::Zero);
    embree::commitScene(device, m_scene.get(), m_progress, kStage, "Embree BVH of " + surface.name);
  }
  Bvh(const Bvh&) = delete;
  Bvh& operator=(const Bvh&) = delete;

  RTCScene scene() const noexcept { return m_scene.get(); }
  const Vec3d& origin() const noexcept { return m_origin; }
  double margin() const noexcept { return m_margin; }

private:
  Progress m_progress;
  embree::Scene m_scene;
  Vec3d m_origin;
  double m_margin = 0.0;
};

/// The state of one point query: the sample, the acceptance rules and the best face so far.
struct Query {
  const Surface* target = nullptr;
  Vec3d point;
  Vec3d normal;  ///< unit normal of the sample's face
  double minCosine = 1.0;
  bool ignoreOrientation = true;
  double margin = 0.0;
  double bestDistance2 = std::numeric_limits<double>::infinity();
  std::uint32_t bestFace = topology::kNone;
  ClosestPoint best;
};

bool onPointQuery(RTCPointQueryFunctionArguments* args) {
  auto* q = static_cast<Query*>(args->userPtr);
  const std::uint32_t f = args->primID;
  const Surface& target = *q->target;
  const Vec3d& n = target.unitNormals[f];
  if (n == Vec3d{}) return false;  // degenerate face
  double cosine = dot(q->normal, n);
  if (q->ignoreOrientation) cosine = std::fabs(cosine);
  if (cosine < q->minCosine) return false;
  const Mesh& mesh = *target.mesh;
  const Face& t = mesh.faces[f];
  const ClosestPoint c =
      closestPointOnTriangle(q->point, mesh.positions[t[0]], mesh.positions[t[1]], mesh.positions[t[2]]);
  const double d2 = squaredNorm(q->point - c.point);
  // Ties go to the lowest face index, so the answer does not depend on the traversal order.
  if (d2 > q->bestDistance2 || (d2 == q->bestDistance2 && f > q->bestFace)) return false;
  q->bestDistance2 = d2;
  q->bestFace = f;
  q->best = c;
  // Shrink the search, keeping the margin so that faces at the same distance are still visited.
  const float radius = float(std::sqrt(d2) + q->margin);
  if (radius < args->query->radius) {
    args->query->radius = radius;
    return true;
  }
  return false;
}

bool onBoundary(const Surface& s, std::uint32_t f, Feature feature) {
  const Face& t = s.mesh->faces[f];
  switch (feature) {
    case Feature::Interior: return false;
    case Feature::Edge0: return s.boundaryEdge[3 * std::size_t(f)] != 0;
    case Feature::Edge1: return s.boundaryEdge[3 * std::size_t(f) + 1] != 0;
    case Feature::Edge2: return s.boundaryEdge[3 * std::size_t(f) + 2] != 0;
    case Feature::Vertex0: return s.boundaryVertex[t[0]] != 0;
    case Feature::Vertex1: return s.boundaryVertex[t[1]] != 0;
    case Feature::Vertex2: return s.boundaryVertex[t[2]] != 0;
  }
  return false;
}

struct Rules {
  double tolerance = 0.0;
  double minCosine = 1.0;
  bool ignoreOrientation = true;
  bool offset = false;  ///< the offset sampling lattice (OverlapOptions::offsetLattice)
};

struct BlockResult {
  std::vector<Correspondence> correspondences;
  double area = 0.0;
  std::size_t samples = 0;
};

struct SideResult {
  std::vector<Correspondence> correspondences;
  double area = 0.0;
  std::size_t samples = 0;
};

/// Samples every face of `from` and matches each sample against `to`; keeps the correspondences
/// only when `keep`.
SideResult matchSide(const Surface& from, const Surface& to, const Bvh& bvh, const Rules& rules, bool keep,
                     const Progress& progress) {
  const Mesh& mesh = *from.mesh;
  const std::size_t faceCount = mesh.faceCount();
  const std::size_t blockCount = (faceCount + kFacesPerBlock - 1) / kFacesPerBlock;
  std::vector<BlockResult> blocks(blockCount);
  std::atomic<std::size_t> facesDone{0};
  progress.report(0.0, kStage);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, blockCount, 1), [&](const tbb::blocked_range<std::size_t>& r) {
    DenormalsOff denormals;
    for (std::size_t block = r.begin(); block != r.end(); ++block) {
      progress.check();
      BlockResult& out = blocks[block];
      const std::size_t begin = block * kFacesPerBlock, end = std::min(faceCount, begin + kFacesPerBlock);
      for (std::size_t f = begin; f < end; ++f) {
        const std::uint32_t n = from.subdivisions[f];
        if (n == 0 || from.unitNormals[f] == Vec3d{}) continue;
        const Face& t = mesh.faces[f];
        const Vec3d a = mesh.positions[t[0]], ab = mesh.positions[t[1]] - a, ac = mesh.positions[t[2]] - a;
        const double sampleArea = from.areas[f] / (double(n) * double(n));
        const double step = 1.0 / double(n);
        // Up triangles (i, j), i + j ≤ n − 1, centroid at ((i + 1/3), (j + 1/3)) / n; down
        // triangles i + j ≤ n − 2 at ((i + 2/3), (j + 2/3)) / n.
        for (std::uint32_t j = 0; j < n; ++j) {
          for (std::uint32_t i = 0; i + j < n; ++i) {
            for (int down = 0; down < 2; ++down) {
              if (down && i + j + 2 > n) break;
              // Centroids: up (1/3, 1/3), down (2/3, 2/3); the offset lattice is half-way from the
              // centroid to the corner (1, 0): up (2/3, 1/6), down (5/6, 1/3).
              const double cu = rules.offset ? (down ? 5.0 / 6.0 : 2.0 / 3.0) : (down ? 2.0 / 3.0 : 1.0 / 3.0);
              const double cv = rules.offset ? (down ? 1.0 / 3.0 : 1.0 / 6.0) : (down ? 2.0 / 3.0 : 1.0 / 3.0);
              const double u = (double(i) + cu) * step, v = (double(j) + cv) * step;
              ++out.samples;
              Query q;
              q.target = &to;
              q.point = a + ab * u + ac * v;
              q.normal = from.unitNormals[f];
              q.minCosine = rules.minCosine;
              q.ignoreOrientation = rules.ignoreOrientation;
              q.margin = bvh.margin();
              const Vec3d local = q.point - bvh.origin();
              RTCPointQuery query;
              query.x = float(local.x);
              query.y = float(local.y);
              query.z = float(local.z);
              query.time = 0.0f;
              query.radius = float(rules.tolerance + bvh.margin());
              if (!std::isfinite(query.x) || !std::isfinite(query.y) || !std::isfinite(query.z)) continue;
              RTCPointQueryContext context;
              rtcInitPointQueryContext(&context);
              rtcPointQuery(bvh.scene(), &query, &context, onPointQuery, &q);
              if (q.bestFace == topology::kNone) continue;
              const double distance = std::sqrt(q.bestDistance2);
              if (distance > rules.tolerance) continue;
              if (onBoundary(to, q.bestFace, q.best.feature)) {
                const Vec3d offset = q.point - q.best.point;
                const Vec3d& nb = to.unitNormals[q.bestFace];
                if (norm(offset - nb * dot(offset, nb)) > kBeyondBoundary) continue;  // past the edge of `to`
              }
              out.area += sampleArea;
              if (!keep) continue;
              Correspondence c;
              c.pointA = q.point;
              c.pointB = q.best.point;
              c.faceA = std::uint32_t(f);
              c.faceB = q.bestFace;
              c.baryA = {1.0 - u - v, u, v};
              c.baryB = q.best.bary;
              c.distance = distance;
              c.area = sampleArea;
              out.correspondences.push_back(c);
            }
          }
        }
      }
      const std::size_t done = facesDone.fetch_add(end - begin) + (end - begin);
      progress.report(double(done) / double(faceCount), kStage);
    }
  });
  SideResult result;
  std::size_t total = 0;
  for (const BlockResult& b : blocks) total += b.correspondences.size();
  result.correspondences.reserve(total);
  for (BlockResult& b : blocks) {
    result.area += b.area;
    result.samples += b.samples;
    result.correspondences.insert(result.correspondences.end(), b.correspondences.begin(), b.correspondences.end());
    std::vector<Correspondence>().swap(b.correspondences);
  }
  return result;
}

void checkOptions(const OverlapOptions& o) {
  if (!std::isfinite(o.tolerance) || o.tolerance < 0.0) {
    throw InvalidInputError("overlap: tolerance must be a finite number >= 0 voxels, got " +
                            std::to_string(o.tolerance));
  }
  if (!(o.maxNormalAngleDeg >= 0.0 && o.maxNormalAngleDeg <= 180.0)) {
    throw InvalidInputError("overlap: the normal angle must lie in [0, 180] degrees, got " +
                            std::to_string(o.maxNormalAngleDeg));
  }
  if (!std::isfinite(o.spacing) || !(o.spacing > 0.0)) {
    throw InvalidInputError("overlap: spacing must be a finite number > 0 voxels, got " + std::to_string(o.spacing));
  }
}

}  // namespace

OverlapResult findOverlap(const Mesh& a, const Mesh& b, const OverlapOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  checkOptions(options);
  const Progress& progress = options.progress;
  progress.report(0.0, kStage);
  const Surface surfaceA = prepareSurface(a, "segment A", options.spacing);
  const Surface surfaceB = prepareSurface(b, "segment B", options.spacing);
  const double samples = surfaceA.samples + surfaceB.samples;
  if (!(samples <= double(options.maxSamples))) {
    throw InvalidInputError("overlap: spacing " + std::to_string(options.spacing) + " voxels gives " +
                            std::to_string(samples) + " samples on segments A and B, more than the limit of " +
                            std::to_string(options.maxSamples) + " (raise the spacing or OverlapOptions::maxSamples)");
  }

  Rules rules;
  rules.tolerance = options.tolerance;
  rules.offset = options.offsetLattice;
  rules.minCosine = std::cos(options.maxNormalAngleDeg * kPi / 180.0) - kCosineSlack;
  rules.ignoreOrientation = options.ignoreOrientation;
  // Progress: each side's BVH, then its samples, in proportion to the work.
  const double shareA = samples > 0.0 ? surfaceA.samples / samples : 0.5;
  const double splitA = 0.05 * shareA, endA = shareA, splitB = shareA + 0.05 * (1.0 - shareA);

  Device device;
  OverlapResult result;
  {
    const Bvh bvhB(device, surfaceB, options.tolerance, progress.sub(0.0, splitA));
    SideResult side = matchSide(surfaceA, surfaceB, bvhB, rules, true, progress.sub(splitA, endA));
    device.check("Embree point queries on segment B");
    result.correspondences = std::move(side.correspondences);
    result.areaA = side.area;
    result.samplesA = side.samples;
  }
  {
    const Bvh bvhA(device, surfaceA, options.tolerance, progress.sub(endA, splitB));
    const SideResult side = matchSide(surfaceB, surfaceA, bvhA, rules, false, progress.sub(splitB, 1.0));
    device.check("Embree point queries on segment A");
    result.areaB = side.area;
    result.samplesB = side.samples;
  }
  result.totalAreaA = surfaceA.totalArea;
  result.totalAreaB = surfaceB.totalArea;
  result.fractionA = result.areaA / surfaceA.totalArea;
  result.fractionB = result.areaB / surfaceB.totalArea;
  result.overlaps = !result.correspondences.empty();
  progress.report(1.0, kStage);
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

Vec2d interpolateUv(const Mesh& mesh, const std::vector<Vec2d>& uv, std::uint32_t face,
                    const std::array<double, 3>& bary) {
  if (uv.size() != mesh.vertexCount()) {
    throw InvalidInputError("interpolateUv: " + std::to_string(uv.size()) + " uvs for " +
                            std::to_string(mesh.vertexCount()) + " vertices");
  }
  if (face >= mesh.faceCount()) {
    throw InvalidInputError("interpolateUv: face " + std::to_string(face) + " out of range (the mesh has " +
                            std::to_string(mesh.faceCount()) + " faces)");
  }
  const Face& t = mesh.faces[face];
  for (std::uint32_t v : t) {
    if (v >= uv.size()) {
      throw InvalidInputError("interpolateUv: face " + std::to_string(face) + " references vertex " +
                              std::to_string(v) + ", but there are " + std::to_string(uv.size()) + " uvs");
    }
  }
  return uv[t[0]] * bary[0] + uv[t[1]] * bary[1] + uv[t[2]] * bary[2];
}

}  // namespace unfurl::segment
