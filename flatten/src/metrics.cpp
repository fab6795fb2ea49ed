// Distortion metrics of a parameterization, exactly as docs/METRICS.md defines them.
//
// Choices the definitions leave open (documented here and in the tests):
// - Corner angles are geometric (unsigned) angles atan2(|a × b|, a · b) in [0, π], in 3D and in 2D.
//   For a flipped triangle α are therefore the angles of the triangle as drawn in the plane.
// - Interior vertex: every edge around it has exactly two faces (edges counted as half-edges of the
//   faces, so an edge with one face makes both its ends boundary vertices, an edge with three or more
//   faces makes them non-interior too). Only interior vertices get φ = β·2π/Σβ; if Σβ = 0 (all
//   incident 3D triangles collapsed) β is kept.
// - F_abf uses w = φ⁻²; a corner with φ = 0 (a collapsed 3D triangle) adds 0 if α = 0, else +inf.
// - A face with A3 = 0 has area ratio +inf (A2 > 0) or 1 (A2 = 0) and E(T) = 0 when both areas are 0.
// - Percentiles are nearest-rank: the p-th of n values is the ⌈p·n/100⌉-th smallest (1-based).
// - Determinism: every per-face value is computed independently (in parallel); sums run over fixed
//   blocks of kBlockSize faces, each block summed serially in face order and the block partials
//   summed serially in block order, so results are bit-identical whatever the thread count.

#include "unfurl/flatten/metrics.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>

#include "unfurl/core/error.hpp"

namespace unfurl::flatten {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
/// A face is degenerate when |A2| < this × mean |A2| (METRICS.md).
constexpr double kDegenerateAreaFactor = 1e-12;
/// Faces per summation block: fixed, so the summation order never depends on the scheduling.
constexpr std::size_t kBlockSize = 4096;
/// Vertices per task in the vertex pass.
constexpr std::size_t kVertexGrain = 4096;
constexpr double kRadToDeg = 180.0 / kPi;
constexpr double kTwoPi = 2.0 * kPi;

double angleBetween(Vec3d a, Vec3d b) { return std::atan2(norm(cross(a, b)), dot(a, b)); }
double angleBetween(Vec2d a, Vec2d b) { return std::atan2(std::abs(cross(a, b)), dot(a, b)); }

std::array<double, 3> cornerAngles(const std::array<Vec3d, 3>& q) {
  return {angleBetween(q[1] - q[0], q[2] - q[0]), angleBetween(q[2] - q[1], q[0] - q[1]),
          angleBetween(q[0] - q[2], q[1] - q[2])};
}
std::array<double, 3> cornerAngles(const std::array<Vec2d, 3>& p) {
  return {angleBetween(p[1] - p[0], p[2] - p[0]), angleBetween(p[2] - p[1], p[0] - p[1]),
          angleBetween(p[0] - p[2], p[1] - p[2])};
}

struct SingularValues {
  double big = kInf, small = kInf;
};

/// Singular values of the 3×2 Jacobian [ss st]: square roots of the eigenvalues of the metric tensor
/// [[a, b], [b, c]]. The larger from (a + c)/2 + √(((a − c)/2)² + b²) (no cancellation), the smaller
/// from det = a·c − b² = |ss × st|² (Lagrange's identity, again without cancellation): γ = √det / Γ.
SingularValues jacobianSingularValues(Vec3d ss, Vec3d st) {
  const double a = dot(ss, ss), b = dot(ss, st), c = dot(st, st);
  const double halfDifference = 0.5 * (a - c);
  const double big2 = 0.5 * (a + c) + std::sqrt(halfDifference * halfDifference + b * b);
  if (!(big2 > 0.0)) return {0.0, 0.0};  // the 3D triangle is a point
  const double big = std::sqrt(big2);
  return {big, std::min(big, norm(cross(ss, st)) / big)};
}

/// Singular values of the affine map p ↦ q; +inf when the 2D triangle has zero area (or the
/// Jacobian overflows).
SingularValues triangleSingularValues(const std::array<Vec3d, 3>& q, const std::array<Vec2d, 3>& p) {
  const Vec2d e1 = p[1] - p[0], e2 = p[2] - p[0];
  const Vec3d d1 = q[1] - q[0], d2 = q[2] - q[0];
  const double det = cross(e1, e2);
  if (det == 0.0) return {};
  // J = [d1 d2] · [e1 e2]⁻¹ with [e1 e2]⁻¹ = [[e2.y, −e2.x], [−e1.y, e1.x]] / det.
  const Vec3d ss = (d1 * e2.y - d2 * e1.y) / det;
  const Vec3d st = (d2 * e1.x - d1 * e2.x) / det;
  if (!isFinite(ss) || !isFinite(st)) return {};
  const SingularValues sv = jacobianSingularValues(ss, st);
  if (!std::isfinite(sv.big)) return {};
  return sv;
}

double area3Of(const std::array<Vec3d, 3>& q) { return 0.5 * norm(cross(q[1] - q[0], q[2] - q[0])); }
/// Signed area of the face under the (unscaled) uv.
double signedArea2Of(const std::vector<Vec2d>& uv, const segment::Face& face) {
  return 0.5 * cross(uv[face[1]] - uv[face[0]], uv[face[2]] - uv[face[0]]);
}

std::size_t blockCount(std::size_t n) { return (n + kBlockSize - 1) / kBlockSize; }

/// Runs fn(begin, end) → Partial for each fixed block of [0, n) in parallel; partials in block order.
template <typename Partial, typename Fn>
std::vector<Partial> blockPartials(std::size_t n, const Fn& fn) {
  std::vector<Partial> partials(blockCount(n));
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, partials.size()), [&](const tbb::blocked_range<std::size_t>& r) {
    for (std::size_t b = r.begin(); b != r.end(); ++b) {
      partials[b] = fn(b * kBlockSize, std::min(n, (b + 1) * kBlockSize));
    }
  });
  return partials;
}

/// The ⌈p·n/100⌉-th smallest value (nearest rank), p an integer percent; `values` is reordered.
double nearestRankPercentile(std::vector<double>& values, std::size_t percent) {
  if (values.empty()) return 0.0;
  const std::size_t n = values.size();
  std::size_t rank = (percent * n + 99) / 100;
  rank = std::clamp<std::size_t>(rank, 1, n);
  const auto nth = values.begin() + std::ptrdiff_t(rank - 1);
  std::nth_element(values.begin(), nth, values.end());
  return *nth;
}

std::string describe(Vec2d p) { return "(" + std::to_string(p.x) + ", " + std::to_string(p.y) + ")"; }
std::string describe(Vec3d p) {
  return "(" + std::to_string(p.x) + ", " + std::to_string(p.y) + ", " + std::to_string(p.z) + ")";
}

void validateInput(const segment::Mesh& mesh, const std::vector<Vec2d>& uv) {
  const std::size_t nv = mesh.vertexCount();
  if (uv.size() != nv) {
    throw InvalidInputError("computeMetrics: uv has " + std::to_string(uv.size()) + " points, but the mesh has " +
                            std::to_string(nv) + " vertices");
  }
  if (mesh.faceCount() > (std::numeric_limits<std::uint32_t>::max() - 3) / 3) {
    throw OutOfMemoryError("computeMetrics: " + std::to_string(mesh.faceCount()) +
                           " faces exceed the supported maximum of " +
                           std::to_string((std::numeric_limits<std::uint32_t>::max() - 3) / 3));
  }
  for (std::size_t v = 0; v < nv; ++v) {
    if (!isFinite(uv[v])) {
      throw InvalidInputError("computeMetrics: uv of vertex " + std::to_string(v) + " is not finite " +
                              describe(uv[v]));
    }
    if (!isFinite(mesh.positions[v])) {
      throw InvalidInputError("computeMetrics: position of vertex " + std::to_string(v) + " is not finite " +
                              describe(mesh.positions[v]));
    }
  }
  for (std::size_t f = 0; f < mesh.faceCount(); ++f) {
    for (int c = 0; c < 3; ++c) {
      if (mesh.faces[f][c] >= nv) {
        throw InvalidInputError("computeMetrics: face " + std::to_string(f) + " references vertex " +
                                std::to_string(mesh.faces[f][c]) + ", but the mesh has " + std::to_string(nv) +
                                " vertices");
      }
    }
  }
}

struct AreaSums {
  double area3 = 0.0, area2 = 0.0;
};

/// Per vertex: 2π/Σβ at interior vertices (every edge around the vertex has exactly two faces and
/// Σβ > 0), 1 elsewhere. beta holds the 3D corner angles, corner 3f + c.
std::vector<double> angleRescaleFactors(const segment::Mesh& mesh, const std::vector<double>& beta) {
  const std::size_t nv = mesh.vertexCount(), nf = mesh.faceCount();
  // Corners grouped by vertex (counting sort: corner order within a vertex is ascending).
  std::vector<std::uint32_t> start(nv + 1, 0);
  for (const segment::Face& face : mesh.faces) {
    for (int c = 0; c < 3; ++c) ++start[face[c] + 1];
  }
  for (std::size_t v = 0; v < nv; ++v) start[v + 1] += start[v];
  std::vector<std::uint32_t> corners(3 * nf);
  {
    std::vector<std::uint32_t> cursor(start.begin(), start.end() - 1);
    for (std::size_t f = 0; f < nf; ++f) {
      for (int c = 0; c < 3; ++c) corners[cursor[mesh.faces[f][c]]++] = std::uint32_t(3 * f + std::size_t(c));
    }
  }

  std::vector<double> factor(nv, 1.0);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nv, kVertexGrain),
                    [&](const tbb::blocked_range<std::size_t>& r) {
                      std::vector<std::uint32_t> neighbours;
                      for (std::size_t v = r.begin(); v != r.end(); ++v) {
                        const std::uint32_t begin = start[v], end = start[v + 1];
                        if (begin == end) continue;
                        double sumBeta = 0.0;
                        neighbours.clear();
                        for (std::uint32_t k = begin; k != end; ++k) {
                          const std::uint32_t corner = corners[k];
                          sumBeta += beta[corner];
                          const segment::Face& face = mesh.faces[corner / 3];
                          const std::uint32_t c = corner % 3;
                          // Both edges of this face at v: each face around an edge (v, w) lists w once here.
                          for (const std::uint32_t w : {face[(c + 1) % 3], face[(c + 2) % 3]}) {
                            if (w != v) neighbours.push_back(w);
                          }
                        }
                        std::sort(neighbours.begin(), neighbours.end());
                        bool interior = !neighbours.empty();
                        for (std::size_t i = 0; i < neighbours.size() && interior;) {
                          std::size_t j = i;
                          while (j < neighbours.size() && neighbours[j] == neighbours[i]) ++j;
                          interior = (j - i == 2);
                          i = j;
                        }
                        if (interior && sumBeta > 0.0) factor[v] = kTwoPi / sumBeta;
                      }
                    });
  return factor;
}

struct FacePartial {
  double l2Weighted = 0.0;  ///< Σ L2(T)² · A3 over non-degenerate faces
  double fDeg = 0.0, fAbf = 0.0, e = 0.0, angleErrorSum = 0.0;
  double angleErrorMax = 0.0, linf = 0.0;
  std::size_t flips = 0, degenerate = 0;
};

}  // namespace

void stretchSingularValues(Vec3d q1, Vec3d q2, Vec3d q3, Vec2d p1, Vec2d p2, Vec2d p3, double& big, double& small) {
  const SingularValues sv = triangleSingularValues({q1, q2, q3}, {p1, p2, p3});
  big = sv.big;
  small = sv.small;
}

DistortionMetrics computeMetrics(const segment::Mesh& mesh, const std::vector<Vec2d>& uv,
                                 const MetricsOptions& options) {
  validateInput(mesh, uv);
  const std::size_t nf = mesh.faceCount();
  const auto& faces = mesh.faces;
  const auto& pos = mesh.positions;

  // Pass 1: areas and 3D angles per face; total areas summed in fixed blocks.
  // (Areas are recomputed in pass 2 rather than stored: at 10^6 faces memory traffic, not
  // arithmetic, dominates.)
  std::vector<double> beta(3 * nf);
  const std::vector<AreaSums> areaPartials = blockPartials<AreaSums>(nf, [&](std::size_t begin, std::size_t end) {
    AreaSums sums;
    for (std::size_t f = begin; f < end; ++f) {
      const segment::Face& face = faces[f];
      const std::array<Vec3d, 3> q{pos[face[0]], pos[face[1]], pos[face[2]]};
      const std::array<double, 3> angles = cornerAngles(q);
      for (int c = 0; c < 3; ++c) beta[3 * f + std::size_t(c)] = angles[c];
      sums.area3 += area3Of(q);
      sums.area2 += std::abs(signedArea2Of(uv, face));
    }
    return sums;
  });
  AreaSums total;
  for (const AreaSums& partial : areaPartials) {
    total.area3 += partial.area3;
    total.area2 += partial.area2;
  }
  if (!(total.area3 > 0.0) || !std::isfinite(total.area3)) {
    throw InvalidInputError("computeMetrics: the mesh's total 3D area is " + std::to_string(total.area3) + " (" +
                            std::to_string(nf) + " faces); it must be positive and finite");
  }
  if (!(total.area2 > 0.0) || !std::isfinite(total.area2)) {
    throw InvalidInputError("computeMetrics: the uv map's total 2D area is " + std::to_string(total.area2) + " (" +
                            std::to_string(nf) + " faces); it must be positive and finite");
  }

  DistortionMetrics result;
  const double scale = std::sqrt(total.area3 / total.area2);
  const double scale2 = scale * scale;
  result.scale = scale;
  const double degenerateThreshold = kDegenerateAreaFactor * (total.area2 / double(nf));

  const std::vector<double> factor = angleRescaleFactors(mesh, beta);

  // Pass 2: everything per face.
  std::vector<double> ratio(nf);
  const bool perFace = options.perFace;
  if (perFace) {
    result.faceL2.resize(nf);
    result.faceLinf.resize(nf);
    result.faceAreaError.resize(nf);
    result.faceAngleErrorDeg.resize(nf);
  }
  const std::vector<FacePartial> partials = blockPartials<FacePartial>(nf, [&](std::size_t begin, std::size_t end) {
    FacePartial acc;
    for (std::size_t f = begin; f < end; ++f) {
      const segment::Face& face = faces[f];
      const std::array<Vec3d, 3> q{pos[face[0]], pos[face[1]], pos[face[2]]};
      const std::array<Vec2d, 3> p{uv[face[0]] * scale, uv[face[1]] * scale, uv[face[2]] * scale};
      const double signedA2 = signedArea2Of(uv, face);
      const double a3 = area3Of(q), a2 = std::abs(signedA2);
      if (signedA2 < 0.0) ++acc.flips;
      const bool degenerate = a2 < degenerateThreshold;

      SingularValues sv;  // +inf unless computed
      if (degenerate) {
        ++acc.degenerate;
      } else {
        sv = triangleSingularValues(q, p);
      }
      const double l2Squared = 0.5 * (sv.big * sv.big + sv.small * sv.small);
      const double l2 = std::sqrt(l2Squared);
      if (std::isfinite(l2Squared)) {
        acc.l2Weighted += l2Squared * a3;
      } else if (a3 > 0.0) {
        acc.l2Weighted = kInf;  // overflowing stretch: L2(M) is +inf, as for a degenerate face
      }
      acc.linf = std::max(acc.linf, sv.big);

      // Blender's area error: α_T = A3/A3(M), β_T = A2/A2(m).
      const double alphaT = a3 / total.area3, betaT = a2 / total.area2;
      double e = 0.0;
      if (alphaT > betaT) {
        e = 1.0 - betaT / alphaT;
      } else if (betaT > 0.0) {
        e = 1.0 - alphaT / betaT;
      }
      acc.e += e;

      const double a2Scaled = a2 * scale2;
      ratio[f] = a3 > 0.0 ? a2Scaled / a3 : (a2Scaled > 0.0 ? kInf : 1.0);

      const std::array<double, 3> alpha = cornerAngles(p);
      double faceAngleError = 0.0;
      for (int c = 0; c < 3; ++c) {
        const double b = beta[3 * f + std::size_t(c)];
        const double phi = b * factor[face[c]];
        const double dDeg = (alpha[c] - phi) * kRadToDeg;
        acc.fDeg += dDeg * dDeg;
        if (phi > 0.0) {
          const double relative = (alpha[c] - phi) / phi;
          acc.fAbf += relative * relative;
        } else if (alpha[c] != phi) {
          acc.fAbf = kInf;
        }
        const double angleError = std::abs(alpha[c] - b) * kRadToDeg;
        faceAngleError += angleError;
        acc.angleErrorMax = std::max(acc.angleErrorMax, angleError);
      }
      acc.angleErrorSum += faceAngleError;

      if (perFace) {
        result.faceL2[f] = l2;
        result.faceLinf[f] = sv.big;
        result.faceAreaError[f] = e;
        result.faceAngleErrorDeg[f] = faceAngleError / 3.0;
      }
    }
    return acc;
  });

  FacePartial sum;
  for (const FacePartial& partial : partials) {
    sum.l2Weighted += partial.l2Weighted;
    sum.fDeg += partial.fDeg;
    sum.fAbf += partial.fAbf;
    sum.e += partial.e;
    sum.angleErrorSum += partial.angleErrorSum;
    sum.angleErrorMax = std::max(sum.angleErrorMax, partial.angleErrorMax);
    sum.linf = std::max(sum.linf, partial.linf);
    sum.flips += partial.flips;
    sum.degenerate += partial.degenerate;
  }
  const double corners = 3.0 * double(nf);
  result.flips = sum.flips;
  result.degenerate = sum.degenerate;
  result.l2 = sum.degenerate > 0 ? kInf : std::sqrt(sum.l2Weighted / total.area3);
  result.linf = sum.degenerate > 0 ? kInf : sum.linf;
  result.fDeg = sum.fDeg / corners;
  result.fAbf = sum.fAbf / corners;
  result.e = sum.e / double(nf);
  result.angleErrorMeanDeg = sum.angleErrorSum / corners;
  result.angleErrorMaxDeg = sum.angleErrorMax;

  if (perFace) result.faceAreaRatio = ratio;  // keep a copy: the percentiles reorder `ratio`
  result.areaRatioP1 = nearestRankPercentile(ratio, 1);
  result.areaRatioP50 = nearestRankPercentile(ratio, 50);
  result.areaRatioP99 = nearestRankPercentile(ratio, 99);
  return result;
}

}  // namespace unfurl::flatten
