// Candidate pin pairs for LSCM (see lscm_pins.hpp and lscm.hpp).
//
// The boundary loop used is the longest one (3D length), following the faces' orientation. With
// (a, b) its 3D diameter (the exact farthest pair, O(B²) over its B vertices; a the one met first
// in loop order):
//  - Farthest3d: (a, b).
//  - Geodesic: a two-sweep estimate of the farthest boundary pair along the surface: Dijkstra over
//    the edge graph (3D edge lengths) from a to the farthest boundary vertex g1, then from g1 to
//    the farthest boundary vertex g2; the pair (g1, g2).
//  - ArcHalfway / ArcHalfwayOther: a (resp. b) and the loop vertex half the loop's length away
//    along the boundary.
//  - CountHalfway: a and the loop vertex half the loop's vertex count away (libigl's rule, boundary
//    vertex k and k + B/2, with the loop started at a geometric vertex instead of the lowest index).
//  - Rotated: the same two rules from anchors at 1/8, 2/8 and 3/8 of the loop's length past a.
// Ties (equal distances) go to the first in loop order from the loop's lowest-index vertex: only
// exact ties depend on the numbering.

#include "lscm_pins.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <queue>
#include <string>
#include <utility>

#include "unfurl/core/error.hpp"

namespace unfurl::flatten::detail {
namespace {

constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();

/// The longest boundary loop (3D length), as a vertex cycle following the faces' orientation,
/// started at its lowest-index vertex.
std::vector<std::uint32_t> longestBoundaryLoop(const segment::Mesh& mesh) {
  std::vector<std::uint64_t> directed;
  directed.reserve(3 * mesh.faces.size());
  for (const auto& t : mesh.faces) {
    for (int k = 0; k < 3; ++k) directed.push_back((std::uint64_t(t[k]) << 32) | t[(k + 1) % 3]);
  }
  std::sort(directed.begin(), directed.end());
  std::vector<std::uint32_t> next(mesh.positions.size(), kNone);
  for (const std::uint64_t e : directed) {
    const std::uint64_t twin = (e << 32) | (e >> 32);
    if (!std::binary_search(directed.begin(), directed.end(), twin)) next[e >> 32] = std::uint32_t(e & 0xffffffffu);
  }
  std::vector<std::uint32_t> best;
  double bestLength = -1.0;
  std::vector<char> seen(mesh.positions.size(), 0);
  for (std::size_t s = 0; s < next.size(); ++s) {
    if (next[s] == kNone || seen[s]) continue;
    std::vector<std::uint32_t> loop;
    double length = 0.0;
    for (std::uint32_t v = std::uint32_t(s); v != kNone && !seen[v]; v = next[v]) {
      seen[v] = 1;
      loop.push_back(v);
      if (next[v] != kNone) length += norm(mesh.positions[next[v]] - mesh.positions[v]);
    }
    if (length > bestLength) {
      bestLength = length;
      best = std::move(loop);
    }
  }
  return best;
}

/// Dijkstra distances over the edge graph from `source` (3D edge lengths).
std::vector<double> graphDistances(const segment::Mesh& mesh, const std::vector<std::uint32_t>& offsets,
                                   const std::vector<std::uint32_t>& neighbours, std::uint32_t source) {
  std::vector<double> dist(mesh.positions.size(), std::numeric_limits<double>::infinity());
  using Item = std::pair<double, std::uint32_t>;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> queue;
  dist[source] = 0.0;
  queue.push({0.0, source});
  while (!queue.empty()) {
    const auto [d, v] = queue.top();
    queue.pop();
    if (d > dist[v]) continue;
    for (std::uint32_t k = offsets[v]; k < offsets[v + 1]; ++k) {
      const std::uint32_t w = neighbours[k];
      const double nd = d + norm(mesh.positions[w] - mesh.positions[v]);
      if (nd < dist[w]) {
        dist[w] = nd;
        queue.push({nd, w});
      }
    }
  }
  return dist;
}

}  // namespace

std::vector<PinCandidate> pinCandidates(const segment::Mesh& mesh, LscmPins strategy) {
  const std::vector<std::uint32_t> loop = longestBoundaryLoop(mesh);
  if (loop.empty()) throw TopologyError("lscm: the mesh is closed (no boundary edge); cut it open first");
  const std::size_t count = loop.size();
  const auto& p = mesh.positions;
  // 3D diameter of the loop's vertices.
  std::size_t ia = 0, ib = 0;
  double best = -1.0;
  for (std::size_t i = 0; i < count; ++i) {
    for (std::size_t j = i + 1; j < count; ++j) {
      const Vec3d d = p[loop[j]] - p[loop[i]];
      const double d2 = dot(d, d);
      if (d2 > best) {
        best = d2;
        ia = i;
        ib = j;
      }
    }
  }
  if (!(best > 0.0)) throw InvalidInputError("lscm: all boundary vertices are at the same 3D position");
  // Cumulative arc length along the loop.
  std::vector<double> arc(count + 1, 0.0);
  for (std::size_t k = 0; k < count; ++k) arc[k + 1] = arc[k] + norm(p[loop[(k + 1) % count]] - p[loop[k]]);
  const double length = arc[count];
  const auto arcHalfway = [&](std::size_t from) {
    // The loop vertex whose arc distance (forward) from `from` is closest to half the length.
    std::size_t bestK = from;
    double bestGap = std::numeric_limits<double>::infinity();
    for (std::size_t k = 0; k < count; ++k) {
      double forward = arc[k] - arc[from];
      if (forward < 0.0) forward += length;
      const double gap = std::abs(forward - 0.5 * length);
      if (gap < bestGap) {
        bestGap = gap;
        bestK = k;
      }
    }
    return bestK;
  };

  std::vector<PinCandidate> out;
  const auto add = [&](LscmPins s, std::uint32_t u, std::uint32_t v) {
    if (u == v || !(norm(p[u] - p[v]) > 0.0)) return;
    for (const PinCandidate& c : out) {
      if ((c.pins[0] == u && c.pins[1] == v) || (c.pins[0] == v && c.pins[1] == u)) return;
    }
    out.push_back({s, {u, v}});
  };
  const bool all = strategy == LscmPins::Best;
  if (all || strategy == LscmPins::Farthest3d) add(LscmPins::Farthest3d, loop[ia], loop[ib]);
  if (all || strategy == LscmPins::Geodesic) {
    std::vector<std::uint32_t> offsets(p.size() + 1, 0), neighbours;
    {
      std::vector<std::uint64_t> edges;
      edges.reserve(6 * mesh.faces.size());
      for (const auto& t : mesh.faces) {
        for (int k = 0; k < 3; ++k) {
          edges.push_back((std::uint64_t(t[k]) << 32) | t[(k + 1) % 3]);
          edges.push_back((std::uint64_t(t[(k + 1) % 3]) << 32) | t[k]);
        }
      }
      std::sort(edges.begin(), edges.end());
      edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
      neighbours.reserve(edges.size());
      for (const std::uint64_t e : edges) {
        ++offsets[(e >> 32) + 1];
        neighbours.push_back(std::uint32_t(e & 0xffffffffu));
      }
      for (std::size_t v = 0; v < p.size(); ++v) offsets[v + 1] += offsets[v];
    }
    const auto farthestOnLoop = [&](const std::vector<double>& dist) {
      std::size_t bestK = 0;
      for (std::size_t k = 1; k < count; ++k) {
        if (dist[loop[k]] > dist[loop[bestK]]) bestK = k;
      }
      return loop[bestK];
    };
    const std::uint32_t g1 = farthestOnLoop(graphDistances(mesh, offsets, neighbours, loop[ia]));
    const std::uint32_t g2 = farthestOnLoop(graphDistances(mesh, offsets, neighbours, g1));
    add(LscmPins::Geodesic, g1, g2);
  }
  if (all || strategy == LscmPins::ArcHalfway) add(LscmPins::ArcHalfway, loop[ia], loop[arcHalfway(ia)]);
  if (all || strategy == LscmPins::ArcHalfwayOther) add(LscmPins::ArcHalfwayOther, loop[ib], loop[arcHalfway(ib)]);
  if (all || strategy == LscmPins::CountHalfway) add(LscmPins::CountHalfway, loop[ia], loop[(ia + count / 2) % count]);
  if (all || strategy == LscmPins::Rotated) {
    for (int eighth = 1; eighth <= 3; ++eighth) {
      // The loop vertex closest to arc length eighth / 8 of the loop forward from a.
      double target = arc[ia] + length * eighth / 8.0;
      if (target >= length) target -= length;
      std::size_t anchor = 0;
      double gap = std::numeric_limits<double>::infinity();
      for (std::size_t k = 0; k < count; ++k) {
        const double g = std::abs(arc[k] - target);
        if (g < gap) {
          gap = g;
          anchor = k;
        }
      }
      add(LscmPins::Rotated, loop[anchor], loop[(anchor + count / 2) % count]);
      add(LscmPins::Rotated, loop[anchor], loop[arcHalfway(anchor)]);
    }
  }
  if (out.empty()) throw InvalidInputError("lscm: no usable pin pair on the boundary");
  return out;
}

}  // namespace unfurl::flatten::detail
