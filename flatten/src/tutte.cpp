// Tutte embeddings (see tutte.hpp).

#include "tutte.hpp"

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

}  // namespace unfurl::flatten::detail
