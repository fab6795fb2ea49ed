// Local untangling and the multi-loop Tutte disk of the repair fallback (see untangle.hpp).

#include "untangle.hpp"

#include <Eigen/SparseCore>
#include <algorithm>
#include <cmath>
#include <limits>

#include "sparse_cholesky.hpp"
#include "unfurl/core/error.hpp"

namespace unfurl::flatten::detail {

namespace {

std::vector<std::uint64_t> uniqueEdges(const segment::Mesh& mesh) {
  std::vector<std::uint64_t> keys;
  keys.reserve(3 * mesh.faces.size());
  for (const segment::Face& t : mesh.faces) {
    for (int c = 0; c < 3; ++c) {
      const std::uint64_t a = t[c], b = t[(c + 1) % 3];
      keys.push_back(a < b ? (a << 32) | b : (b << 32) | a);
    }
  }
  std::sort(keys.begin(), keys.end());
  keys.erase(std::unique(keys.begin(), keys.end()), keys.end());
  return keys;
}

}  // namespace

void tutteRelax(const segment::Mesh& mesh, std::vector<Vec2d>& uv, const std::vector<std::uint8_t>& free) {
  const std::size_t n = mesh.positions.size();
  std::vector<std::int64_t> index(n, -1);
  Eigen::Index count = 0;
  for (std::size_t v = 0; v < n; ++v) {
    if (free[v]) index[v] = count++;
  }
  if (count == 0) return;
  std::vector<double> degree(std::size_t(count), 0.0);
  Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(count, 2);
  std::vector<Eigen::Triplet<double>> triplets;
  for (const std::uint64_t key : uniqueEdges(mesh)) {
    const auto a = std::uint32_t(key >> 32), b = std::uint32_t(key & 0xffffffffu);
    for (const auto [p, q] : {std::pair{a, b}, std::pair{b, a}}) {
      if (index[p] < 0) continue;
      degree[std::size_t(index[p])] += 1.0;
      if (index[q] < 0) {
        rhs(index[p], 0) += uv[q].x;
        rhs(index[p], 1) += uv[q].y;
      } else if (index[p] > index[q]) {
        triplets.emplace_back(index[p], index[q], -1.0);
      }
    }
  }
  for (Eigen::Index i = 0; i < count; ++i) triplets.emplace_back(i, i, degree[std::size_t(i)]);
  Eigen::SparseMatrix<double> lower(count, count);
  lower.setFromTriplets(triplets.begin(), triplets.end());
  SparseCholesky solver;
  solver.analyze(lower);
  solver.factorize(lower);
  const Eigen::MatrixXd x = solver.solve(rhs);
  for (std::size_t v = 0; v < n; ++v) {
    if (index[v] >= 0) uv[v] = {x(index[v], 0), x(index[v], 1)};
  }
}

std::vector<Vec2d> tutteDisk(const segment::Mesh& mesh) {
  const std::size_t n = mesh.positions.size();
  // Boundary half-edges a → b (no twin b → a); next[a] = b.
  std::vector<std::uint64_t> directed;
  directed.reserve(3 * mesh.faces.size());
  for (const auto& t : mesh.faces) {
    for (int k = 0; k < 3; ++k) directed.push_back((std::uint64_t(t[k]) << 32) | t[(k + 1) % 3]);
  }
  std::sort(directed.begin(), directed.end());
  constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();
  std::vector<std::uint32_t> next(n, kNone);
  for (const std::uint64_t e : directed) {
    const std::uint64_t twin = (e << 32) | (e >> 32);
    if (!std::binary_search(directed.begin(), directed.end(), twin)) next[e >> 32] = std::uint32_t(e & 0xffffffffu);
  }
  // The longest loop (in 3D length).
  std::vector<std::uint8_t> seen(n, 0);
  std::vector<std::uint32_t> best;
  double bestLength = -1.0;
  for (std::uint32_t start = 0; start < n; ++start) {
    if (next[start] == kNone || seen[start]) continue;
    std::vector<std::uint32_t> loop;
    double length = 0.0;
    for (std::uint32_t v = start; !seen[v] && v != kNone; v = next[v]) {
      seen[v] = 1;
      loop.push_back(v);
      if (next[v] != kNone) length += norm(mesh.positions[next[v]] - mesh.positions[v]);
    }
    if (length > bestLength) {
      bestLength = length;
      best = std::move(loop);
    }
  }
  if (best.size() < 3) throw TopologyError("tutte embedding: the mesh has no boundary loop");
  const double radius = std::sqrt(segment::totalArea(mesh) / kPi);
  std::vector<Vec2d> uv(n, Vec2d{});
  std::vector<std::uint8_t> free(n, 1);
  double along = 0.0;
  for (std::size_t i = 0; i < best.size(); ++i) {
    const double angle = 2.0 * kPi * along / bestLength;
    uv[best[i]] = {radius * std::cos(angle), radius * std::sin(angle)};
    free[best[i]] = 0;
    along += norm(mesh.positions[best[(i + 1) % best.size()]] - mesh.positions[best[i]]);
  }
  tutteRelax(mesh, uv, free);
  return uv;
}

UntangleReport untangle(const segment::Mesh& mesh, std::vector<Vec2d>& uv, int rings, int maxRounds) {
  const std::size_t n = mesh.positions.size();
  auto flippedFaces = [&] {
    std::vector<std::uint32_t> list;
    for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
      const auto& t = mesh.faces[f];
      const Vec2d a = uv[t[1]] - uv[t[0]], b = uv[t[2]] - uv[t[0]];
      if (!(a.x * b.y - a.y * b.x > 0.0)) list.push_back(std::uint32_t(f));
    }
    return list;
  };
  UntangleReport report;
  std::vector<std::uint32_t> flipped = flippedFaces();
  report.flippedBefore = report.flippedAfter = flipped.size();
  if (flipped.empty()) return report;
  // Mesh boundary vertices (on an edge with one face) stay where they are.
  std::vector<std::uint8_t> onBoundary(n, 0);
  {
    std::vector<std::uint64_t> keys;
    for (const auto& t : mesh.faces) {
      for (int c = 0; c < 3; ++c) {
        const std::uint64_t a = t[c], b = t[(c + 1) % 3];
        keys.push_back(a < b ? (a << 32) | b : (b << 32) | a);
      }
    }
    std::sort(keys.begin(), keys.end());
    for (std::size_t i = 0; i < keys.size();) {
      std::size_t j = i;
      while (j < keys.size() && keys[j] == keys[i]) ++j;
      if (j - i == 1) onBoundary[keys[i] >> 32] = onBoundary[keys[i] & 0xffffffffu] = 1;
      i = j;
    }
  }
  std::vector<std::vector<std::uint32_t>> facesOf(n);
  for (std::uint32_t f = 0; f < mesh.faces.size(); ++f) {
    for (auto v : mesh.faces[f]) facesOf[v].push_back(f);
  }
  for (int round = 0; round < maxRounds && !flipped.empty(); ++round) {
    const int grow = rings << round;
    // Region: vertices of flipped faces grown by `grow` rings through faces.
    std::vector<std::uint8_t> inRegion(n, 0);
    std::vector<std::uint32_t> frontier;
    for (std::uint32_t f : flipped) {
      for (auto v : mesh.faces[f]) {
        if (!inRegion[v]) inRegion[v] = 1, frontier.push_back(v);
      }
    }
    for (int r = 0; r < grow; ++r) {
      std::vector<std::uint32_t> next;
      for (std::uint32_t v : frontier) {
        for (std::uint32_t f : facesOf[v]) {
          for (auto w : mesh.faces[f]) {
            if (!inRegion[w]) inRegion[w] = 1, next.push_back(w);
          }
        }
      }
      frontier = std::move(next);
    }
    // Free: region vertices all of whose neighbours are in the region (the outermost ring is the
    // fixed rim), not on the mesh boundary.
    std::vector<std::uint8_t> free(n, 0);
    std::size_t freeCount = 0;
    for (std::uint32_t v = 0; v < n; ++v) {
      if (!inRegion[v] || onBoundary[v]) continue;
      bool inner = true;
      for (std::uint32_t f : facesOf[v]) {
        for (auto w : mesh.faces[f]) inner = inner && inRegion[w];
      }
      if (inner) free[v] = 1, ++freeCount;
    }
    ++report.rounds;
    report.rings = grow;
    if (freeCount == 0) continue;
    std::vector<Vec2d> trial = uv;
    tutteRelax(mesh, trial, free);
    std::swap(uv, trial);
    const std::vector<std::uint32_t> after = flippedFaces();
    if (after.size() > flipped.size()) {  // worse (a non-convex rim): keep the previous map, grow
      std::swap(uv, trial);
      continue;
    }
    report.movedVertices += freeCount;
    flipped = after;
  }
  report.flippedAfter = flipped.size();
  return report;
}

}  // namespace unfurl::flatten::detail
