// Tutte / harmonic embedding with the boundary on a circle of the mesh's area (see tutte.hpp).
//
// Edge weights are summed per undirected edge over its (one or two) faces in increasing face order
// (directed edges sorted by key, stable), then the system L_II x_I = Σ_b w_ib x_b over the interior
// vertices (L the weighted graph Laplacian, SPD once the boundary is fixed) is solved for u and v
// at once (CHOLMOD). Everything is sequential or per-item: the result does not depend on threads.

#include "unfurl/flatten/tutte.hpp"

#include <Eigen/SparseCore>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "sparse_cholesky.hpp"
#include "unfurl/core/error.hpp"

namespace unfurl::flatten {
namespace {

constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();

double cotangent(Vec3d a, Vec3d b) {
  const double s = norm(cross(a, b));
  return s > 0.0 ? dot(a, b) / s : 0.0;
}

}  // namespace

const char* tutteWeightsName(TutteWeights weights) noexcept {
  switch (weights) {
    case TutteWeights::Uniform: return "tutte-uniform";
    case TutteWeights::CotanClamped: return "tutte-cotan";
  }
  return "unknown";
}

TutteResult tutteMap(const segment::Mesh& mesh, const TutteOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  const std::size_t n = mesh.vertexCount(), faceCount = mesh.faceCount();
  if (faceCount == 0) throw InvalidInputError("tutte: the mesh has no faces");
  if (!(options.minWeightFraction > 0.0)) throw InvalidInputError("tutte: minWeightFraction must be > 0");
  for (std::size_t f = 0; f < faceCount; ++f) {
    for (const std::uint32_t v : mesh.faces[f]) {
      if (v >= n) {
        throw InvalidInputError("tutte: face " + std::to_string(f) + " references vertex " + std::to_string(v) +
                                ", but the mesh has " + std::to_string(n) + " vertices");
      }
    }
  }
  options.progress.report(0.0, "tutte: boundary");

  // Directed edges (a → b) with the weight contribution of their face; sorted by (a, b).
  struct Directed {
    std::uint64_t key;
    double weight;
  };
  std::vector<Directed> directed;
  directed.reserve(3 * faceCount);
  double area = 0.0;
  for (const segment::Face& t : mesh.faces) {
    const Vec3d p[3] = {mesh.positions[t[0]], mesh.positions[t[1]], mesh.positions[t[2]]};
    area += 0.5 * norm(cross(p[1] - p[0], p[2] - p[0]));
    for (int k = 0; k < 3; ++k) {
      const int i = (k + 1) % 3, j = (k + 2) % 3;  // edge (i, j) opposite corner k
      const double w = options.weights == TutteWeights::Uniform ? 0.5 : 0.5 * cotangent(p[i] - p[k], p[j] - p[k]);
      directed.push_back({(std::uint64_t(t[i]) << 32) | t[j], w});
    }
  }
  if (!(area > 0.0) || !std::isfinite(area)) throw InvalidInputError("tutte: the mesh has zero or non-finite area");
  std::stable_sort(directed.begin(), directed.end(),
                   [](const Directed& a, const Directed& b) { return a.key < b.key; });
  const auto hasDirected = [&](std::uint64_t key) {
    const auto it = std::lower_bound(directed.begin(), directed.end(), key,
                                     [](const Directed& d, std::uint64_t k) { return d.key < k; });
    return it != directed.end() && it->key == key;
  };

  // Boundary: directed edges without a twin; next[a] = b.
  std::vector<std::uint32_t> next(n, kNone);
  std::size_t boundaryEdges = 0;
  for (const Directed& d : directed) {
    const std::uint64_t twin = (d.key << 32) | (d.key >> 32);
    if (!hasDirected(twin)) {
      next[d.key >> 32] = std::uint32_t(d.key & 0xffffffffu);
      ++boundaryEdges;
    }
  }
  std::uint32_t first = kNone;
  for (std::size_t v = 0; v < n && first == kNone; ++v) {
    if (next[v] != kNone) first = std::uint32_t(v);
  }
  if (first == kNone) throw TopologyError("tutte: the mesh is closed (no boundary loop)");
  std::vector<std::uint32_t> loop;
  for (std::uint32_t v = first; loop.size() <= boundaryEdges;) {
    loop.push_back(v);
    v = next[v];
    if (v == kNone) throw TopologyError("tutte: the boundary is not a closed loop (non-manifold?)");
    if (v == first) break;
  }
  if (loop.size() != boundaryEdges) {
    throw TopologyError("tutte: the mesh has more than one boundary loop (" + std::to_string(boundaryEdges) +
                        " boundary edges, the first loop has " + std::to_string(loop.size()) + "); fill holes first");
  }

  TutteResult result;
  result.uv.assign(n, Vec2d{0.0, 0.0});
  result.radius = std::sqrt(area / kPi);
  result.boundaryVertices = loop.size();
  std::vector<double> arc(loop.size() + 1, 0.0);
  for (std::size_t k = 0; k < loop.size(); ++k) {
    arc[k + 1] = arc[k] + norm(mesh.positions[loop[(k + 1) % loop.size()]] - mesh.positions[loop[k]]);
  }
  if (!(arc.back() > 0.0)) throw InvalidInputError("tutte: the boundary loop has zero length");
  std::vector<char> onBoundary(n, 0);
  for (std::size_t k = 0; k < loop.size(); ++k) {
    const double angle = 2.0 * kPi * arc[k] / arc.back();
    result.uv[loop[k]] = {result.radius * std::cos(angle), result.radius * std::sin(angle)};
    onBoundary[loop[k]] = 1;
  }

  // Undirected edge weights (a < b), summed in sorted order, clamped.
  struct Edge {
    std::uint32_t a, b;
    double w;
  };
  std::vector<Directed> undirected;
  undirected.reserve(directed.size());
  for (const Directed& d : directed) {
    const std::uint32_t a = std::uint32_t(d.key >> 32), b = std::uint32_t(d.key & 0xffffffffu);
    undirected.push_back({(std::uint64_t(std::min(a, b)) << 32) | std::max(a, b), d.weight});
  }
  std::stable_sort(undirected.begin(), undirected.end(),
                   [](const Directed& a, const Directed& b) { return a.key < b.key; });
  std::vector<Edge> edges;
  for (std::size_t k = 0; k < undirected.size();) {
    double w = 0.0;
    const std::uint64_t key = undirected[k].key;
    for (; k < undirected.size() && undirected[k].key == key; ++k) w += undirected[k].weight;
    edges.push_back({std::uint32_t(key >> 32), std::uint32_t(key & 0xffffffffu), w});
  }
  double mean = 0.0;
  for (const Edge& e : edges) mean += std::abs(e.w);
  mean /= double(edges.size());
  const double floor = options.minWeightFraction * (mean > 0.0 ? mean : 1.0);
  for (Edge& e : edges) {
    if (!(e.w >= floor)) {
      e.w = floor;
      ++result.clampedEdges;
    }
  }
  options.progress.check();

  // Interior unknowns.
  std::vector<std::uint32_t> index(n, kNone);
  std::vector<char> referenced(n, 0);
  for (const segment::Face& t : mesh.faces) {
    for (const std::uint32_t v : t) referenced[v] = 1;
  }
  std::uint32_t count = 0;
  for (std::size_t v = 0; v < n; ++v) {
    if (referenced[v] && !onBoundary[v]) index[v] = count++;
  }
  if (count > 0) {
    std::vector<Eigen::Triplet<double>> triplets;
    triplets.reserve(3 * edges.size() + count);
    Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(Eigen::Index(count), 2);
    std::vector<double> diagonal(count, 0.0);
    for (const Edge& e : edges) {
      const std::uint32_t ia = index[e.a], ib = index[e.b];
      if (ia != kNone) diagonal[ia] += e.w;
      if (ib != kNone) diagonal[ib] += e.w;
      if (ia != kNone && ib != kNone) {
        triplets.emplace_back(int(std::max(ia, ib)), int(std::min(ia, ib)), -e.w);
      } else if (ia != kNone) {
        rhs(ia, 0) += e.w * result.uv[e.b].x;
        rhs(ia, 1) += e.w * result.uv[e.b].y;
      } else if (ib != kNone) {
        rhs(ib, 0) += e.w * result.uv[e.a].x;
        rhs(ib, 1) += e.w * result.uv[e.a].y;
      }
    }
    for (std::uint32_t i = 0; i < count; ++i) triplets.emplace_back(int(i), int(i), diagonal[i]);
    Eigen::SparseMatrix<double> lower(static_cast<Eigen::Index>(count), static_cast<Eigen::Index>(count));
    lower.setFromTriplets(triplets.begin(), triplets.end());
    options.progress.report(0.3, "tutte: factorizing");
    detail::SparseCholesky cholesky;
    cholesky.analyze(lower);
    cholesky.factorize(lower);
    const Eigen::MatrixXd x = cholesky.solve(rhs);
    if (!x.allFinite()) throw SolverError("tutte: the solution is not finite");
    for (std::size_t v = 0; v < n; ++v) {
      if (index[v] != kNone) result.uv[v] = {x(index[v], 0), x(index[v], 1)};
    }
  }
  options.progress.report(1.0, "tutte: done");
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace unfurl::flatten
