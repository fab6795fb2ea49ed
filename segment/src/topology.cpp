#include "unfurl/segment/topology.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <queue>
#include <string>
#include <utility>
#include <vector>

#include "unfurl/core/error.hpp"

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

std::vector<std::uint8_t> edgeFaceCounts(const Mesh& mesh) {
  const std::size_t n = mesh.positions.size(), faceCount = mesh.faces.size();
  // Each vertex's faces (a face listed once per distinct vertex), by counting.
  std::vector<std::uint32_t> first(n + 1, 0);
  for (std::size_t f = 0; f < faceCount; ++f) {
    const Face& t = mesh.faces[f];
    for (int k = 0; k < 3; ++k) {
      if (t[k] >= n) {
        throw InvalidInputError("face " + std::to_string(f) + " uses vertex " + std::to_string(t[k]) + " of " +
                                std::to_string(n));
      }
      if ((k > 0 && t[k] == t[0]) || (k == 2 && t[2] == t[1])) continue;
      ++first[t[k] + 1];
    }
  }
  std::partial_sum(first.begin(), first.end(), first.begin());
  std::vector<std::uint32_t> faceOf(first[n]);
  {
    std::vector<std::uint32_t> cursor(first.begin(), first.end() - 1);
    for (std::size_t f = 0; f < faceCount; ++f) {
      const Face& t = mesh.faces[f];
      for (int k = 0; k < 3; ++k) {
        if ((k > 0 && t[k] == t[0]) || (k == 2 && t[2] == t[1])) continue;
        faceOf[cursor[t[k]]++] = std::uint32_t(f);
      }
    }
  }
  std::vector<std::uint8_t> counts(3 * faceCount, 0);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, faceCount, 4096), [&](const tbb::blocked_range<std::size_t>& r) {
    for (std::size_t f = r.begin(); f != r.end(); ++f) {
      const Face& t = mesh.faces[f];
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t a = t[k], b = t[(k + 1) % 3];
        if (a == b) continue;  // a repeated index: no edge
        unsigned c = 0;
        for (std::uint32_t i = first[a]; i < first[a + 1]; ++i) {
          const Face& u = mesh.faces[faceOf[i]];
          c += u[0] == b || u[1] == b || u[2] == b;
        }
        counts[3 * f + std::size_t(k)] = std::uint8_t(std::min(c, 255u));
      }
    }
  });
  return counts;
}

std::vector<std::uint8_t> interiorVertexFlags(const Mesh& mesh) {
  const std::vector<std::uint8_t> counts = edgeFaceCounts(mesh);
  std::vector<std::uint8_t> interior(mesh.positions.size(), 0), notInterior(mesh.positions.size(), 0);
  for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
    const Face& t = mesh.faces[f];
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t a = t[k], b = t[(k + 1) % 3];
      interior[a] = 1;  // used
      if (counts[3 * f + std::size_t(k)] != 2) notInterior[a] = notInterior[b] = 1;
    }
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
