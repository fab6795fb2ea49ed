#include "unfurl/segment/topology.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <queue>
#include <utility>
#include <vector>

namespace unfurl::segment {

std::size_t faceComponents(const Mesh& mesh, std::vector<std::uint32_t>* faceLabels) {
  std::vector<std::uint32_t> parent(mesh.positions.size());
  std::iota(parent.begin(), parent.end(), 0u);
  const auto find = [&parent](std::uint32_t v) {
    while (parent[v] != v) v = parent[v] = parent[parent[v]];
    return v;
  };
  for (const Face& t : mesh.faces) {
    for (int k = 1; k < 3; ++k) {
      const std::uint32_t a = find(t[0]), b = find(t[k]);
      if (a != b) parent[std::max(a, b)] = std::min(a, b);
    }
  }
  constexpr std::uint32_t kNone = 0xffffffffu;
  std::vector<std::uint32_t> labelOfRoot(mesh.positions.size(), kNone);
  std::size_t count = 0;
  if (faceLabels) faceLabels->resize(mesh.faces.size());
  for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
    std::uint32_t& label = labelOfRoot[find(mesh.faces[f][0])];
    if (label == kNone) label = std::uint32_t(count++);
    if (faceLabels) (*faceLabels)[f] = label;
  }
  return count;
}

std::vector<std::uint8_t> interiorVertexFlags(const Mesh& mesh) {
  std::vector<std::uint64_t> keys;
  keys.reserve(mesh.faces.size() * 3);
  for (const Face& t : mesh.faces) {
    for (int k = 0; k < 3; ++k) {
      const std::uint64_t a = t[k], b = t[(k + 1) % 3];
      keys.push_back(a < b ? (a << 32) | b : (b << 32) | a);
    }
  }
  std::sort(keys.begin(), keys.end());
  std::vector<std::uint8_t> interior(mesh.positions.size(), 0), notInterior(mesh.positions.size(), 0);
  for (std::size_t i = 0; i < keys.size();) {
    std::size_t j = i;
    while (j < keys.size() && keys[j] == keys[i]) ++j;
    const auto a = std::uint32_t(keys[i] >> 32), b = std::uint32_t(keys[i] & 0xffffffffu);
    interior[a] = interior[b] = 1;  // used
    if (j - i != 2) notInterior[a] = notInterior[b] = 1;
    i = j;
  }
  for (std::size_t v = 0; v < interior.size(); ++v) interior[v] = interior[v] && !notInterior[v];
  return interior;
}

std::vector<double> boundaryDistances(const Mesh& m) {
  const std::size_t n = m.vertexCount();
  std::vector<std::vector<std::pair<std::uint32_t, double>>> adjacent(n);
  for (const Face& f : m.faces) {
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t a = f[std::size_t(k)], b = f[std::size_t((k + 1) % 3)];
      const double len = norm(m.positions[a] - m.positions[b]);
      adjacent[a].push_back({b, len});
      adjacent[b].push_back({a, len});
    }
  }
  const std::vector<std::uint8_t> interior = interiorVertexFlags(m);
  std::vector<double> dist(n, std::numeric_limits<double>::infinity());
  using Item = std::pair<double, std::uint32_t>;
  std::priority_queue<Item, std::vector<Item>, std::greater<>> queue;
  for (std::uint32_t v = 0; v < n; ++v) {
    if (!adjacent[v].empty() && !interior[v]) {
      dist[v] = 0.0;
      queue.push({0.0, v});
    }
  }
  while (!queue.empty()) {
    const auto [d, v] = queue.top();
    queue.pop();
    if (d > dist[v]) continue;
    for (const auto& [w, len] : adjacent[v]) {
      if (d + len < dist[w]) {
        dist[w] = d + len;
        queue.push({dist[w], w});
      }
    }
  }
  for (double& d : dist) {
    if (!std::isfinite(d)) d = 0.0;  // unreferenced, or a closed surface (no boundary)
  }
  return dist;
}

}  // namespace unfurl::segment
