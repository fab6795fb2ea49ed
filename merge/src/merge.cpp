// Merging overlapping segments in 2D and their seam metrics (see merge.hpp).

#include "unfurl/merge/merge.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>
#include <utility>

#include "unfurl/core/error.hpp"
#include "unfurl/core/math.hpp"
#include "unfurl/flatten/error_images.hpp"
#include "unfurl/flatten/metrics.hpp"
#include "unfurl/segment/normals.hpp"
#include "unfurl/segment/topology.hpp"

namespace unfurl::merge {

using texture::PointRenderer;
using texture::RenderOptions;
namespace {

// Whether two boxes come within d of each other.
bool near(const Box3d& a, const Box3d& b, double d) {
  return a.min.x <= b.max.x + d && b.min.x <= a.max.x + d && a.min.y <= b.max.y + d && b.min.y <= a.max.y + d &&
         a.min.z <= b.max.z + d && b.min.z <= a.max.z + d;
}

Vec3d faceNormal(const segment::Mesh& m, std::uint32_t f) {
  const segment::Face& face = m.faces[f];
  return cross(m.positions[face[1]] - m.positions[face[0]], m.positions[face[2]] - m.positions[face[0]]);
}

double interpolate(const segment::Mesh& m, const std::vector<double>& perVertex, std::uint32_t f,
                   const std::array<double, 3>& bary) {
  const segment::Face& face = m.faces[f];
  return bary[0] * perVertex[face[0]] + bary[1] * perVertex[face[1]] + bary[2] * perVertex[face[2]];
}

// The gradient (3D, in the face's plane) of the linear interpolation of per-vertex values over face f.
Vec3d faceGradient(const segment::Mesh& m, const std::vector<double>& perVertex, std::uint32_t f) {
  const segment::Face& face = m.faces[f];
  const Vec3d p[3] = {m.positions[face[0]], m.positions[face[1]], m.positions[face[2]]};
  const Vec3d n = cross(p[1] - p[0], p[2] - p[0]);  // |n| = 2 × area
  const double n2 = dot(n, n);
  if (!(n2 > 0.0)) return {};
  Vec3d g{};
  for (int i = 0; i < 3; ++i) g += cross(n, p[(i + 2) % 3] - p[(i + 1) % 3]) * (perVertex[face[std::size_t(i)]] / n2);
  return g;
}

std::vector<Vec2d> applyPlacement(const CanvasPlacement& p, const std::vector<Vec2d>& uv, bool transformOnly) {
  std::vector<Vec2d> out(uv.size());
  for (std::size_t i = 0; i < uv.size(); ++i) out[i] = transformOnly ? p.transform.apply(uv[i]) : p.apply(uv[i]);
  return out;
}

// Finds the face of a 2D triangulation (a mesh's uv) containing a point: faces bucketed on a grid
// over the uv box; the lowest face index wins on shared edges.
class UvLocator {
public:
  UvLocator(const segment::Mesh& mesh, const std::vector<Vec2d>& uv) : m_mesh(mesh), m_uv(uv) {
    m_lo = {1e300, 1e300};
    Vec2d hi{-1e300, -1e300};
    for (const Vec2d& p : uv) {
      m_lo = {std::min(m_lo.x, p.x), std::min(m_lo.y, p.y)};
      hi = {std::max(hi.x, p.x), std::max(hi.y, p.y)};
    }
    const double area = std::max(1e-12, (hi.x - m_lo.x) * (hi.y - m_lo.y));
    m_cell = std::max(1e-9, std::sqrt(4.0 * area / double(std::max<std::size_t>(1, mesh.faceCount()))));
    m_nx = std::max(1, int((hi.x - m_lo.x) / m_cell) + 1);
    m_ny = std::max(1, int((hi.y - m_lo.y) / m_cell) + 1);
    m_cells.resize(std::size_t(m_nx) * std::size_t(m_ny));
    for (std::uint32_t f = 0; f < mesh.faceCount(); ++f) {
      Vec2d a = uv[mesh.faces[f][0]], b = a;
      for (const std::uint32_t v : mesh.faces[f]) {
        a = {std::min(a.x, uv[v].x), std::min(a.y, uv[v].y)};
        b = {std::max(b.x, uv[v].x), std::max(b.y, uv[v].y)};
      }
      const int x0 = cellX(a.x), x1 = cellX(b.x), y0 = cellY(a.y), y1 = cellY(b.y);
      for (int y = y0; y <= y1; ++y) {
        for (int x = x0; x <= x1; ++x) m_cells[std::size_t(y) * std::size_t(m_nx) + std::size_t(x)].push_back(f);
      }
    }
  }

  /// The face containing p and its barycentrics, or false.
  bool locate(Vec2d p, std::uint32_t& face, std::array<double, 3>& bary) const {
    if (!(p.x >= m_lo.x && p.y >= m_lo.y)) return false;
    const int x = cellX(p.x), y = cellY(p.y);
    if (x >= m_nx || y >= m_ny) return false;
    for (const std::uint32_t f : m_cells[std::size_t(y) * std::size_t(m_nx) + std::size_t(x)]) {
      const segment::Face& t = m_mesh.faces[f];
      const Vec2d a = m_uv[t[0]], b = m_uv[t[1]], c = m_uv[t[2]];
      const double d = cross(b - a, c - a);
      if (d == 0.0) continue;
      const double l1 = cross(p - a, c - a) / d, l2 = cross(b - a, p - a) / d, l0 = 1.0 - l1 - l2;
      constexpr double eps = -1e-9;
      if (l0 >= eps && l1 >= eps && l2 >= eps) {
        face = f;
        bary = {l0, l1, l2};
        return true;
      }
    }
    return false;
  }

private:
  int cellX(double x) const { return std::min(m_nx - 1, std::max(0, int((x - m_lo.x) / m_cell))); }
  int cellY(double y) const { return std::min(m_ny - 1, std::max(0, int((y - m_lo.y) / m_cell))); }

  const segment::Mesh& m_mesh;
  const std::vector<Vec2d>& m_uv;
  Vec2d m_lo;
  double m_cell = 1.0;
  int m_nx = 1, m_ny = 1;
  std::vector<std::vector<std::uint32_t>> m_cells;
};

Vec3d interpolateVec3(const segment::Mesh& m, const std::vector<Vec3d>& perVertex, std::uint32_t f,
                      const std::array<double, 3>& bary) {
  const segment::Face& face = m.faces[f];
  return perVertex[face[0]] * bary[0] + perVertex[face[1]] * bary[1] + perVertex[face[2]] * bary[2];
}

Vec3d unit(Vec3d v) {
  const double n = norm(v);
  return n > 0.0 ? v / n : v;
}

std::string pairName(const std::vector<MergeInput>& s, std::size_t a, std::size_t b) {
  return "segments '" + s[a].name + "' and '" + s[b].name + "'";
}

}  // namespace

std::vector<Vec2d> pairDisplacements(const std::vector<MergeInput>& segments, const MergeResult& result,
                                     std::size_t pair, bool before) {
  const PairSeam& p = result.pairs.at(pair);
  const auto& ua = before ? result.segments[p.a].beforeUv : result.segments[p.a].canvasUv;
  const auto& ub = before ? result.segments[p.b].beforeUv : result.segments[p.b].canvasUv;
  std::vector<Vec2d> d;
  d.reserve(result.overlaps[pair].correspondences.size());
  for (const segment::Correspondence& c : result.overlaps[pair].correspondences) {
    d.push_back(segment::interpolateUv(*segments[p.b].mesh, ub, c.faceB, c.baryB) -
                segment::interpolateUv(*segments[p.a].mesh, ua, c.faceA, c.baryA));
  }
  return d;
}

MergeResult mergeSegments(const std::vector<MergeInput>& segments, const MergeOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  const std::size_t n = segments.size();
  if (n < 2) throw InvalidInputError("merge: needs at least two segments, got " + std::to_string(n));
  if (!(options.seamWeight > 0.0) || !std::isfinite(options.seamWeight)) {
    throw InvalidInputError("merge: seamWeight must be positive");
  }
  if (!(options.seamBand >= 0.0) || !std::isfinite(options.seamBand)) {
    throw InvalidInputError("merge: seamBand must be >= 0");
  }
  if (options.seamAware && options.alignment.warp) {
    // The re-flattening starts from the rigid placement (a thin-plate warp may fold the start) and
    // replaces it over the whole segment: a warp would be fitted and then silently dropped.
    throw InvalidInputError(
        "merge: the residual warp and seam-aware placement cannot be combined: seam-aware re-flattens each segment "
        "from its rigid placement, so the warp would not be applied; choose one");
  }
  std::vector<Box3d> boxes(n);
  for (std::size_t i = 0; i < n; ++i) {
    const MergeInput& s = segments[i];
    if (s.mesh == nullptr) throw InvalidInputError("merge: segment '" + s.name + "' has no mesh");
    s.mesh->validate("segment '" + s.name + "'");
    if (s.uv.size() != s.mesh->vertexCount()) {
      throw InvalidInputError("merge: segment '" + s.name + "' has " + std::to_string(s.uv.size()) + " uv for " +
                              std::to_string(s.mesh->vertexCount()) + " vertices");
    }
    for (const Vec3d& p : s.mesh->positions) boxes[i].add(p);
  }
  const Progress& progress = options.progress;
  MergeResult result;

  // 1. Overlaps of every pair.
  const std::size_t pairCount = n * (n - 1) / 2;
  std::vector<PairMatches> matches;
  std::size_t done = 0;
  for (std::size_t a = 0; a < n; ++a) {
    for (std::size_t b = a + 1; b < n; ++b, ++done) {
      PairSeam seam;
      seam.a = a;
      seam.b = b;
      segment::OverlapResult overlap;
      if (near(boxes[a], boxes[b], options.overlap.tolerance)) {
        segment::OverlapOptions o = options.overlap;
        o.progress = progress.sub(0.6 * double(done) / double(pairCount), 0.6 * double(done + 1) / double(pairCount));
        overlap = segment::findOverlap(*segments[a].mesh, *segments[b].mesh, o);
      }
      progress.report(0.6 * double(done + 1) / double(pairCount), "overlap");
      seam.overlaps = overlap.overlaps;
      seam.areaA = overlap.areaA;
      seam.areaB = overlap.areaB;
      seam.fractionA = overlap.fractionA;
      seam.fractionB = overlap.fractionB;
      seam.correspondences = overlap.correspondences.size();
      if (overlap.overlaps) {
        double agreement = 0.0;
        PairMatches m;
        m.a = a;
        m.b = b;
        for (const segment::Correspondence& c : overlap.correspondences) {
          agreement +=
              c.area *
              (dot(faceNormal(*segments[a].mesh, c.faceA), faceNormal(*segments[b].mesh, c.faceB)) >= 0 ? 1.0 : -1.0);
          m.uvA.push_back(segment::interpolateUv(*segments[a].mesh, segments[a].uv, c.faceA, c.baryA));
          m.uvB.push_back(segment::interpolateUv(*segments[b].mesh, segments[b].uv, c.faceB, c.baryB));
          m.weight.push_back(c.area);
        }
        if (agreement < 0.0) {
          throw InvalidInputError("merge: " + pairName(segments, a, b) +
                                  " are oriented oppositely where they overlap (their normals disagree): reorient one "
                                  "of them so both face the same way");
        }
        matches.push_back(std::move(m));
      }
      result.pairs.push_back(seam);
      result.overlaps.push_back(std::move(overlap));
    }
  }

  // 2. Placement: the chosen model, and the naive translation-only merge for "before".
  AlignmentOptions alignment = options.alignment;
  alignment.progress = progress.sub(0.6, 0.7);
  result.alignment = alignSegments(n, matches, alignment);
  AlignmentOptions naive = options.alignment;
  naive.model = AlignmentModel::Translation;
  naive.warp = false;
  const AlignmentResult translation = alignSegments(n, matches, naive);
  result.segments.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    MergedSegment& m = result.segments[i];
    m.placed = result.alignment.placements[i].placed;
    m.canvasUv = applyPlacement(result.alignment.placements[i], segments[i].uv, options.seamAware);
    m.beforeUv = applyPlacement(translation.placements[i], segments[i].uv, true);
  }

  // Seam-aware: re-flatten each segment, in breadth-first order, with its overlap held to the
  // canvas positions its already final partners give the same points.
  if (options.seamAware) {
    std::vector<char> queued(n, 0);
    std::vector<std::size_t> order{options.alignment.fixedSegment};
    queued[options.alignment.fixedSegment] = 1;
    for (std::size_t q = 0; q < order.size(); ++q) {
      for (std::size_t p = 0; p < result.pairs.size(); ++p) {
        const PairSeam& seam = result.pairs[p];
        if (!seam.overlaps || (seam.a != order[q] && seam.b != order[q])) continue;
        const std::size_t s = seam.a == order[q] ? seam.b : seam.a;
        if (queued[s]) continue;
        queued[s] = 1;  // processed below, in this order
        order.push_back(s);
      }
      if (q == 0) continue;
      const std::size_t s = order[q];
      flatten::IsometricOptions iso = options.isometric;
      iso.progress = progress.sub(0.7 + 0.25 * double(q - 1) / double(n), 0.7 + 0.25 * double(q) / double(n));
      for (std::size_t p = 0; p < result.pairs.size(); ++p) {
        const PairSeam& seam = result.pairs[p];
        if (!seam.overlaps || (seam.a != s && seam.b != s)) continue;
        const std::size_t partner = seam.a == s ? seam.b : seam.a;
        if (std::find(order.begin(), order.begin() + std::ptrdiff_t(q), partner) == order.begin() + std::ptrdiff_t(q)) {
          continue;  // not final yet
        }
        for (const segment::Correspondence& c : result.overlaps[p].correspondences) {
          const bool selfIsA = seam.a == s;
          flatten::PointConstraint pc;
          pc.face = selfIsA ? c.faceA : c.faceB;
          pc.bary = selfIsA ? c.baryA : c.baryB;
          pc.uv = selfIsA ? segment::interpolateUv(*segments[partner].mesh, result.segments[partner].canvasUv, c.faceB,
                                                   c.baryB)
                          : segment::interpolateUv(*segments[partner].mesh, result.segments[partner].canvasUv, c.faceA,
                                                   c.baryA);
          pc.weight = options.seamWeight * c.area;
          iso.constraints.push_back(pc);
        }
      }
      const flatten::IsometricResult r = flatten::flattenIsometric(*segments[s].mesh, result.segments[s].canvasUv, iso);
      MergedSegment& m = result.segments[s];
      m.canvasUv = r.uv;
      m.iterations = r.iterations;
      m.converged = r.converged;
      m.constraintRms = r.constraintRms;
    }
  }
  progress.report(0.95, "seam metrics");

  // 3. Distortion of each placement, and the seam metrics of every pair.
  std::vector<std::vector<double>> boundary(n);
  for (std::size_t i = 0; i < n; ++i) {
    MergedSegment& m = result.segments[i];
    m.l2 = flatten::computeMetrics(*segments[i].mesh, m.canvasUv, {false}).l2;
    m.independentL2 = flatten::computeMetrics(*segments[i].mesh, segments[i].uv, {false}).l2;
    boundary[i] = segment::boundaryDistances(*segments[i].mesh);
  }
  double sum2 = 0.0, weights = 0.0;
  for (std::size_t p = 0; p < result.pairs.size(); ++p) {
    PairSeam& seam = result.pairs[p];
    if (!seam.overlaps) continue;
    const auto& corr = result.overlaps[p].correspondences;
    std::vector<double> w(corr.size());
    for (std::size_t k = 0; k < corr.size(); ++k) w[k] = corr[k].area;
    const std::vector<Vec2d> after = pairDisplacements(segments, result, p, false);
    seam.before = displacementStats(pairDisplacements(segments, result, p, true), w, options.textDirection);
    seam.after = displacementStats(after, w, options.textDirection);
    std::vector<Vec2d> line;
    std::vector<double> lineWeights;
    for (std::size_t k = 0; k < corr.size(); ++k) {
      const double da = interpolate(*segments[seam.a].mesh, boundary[seam.a], corr[k].faceA, corr[k].baryA);
      const double db = interpolate(*segments[seam.b].mesh, boundary[seam.b], corr[k].faceB, corr[k].baryB);
      // On the switch line the two distances grow in opposite directions; where both are bounded
      // by the same (shared) edge they tie without a switch.
      if (std::abs(da - db) > options.seamBand ||
          !(dot(faceGradient(*segments[seam.a].mesh, boundary[seam.a], corr[k].faceA),
                faceGradient(*segments[seam.b].mesh, boundary[seam.b], corr[k].faceB)) < 0.0)) {
        continue;
      }
      line.push_back(after[k]);
      lineWeights.push_back(w[k]);
    }
    seam.seamLine = displacementStats(line, lineWeights, options.textDirection);
    // Held out: the same overlap sampled on the offset lattice, none of whose points the
    // placement was fit on.
    {
      segment::OverlapOptions o = options.overlap;
      o.offsetLattice = true;
      o.progress = progress.sub(0.95, 0.99);
      const segment::OverlapResult held = segment::findOverlap(*segments[seam.a].mesh, *segments[seam.b].mesh, o);
      std::vector<Vec2d> d;
      std::vector<double> hw;
      d.reserve(held.correspondences.size());
      for (const segment::Correspondence& c : held.correspondences) {
        d.push_back(segment::interpolateUv(*segments[seam.b].mesh, result.segments[seam.b].canvasUv, c.faceB, c.baryB) -
                    segment::interpolateUv(*segments[seam.a].mesh, result.segments[seam.a].canvasUv, c.faceA, c.baryA));
        hw.push_back(c.area);
      }
      seam.heldOut = displacementStats(d, hw, options.textDirection);
    }
    sum2 += seam.after.rms * seam.after.rms * seam.after.weight;
    weights += seam.after.weight;
  }
  result.seamRms = weights > 0.0 ? std::sqrt(sum2 / weights) : 0.0;
  result.canvasMin = {1e300, 1e300};
  result.canvasMax = {-1e300, -1e300};
  for (std::size_t i = 0; i < n; ++i) {
    if (!result.segments[i].placed) continue;
    for (const segment::Face& f : segments[i].mesh->faces) {
      for (const std::uint32_t v : f) {
        const Vec2d q = result.segments[i].canvasUv[v];
        result.canvasMin = {std::min(result.canvasMin.x, q.x), std::min(result.canvasMin.y, q.y)};
        result.canvasMax = {std::max(result.canvasMax.x, q.x), std::max(result.canvasMax.y, q.y)};
      }
    }
  }
  progress.report(1.0, "merge");
  // What a report must not hide: an iterate that stopped at its cap.
  if (!result.alignment.converged) {
    result.warnings.push_back("merge: the alignment did not converge after " +
                              std::to_string(result.alignment.iterations) + " iterations (rms " +
                              std::to_string(result.alignment.rms) + " voxels): the placement is the last iterate");
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (options.seamAware && result.segments[i].placed && !result.segments[i].converged) {
      result.warnings.push_back("merge: the seam-aware re-flattening of " + segments[i].name +
                                " did not converge after " + std::to_string(result.segments[i].iterations) +
                                " iterations");
    }
  }
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

void measureImageAgreement(const volume::Volume& volume, const std::vector<MergeInput>& segments, MergeResult& result,
                           const RenderOptions& options, std::size_t maxPoints) {
  PointRenderer render(volume, options);
  const std::size_t n = segments.size();
  // Vertex normals (the mesh's own when it has them).
  std::vector<std::vector<Vec3d>> normals(n);
  for (std::size_t i = 0; i < n; ++i) {
    if (segments[i].mesh->hasNormals()) {
      normals[i] = segments[i].mesh->normals;
    } else {
      segment::Mesh copy = *segments[i].mesh;
      segment::computeVertexNormals(copy);
      normals[i] = std::move(copy.normals);
    }
  }
  for (std::size_t p = 0; p < result.pairs.size(); ++p) {
    PairSeam& seam = result.pairs[p];
    if (!seam.overlaps) continue;
    const segment::Mesh& ma = *segments[seam.a].mesh;
    const segment::Mesh& mb = *segments[seam.b].mesh;
    const MergedSegment& a = result.segments[seam.a];
    const MergedSegment& b = result.segments[seam.b];
    const UvLocator after(mb, b.canvasUv), before(mb, b.beforeUv);
    const auto& corr = result.overlaps[p].correspondences;
    const std::size_t stride =
        std::max<std::size_t>(1, (corr.size() + maxPoints - 1) / std::max<std::size_t>(1, maxPoints));
    Correlation nccAfter, nccBefore;
    for (std::size_t k = 0; k < corr.size(); k += stride) {
      const segment::Correspondence& c = corr[k];
      const float va = render(c.pointA, unit(interpolateVec3(ma, normals[seam.a], c.faceA, c.baryA)));
      const auto valueOfB = [&](const UvLocator& locator, Vec2d at, Correlation& ncc) {
        std::uint32_t f = 0;
        std::array<double, 3> bary{};
        if (!locator.locate(at, f, bary)) return;
        ncc.add(va, render(interpolateVec3(mb, mb.positions, f, bary),
                           unit(interpolateVec3(mb, normals[seam.b], f, bary))));
      };
      valueOfB(after, segment::interpolateUv(ma, a.canvasUv, c.faceA, c.baryA), nccAfter);
      valueOfB(before, segment::interpolateUv(ma, a.beforeUv, c.faceA, c.baryA), nccBefore);
    }
    seam.nccAfter = nccAfter.n > 1 ? nccAfter.value() : std::numeric_limits<double>::quiet_NaN();
    seam.nccBefore = nccBefore.n > 1 ? nccBefore.value() : std::numeric_limits<double>::quiet_NaN();
  }
}

Image8 seamHeatmap(const std::vector<MergeInput>& segments, const MergeResult& result, std::size_t pair,
                   double rangeMax, double* rangeUsed) {
  const PairSeam& seam = result.pairs.at(pair);
  const segment::Mesh& a = *segments[seam.a].mesh;
  const std::vector<Vec2d> d = pairDisplacements(segments, result, pair);
  const auto& corr = result.overlaps[pair].correspondences;
  std::vector<double> sum(a.faceCount(), 0.0), weight(a.faceCount(), 0.0);
  double largest = 0.0;
  for (std::size_t k = 0; k < corr.size(); ++k) {
    sum[corr[k].faceA] += corr[k].area * norm(d[k]);
    weight[corr[k].faceA] += corr[k].area;
    largest = std::max(largest, norm(d[k]));
  }
  // A's layout with only its overlap faces painted: the rest of A stays as a grey outline box.
  segment::Mesh overlap;
  overlap.positions = a.positions;
  std::vector<double> values;
  for (std::uint32_t f = 0; f < a.faceCount(); ++f) {
    if (weight[f] <= 0.0) continue;
    overlap.faces.push_back(a.faces[f]);
    values.push_back(sum[f] / weight[f]);
  }
  const double hi = rangeMax > 0.0 ? rangeMax : std::max(1e-3, largest);
  if (rangeUsed) *rangeUsed = hi;
  if (overlap.faces.empty())
    throw InvalidInputError("merge: " + pairName(segments, seam.a, seam.b) + " do not overlap");
  return flatten::paintFaceValues(overlap, result.segments[seam.a].canvasUv, values, 0.0, hi);
}

}  // namespace unfurl::merge
