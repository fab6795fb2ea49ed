// Candidate pin pairs for LSCM (see lscm_pins.hpp and lscm.hpp).
//
// The boundary loop used is the longest one (3D length), following the faces' orientation. With
// (a, b) its 3D diameter (the exact farthest pair, O(B²) over its B vertices; a the endpoint
// farther from the mesh's area centroid):
//  - Farthest3d: (a, b).
//  - Geodesic: a two-sweep estimate of the farthest boundary pair along the surface: Dijkstra over
//    the edge graph (3D edge lengths) from a to the farthest boundary vertex g1, then from g1 to
//    the farthest boundary vertex g2; the pair (g1, g2).
//  - ArcHalfway / ArcHalfwayOther: a (resp. b) and the loop vertex half the loop's length away
//    along the boundary.
//  - CountHalfway: a and the loop vertex half the loop's vertex count away (libigl's rule, boundary
//    vertex k and k + B/2, with the loop started at a geometric vertex instead of the lowest index).
//  - Rotated: the same two rules from anchors at 1/8, 2/8 and 3/8 of the loop's length past a.
// Near-ties (keys equal to a relative 1e-9, e.g. the many diameters of a circular boundary, whose
// order rounding would decide) go to the vertex or pair farther from the mesh's area centroid, so
// the choice depends on the geometry only (unless that is tied as well: a symmetric mesh).

#include "lscm_pins.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <numeric>
#include <queue>
#include <string>
#include <utility>

#include "unfurl/core/error.hpp"

namespace unfurl::flatten::detail {
namespace {

constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();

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

std::vector<PinCandidate> pinCandidates(const segment::Mesh& mesh, LscmPins strategy,
                                        const std::vector<std::uint32_t>& loop) {
  if (loop.empty()) throw TopologyError("lscm: the mesh is closed (no boundary edge); cut it open first");
  const std::size_t count = loop.size();
  const auto& p = mesh.positions;
  // The area centroid: the secondary key that breaks near-ties (relative 1e-9) geometrically.
  Vec3d centroid{0.0, 0.0, 0.0};
  double area = 0.0;
  for (const auto& t : mesh.faces) {
    const double a = 0.5 * norm(cross(p[t[1]] - p[t[0]], p[t[2]] - p[t[0]]));
    centroid += (p[t[0]] + p[t[1]] + p[t[2]]) * (a / 3.0);
    area += a;
  }
  if (area > 0.0) centroid = centroid / area;
  const auto spread = [&](std::uint32_t v) { return norm(p[v] - centroid); };
  // Whether (key, secondary) beats (bestKey, bestSecondary): a larger key by more than a relative
  // 1e-9, or a near-tied key and a larger secondary.
  const auto beats = [](double key, double secondary, double bestKey, double bestSecondary) {
    if (key > bestKey * (1.0 + 1e-9) + 1e-300) return true;
    return key >= bestKey * (1.0 - 1e-9) && secondary > bestSecondary;
  };
  // 3D diameter of the loop's vertices (near-ties: the pair farther from the centroid); a is the
  // endpoint farther from the centroid.
  std::size_t ia = 0, ib = 0;
  double best = -1.0, bestSpread = -1.0;
  for (std::size_t i = 0; i < count; ++i) {
    for (std::size_t j = i + 1; j < count; ++j) {
      const Vec3d d = p[loop[j]] - p[loop[i]];
      const double d2 = dot(d, d), sp = spread(loop[i]) + spread(loop[j]);
      if (beats(d2, sp, best, bestSpread)) {
        // Keep the best key itself (not a near-tied smaller one) as the reference.
        best = std::max(best, d2);
        bestSpread = sp;
        ia = i;
        ib = j;
      }
    }
  }
  if (!(best > 0.0)) throw InvalidInputError("lscm: all boundary vertices are at the same 3D position");
  if (spread(loop[ib]) > spread(loop[ia])) std::swap(ia, ib);
  // Cumulative arc length along the loop.
  std::vector<double> arc(count + 1, 0.0);
  for (std::size_t k = 0; k < count; ++k) arc[k + 1] = arc[k] + norm(p[loop[(k + 1) % count]] - p[loop[k]]);
  const double length = arc[count];
  // The loop vertex nearest to arc length `target` (in [0, length)); near-ties: farther from the
  // centroid.
  const auto nearestToArc = [&](double target) {
    const double tolerance = 1e-9 * length;
    std::size_t bestK = 0;
    double bestGap = std::numeric_limits<double>::infinity(), bestSecondary = -1.0;
    for (std::size_t k = 0; k < count; ++k) {
      double gap = std::abs(arc[k] - target);
      gap = std::min(gap, length - gap);
      const bool closer = gap < bestGap - tolerance;
      if (closer || (gap <= bestGap + tolerance && spread(loop[k]) > bestSecondary)) {
        bestGap = std::min(bestGap, gap);
        bestSecondary = spread(loop[k]);
        bestK = k;
      }
    }
    return bestK;
  };
  const auto arcHalfway = [&](std::size_t from) {
    double target = arc[from] + 0.5 * length;
    if (target >= length) target -= length;
    return nearestToArc(target);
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
    // Each vertex's neighbours through its faces, by counting (an interior edge appears twice:
    // the distances are the same, one relaxation more).
    std::vector<std::uint32_t> offsets(p.size() + 1, 0), neighbours(6 * mesh.faces.size());
    for (const auto& t : mesh.faces) {
      for (int k = 0; k < 3; ++k) offsets[t[k] + 1] += 2;
    }
    std::partial_sum(offsets.begin(), offsets.end(), offsets.begin());
    {
      std::vector<std::uint32_t> cursor(offsets.begin(), offsets.end() - 1);
      for (const auto& t : mesh.faces) {
        for (int k = 0; k < 3; ++k) {
          neighbours[cursor[t[k]]++] = t[(k + 1) % 3];
          neighbours[cursor[t[k]]++] = t[(k + 2) % 3];
        }
      }
    }
    const auto farthestOnLoop = [&](const std::vector<double>& dist) {
      std::size_t bestK = 0;
      double bestKey = -1.0, bestSecondary = -1.0;
      for (std::size_t k = 0; k < count; ++k) {
        if (beats(dist[loop[k]], spread(loop[k]), bestKey, bestSecondary)) {
          bestKey = std::max(bestKey, dist[loop[k]]);
          bestSecondary = spread(loop[k]);
          bestK = k;
        }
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
      const std::size_t anchor = nearestToArc(target);
      add(LscmPins::Rotated, loop[anchor], loop[(anchor + count / 2) % count]);
      add(LscmPins::Rotated, loop[anchor], loop[arcHalfway(anchor)]);
    }
  }
  if (out.empty()) throw InvalidInputError("lscm: no usable pin pair on the boundary");
  return out;
}

}  // namespace unfurl::flatten::detail
