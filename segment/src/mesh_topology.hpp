#pragma once
// Internal (not installed): index-soup topology shared by diagnostics.cpp, cleanup.cpp and
// normals.cpp. Header only, everything inline. Works on any triangle soup: repeated indices,
// edges with one, two or many faces, inconsistent orientation.
//
// Conventions: half-edge h = 3·f + c runs from faces[f][c] to faces[f][(c + 1) % 3]; corner
// 3·f + c is face f seen from its vertex faces[f][c]. Edges are unordered vertex pairs
// {lo, hi} with lo < hi, numbered in ascending (lo, hi) order. Half-edges whose two ends are the
// same vertex (a repeated index) belong to no edge.

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <numeric>
#include <string>
#include <string_view>
#include <vector>

#include "unfurl/core/error.hpp"
#include "unfurl/core/math.hpp"
#include "unfurl/segment/mesh.hpp"

namespace unfurl::segment::topology {

inline constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();

/// A face is degenerate when it repeats an index or its area is below this × (mean edge length)².
inline constexpr double kDegenerateAreaFactor = 1e-12;

/// Buckets up to this size are sorted by insertion sort (they are tiny in real meshes).
inline constexpr std::size_t kInsertionSortLimit = 32;

/// \throw InvalidInputError naming `what` and the first face index that is out of range, or
/// OutOfMemoryError when the face count does not fit the 32-bit half-edge numbering.
inline void checkFaces(const std::vector<Face>& faces, std::size_t vertexCount, std::string_view what) {
  if (faces.size() > (std::numeric_limits<std::uint32_t>::max() - 3) / 3) {
    throw OutOfMemoryError(std::string(what) + ": " + std::to_string(faces.size()) +
                           " faces exceed the supported maximum of " +
                           std::to_string((std::numeric_limits<std::uint32_t>::max() - 3) / 3));
  }
  if (vertexCount >= kNone) {
    throw OutOfMemoryError(std::string(what) + ": " + std::to_string(vertexCount) +
                           " vertices exceed the 32-bit index range");
  }
  for (std::size_t f = 0; f < faces.size(); ++f) {
    for (int c = 0; c < 3; ++c) {
      if (faces[f][c] >= vertexCount) {
        throw InvalidInputError(std::string(what) + ": face " + std::to_string(f) + " references vertex " +
                                std::to_string(faces[f][c]) + ", but there are " + std::to_string(vertexCount) +
                                " vertices");
      }
    }
  }
}

inline std::uint32_t halfedgeFrom(const std::vector<Face>& faces, std::uint32_t h) { return faces[h / 3][h % 3]; }
inline std::uint32_t halfedgeTo(const std::vector<Face>& faces, std::uint32_t h) {
  return faces[h / 3][(h % 3 + 1) % 3];
}
/// The next corner (and half-edge) of the same face: where half-edge h ends.
inline std::uint32_t nextCorner(std::uint32_t h) { return 3 * (h / 3) + (h % 3 + 1) % 3; }

inline bool hasRepeatedIndex(const Face& f) { return f[0] == f[1] || f[1] == f[2] || f[0] == f[2]; }

/// Disjoint sets over 0..n-1 with path halving. The root of a set is always its lowest element,
/// so results do not depend on the order of unite() calls.
class UnionFind {
public:
  explicit UnionFind(std::size_t n) : m_parent(n) { std::iota(m_parent.begin(), m_parent.end(), std::uint32_t{0}); }

  std::uint32_t find(std::uint32_t x) {
    while (m_parent[x] != x) {
      m_parent[x] = m_parent[m_parent[x]];
      x = m_parent[x];
    }
    return x;
  }
  void unite(std::uint32_t a, std::uint32_t b) {
    a = find(a);
    b = find(b);
    if (a < b) {
      m_parent[b] = a;
    } else if (b < a) {
      m_parent[a] = b;
    }
  }

private:
  std::vector<std::uint32_t> m_parent;
};

/// Stable insertion sort for the tiny buckets of the counting sorts below; std::stable_sort for
/// large ones. Keys are compared with operator<.
template <typename T>
void sortBucket(T* begin, T* end) {
  if (std::size_t(end - begin) > kInsertionSortLimit) {
    std::stable_sort(begin, end);
    return;
  }
  for (T* i = begin + 1; i < end; ++i) {
    const T key = *i;
    T* j = i;
    while (j > begin && key < *(j - 1)) {
      *j = *(j - 1);
      --j;
    }
    *j = key;
  }
}

/// Unique undirected edges and, per half-edge, its partner across a two-face edge.
struct EdgeTable {
  std::vector<std::array<std::uint32_t, 2>> ends;  ///< {lo, hi} per edge, ascending
  std::vector<std::uint8_t> faces;                 ///< per edge: its number of half-edges, saturating at 255
  std::vector<std::uint32_t> mate;    ///< per half-edge: the other half-edge of a two-half-edge edge, else kNone
  std::vector<std::uint8_t> forward;  ///< per half-edge: 1 if it runs from lo to hi

  std::size_t size() const noexcept { return ends.size(); }
  /// 1 = boundary, 2 = interior, more = non-manifold (saturates at 255).
  unsigned faceCount(std::size_t e) const noexcept { return faces[e]; }
};

/// Builds the edge table by a two-level bucket sort of the half-edges on (lo, hi): first into at
/// most 2^kCoarseBits ranges of lo (few write streams, so the scatter stays cache friendly), then
/// within each range by lo (a range fits in cache), then a tiny sort on hi. No hashing, no
/// per-element allocation; the result is ordered, hence deterministic.
inline EdgeTable buildEdgeTable(const std::vector<Face>& faces, std::size_t vertexCount) {
  constexpr unsigned kCoarseBits = 11;
  struct HalfedgeKey {
    std::uint32_t lo, hi, h;
  };
  EdgeTable table;
  const std::uint32_t halfedgeCount = std::uint32_t(faces.size() * 3);
  table.mate.assign(halfedgeCount, kNone);
  table.forward.assign(halfedgeCount, 0);
  if (faces.empty() || vertexCount == 0) return table;

  const unsigned vertexBits = unsigned(std::bit_width(std::max<std::size_t>(vertexCount, 2) - 1));
  const unsigned shift = vertexBits > kCoarseBits ? vertexBits - kCoarseBits : 0;
  const std::size_t coarseCount = ((vertexCount - 1) >> shift) + 1;
  std::vector<std::uint32_t> coarseOffset(coarseCount + 1, 0);
  for (std::uint32_t h = 0; h < halfedgeCount; ++h) {
    const std::uint32_t a = halfedgeFrom(faces, h), b = halfedgeTo(faces, h);
    table.forward[h] = std::uint8_t(a < b);
    if (a != b) ++coarseOffset[(std::min(a, b) >> shift) + 1];
  }
  std::partial_sum(coarseOffset.begin(), coarseOffset.end(), coarseOffset.begin());
  const std::size_t keyCount = coarseOffset.back();
  std::vector<HalfedgeKey> coarse(keyCount);
  {
    std::vector<std::uint32_t> cursor(coarseOffset.begin(), coarseOffset.end() - 1);
    for (std::uint32_t h = 0; h < halfedgeCount; ++h) {
      const std::uint32_t a = halfedgeFrom(faces, h), b = halfedgeTo(faces, h);
      if (a == b) continue;
      const std::uint32_t lo = std::min(a, b);
      coarse[cursor[lo >> shift]++] = {lo, std::max(a, b), h};
    }
  }

  // Per coarse bucket: (hi << 32 | h) per half-edge, grouped by lo (h ascending within a lo
  // before the tiny sort), in a scratch buffer the size of the largest bucket.
  std::uint32_t largestBucket = 0;
  for (std::size_t bucket = 0; bucket < coarseCount; ++bucket) {
    largestBucket = std::max(largestBucket, coarseOffset[bucket + 1] - coarseOffset[bucket]);
  }
  std::vector<std::uint64_t> keys(largestBucket);
  std::vector<std::uint32_t> fine((std::size_t(1) << shift) + 1, 0);
  // An upper bound: reserved pages that are never touched cost nothing, a regrowth costs a copy.
  table.ends.reserve(keyCount);
  table.faces.reserve(keyCount);
  for (std::size_t bucket = 0; bucket < coarseCount; ++bucket) {
    const std::uint32_t begin = coarseOffset[bucket], end = coarseOffset[bucket + 1];
    if (begin == end) continue;
    const std::uint32_t base = std::uint32_t(bucket << shift);
    const std::size_t range = std::min<std::size_t>(std::size_t(1) << shift, vertexCount - base);
    std::fill(fine.begin(), fine.begin() + range + 1, 0);
    for (std::uint32_t i = begin; i < end; ++i) ++fine[coarse[i].lo - base + 1];
    std::partial_sum(fine.begin(), fine.begin() + range + 1, fine.begin());
    for (std::uint32_t i = begin; i < end; ++i) {
      const HalfedgeKey& k = coarse[i];
      keys[fine[k.lo - base]++] = (std::uint64_t(k.hi) << 32) | k.h;
    }
    // fine[l] is now the end of lo = base + l (and the begin of the next one).
    std::uint32_t loBegin = 0;
    for (std::size_t l = 0; l < range; ++l) {
      const std::uint32_t loEnd = fine[l];
      sortBucket(keys.data() + loBegin, keys.data() + loEnd);
      for (std::uint32_t i = loBegin; i < loEnd;) {
        const std::uint32_t hi = std::uint32_t(keys[i] >> 32);
        std::uint32_t j = i + 1;
        while (j < loEnd && std::uint32_t(keys[j] >> 32) == hi) ++j;
        table.ends.push_back({std::uint32_t(base + l), hi});
        table.faces.push_back(std::uint8_t(std::min<std::uint32_t>(j - i, 255)));
        if (j - i == 2) {
          const std::uint32_t h0 = std::uint32_t(keys[i]), h1 = std::uint32_t(keys[i + 1]);
          table.mate[h0] = h1;
          table.mate[h1] = h0;
        }
        i = j;
      }
      loBegin = loEnd;
    }
  }
  return table;
}

/// Per vertex: whether any face references it.
inline std::vector<std::uint8_t> referencedVertices(const std::vector<Face>& faces, std::size_t vertexCount) {
  std::vector<std::uint8_t> referenced(vertexCount, 0);
  for (const Face& f : faces) referenced[f[0]] = referenced[f[1]] = referenced[f[2]] = 1;
  return referenced;
}

/// Connected components through shared vertices.
struct Components {
  std::vector<std::uint32_t> ofVertex;  ///< kNone for unreferenced vertices
  std::size_t count = 0;                ///< numbered in order of their lowest vertex
  std::uint32_t ofFace(const std::vector<Face>& faces, std::size_t f) const { return ofVertex[faces[f][0]]; }
};

inline Components findComponents(const std::vector<Face>& faces, std::size_t vertexCount) {
  UnionFind sets(vertexCount);
  for (const Face& f : faces) {
    sets.unite(f[0], f[1]);
    sets.unite(f[0], f[2]);
  }
  const std::vector<std::uint8_t> referenced = referencedVertices(faces, vertexCount);
  Components components;
  components.ofVertex.assign(vertexCount, kNone);
  for (std::uint32_t v = 0; v < vertexCount; ++v) {
    if (!referenced[v]) continue;
    const std::uint32_t root = sets.find(v);
    // The root is the lowest vertex of its set, so it was numbered before any other member.
    if (root == v) components.ofVertex[v] = std::uint32_t(components.count++);
    components.ofVertex[v] = components.ofVertex[root];
  }
  return components;
}

/// A consistent orientation found by breadth-first search over faces across edges with exactly
/// two faces. A patch is a maximal set of faces connected that way.
struct Orientation {
  std::vector<std::uint8_t> flipped;             ///< per face: reverse it to be consistent
  std::vector<std::uint32_t> patchOf;            ///< per face
  std::vector<std::uint8_t> patchContradiction;  ///< per patch: some cycle forces a face both ways
  std::size_t patchCount() const noexcept { return patchContradiction.size(); }
};

/// Patches are searched from their lowest-index face, which keeps its stored orientation. With
/// `keepMajority`, a patch in which more than half of the faces would be flipped is flipped as a
/// whole instead, so the orientation of the majority of its stored faces wins (a tie keeps the
/// lowest-index face as stored).
inline Orientation orientFaces(const std::vector<Face>& faces, const EdgeTable& edges, bool keepMajority) {
  const std::size_t faceCount = faces.size();
  Orientation result;
  result.flipped.assign(faceCount, 0);
  result.patchOf.assign(faceCount, kNone);
  std::vector<std::uint32_t> queue;
  queue.reserve(faceCount);
  for (std::uint32_t seed = 0; seed < faceCount; ++seed) {
    if (result.patchOf[seed] != kNone) continue;
    const std::uint32_t patch = std::uint32_t(result.patchContradiction.size());
    result.patchContradiction.push_back(0);
    const std::size_t patchBegin = queue.size();
    result.patchOf[seed] = patch;
    queue.push_back(seed);
    std::size_t flippedCount = 0;
    for (std::size_t next = patchBegin; next < queue.size(); ++next) {
      const std::uint32_t f = queue[next];
      for (std::uint32_t c = 0; c < 3; ++c) {
        const std::uint32_t h = 3 * f + c;
        const std::uint32_t other = edges.mate[h];
        if (other == kNone) continue;
        const std::uint32_t g = other / 3;
        if (g == f) continue;
        // Consistent when the two half-edges, after flipping, run in opposite directions.
        const std::uint8_t wanted = result.flipped[f] ^ std::uint8_t(edges.forward[h] == edges.forward[other]);
        if (result.patchOf[g] == kNone) {
          result.patchOf[g] = patch;
          result.flipped[g] = wanted;
          flippedCount += wanted;
          queue.push_back(g);
        } else if (result.flipped[g] != wanted) {
          result.patchContradiction[patch] = 1;
        }
      }
    }
    if (keepMajority && 2 * flippedCount > queue.size() - patchBegin) {
      for (std::size_t i = patchBegin; i < queue.size(); ++i) result.flipped[queue[i]] ^= 1;
    }
  }
  return result;
}

/// Per vertex: 1 when it lies on an edge with more than two faces, or when its faces form more
/// than one fan (faces around a vertex connected through shared two-face edges at that vertex).
inline std::vector<std::uint8_t> nonManifoldVertices(const std::vector<Face>& faces, std::size_t vertexCount,
                                                     const EdgeTable& edges) {
  std::vector<std::uint8_t> nonManifold(vertexCount, 0);
  for (std::size_t e = 0; e < edges.size(); ++e) {
    if (edges.faceCount(e) > 2) nonManifold[edges.ends[e][0]] = nonManifold[edges.ends[e][1]] = 1;
  }
  UnionFind corners(faces.size() * 3);
  for (std::uint32_t h = 0; h < faces.size() * 3; ++h) {
    const std::uint32_t m = edges.mate[h];
    if (m == kNone || m < h) continue;
    if (edges.forward[h] != edges.forward[m]) {
      // Opposite directions: h starts where m ends and ends where m starts.
      corners.unite(h, nextCorner(m));
      corners.unite(nextCorner(h), m);
    } else {
      corners.unite(h, m);
      corners.unite(nextCorner(h), nextCorner(m));
    }
  }
  // Corners of one face at the same vertex (a repeated index) are one fan.
  for (std::uint32_t f = 0; f < faces.size(); ++f) {
    const Face& t = faces[f];
    for (std::uint32_t c = 0; c < 3; ++c) {
      const std::uint32_t d = (c + 1) % 3;
      if (t[c] == t[d]) corners.unite(3 * f + c, 3 * f + d);
    }
  }
  // A fan is counted at its lowest corner, its root; a second root at a vertex is a second fan.
  std::vector<std::uint8_t> fans(vertexCount, 0);
  for (std::uint32_t corner = 0; corner < faces.size() * 3; ++corner) {
    if (corners.find(corner) != corner) continue;
    const std::uint32_t v = faces[corner / 3][corner % 3];
    if (fans[v] < 2) ++fans[v];
    if (fans[v] > 1) nonManifold[v] = 1;
  }
  return nonManifold;
}

/// Per face: 1 when an earlier face has the same vertices (sorted triple).
inline std::vector<std::uint8_t> duplicateFaces(const std::vector<Face>& faces, std::size_t vertexCount) {
  struct Key {
    std::uint32_t mid, max, face;
    bool operator<(const Key& o) const { return mid < o.mid || (mid == o.mid && max < o.max); }
    bool sameVertices(const Key& o) const { return mid == o.mid && max == o.max; }
  };
  std::vector<std::uint32_t> offset(vertexCount + 1, 0);
  const auto sorted = [](const Face& f) {
    Face s = f;
    if (s[0] > s[1]) std::swap(s[0], s[1]);
    if (s[1] > s[2]) std::swap(s[1], s[2]);
    if (s[0] > s[1]) std::swap(s[0], s[1]);
    return s;
  };
  for (const Face& f : faces) ++offset[std::min({f[0], f[1], f[2]}) + 1];
  std::partial_sum(offset.begin(), offset.end(), offset.begin());
  std::vector<Key> keys(faces.size());
  {
    std::vector<std::uint32_t> cursor(offset.begin(), offset.end() - 1);
    for (std::uint32_t f = 0; f < faces.size(); ++f) {
      const Face s = sorted(faces[f]);
      keys[cursor[s[0]]++] = {s[1], s[2], f};
    }
  }
  std::vector<std::uint8_t> duplicate(faces.size(), 0);
  for (std::size_t lo = 0; lo < vertexCount; ++lo) {
    Key* begin = keys.data() + offset[lo];
    Key* end = keys.data() + offset[lo + 1];
    sortBucket(begin, end);  // stable: faces ascending within equal keys
    for (Key* k = begin + 1; k < end; ++k) {
      if (k->sameVertices(*(k - 1))) duplicate[k->face] = 1;
    }
  }
  return duplicate;
}

/// Mean length over unique edges whose length is finite; 0 when there are none.
inline double meanEdgeLength(const std::vector<Vec3d>& positions, const EdgeTable& edges) {
  double sum = 0.0;
  std::size_t count = 0;
  for (const auto& [a, b] : edges.ends) {
    const double length = norm(positions[b] - positions[a]);
    if (std::isfinite(length)) {
      sum += length;
      ++count;
    }
  }
  return count > 0 ? sum / double(count) : 0.0;
}

/// Area of a triangle given by its corner indices.
inline double triangleArea(const std::vector<Vec3d>& positions, const Face& f) {
  const Vec3d a = positions[f[0]];
  return 0.5 * norm(cross(positions[f[1]] - a, positions[f[2]] - a));
}

/// Per face: repeated index, zero area, or area below kDegenerateAreaFactor × meanEdge². Faces
/// with a non-finite area are not degenerate (they are reported as non-finite vertices).
inline std::vector<std::uint8_t> degenerateFaces(const std::vector<Vec3d>& positions, const std::vector<Face>& faces,
                                                 double meanEdge) {
  const double threshold = kDegenerateAreaFactor * meanEdge * meanEdge;
  std::vector<std::uint8_t> degenerate(faces.size(), 0);
  for (std::size_t f = 0; f < faces.size(); ++f) {
    const double area = triangleArea(positions, faces[f]);
    degenerate[f] = std::uint8_t(hasRepeatedIndex(faces[f]) || area < threshold || area == 0.0);
  }
  return degenerate;
}

/// Vertex-to-vertex adjacency over the edges, CSR; neighbours ascending.
struct VertexAdjacency {
  std::vector<std::uint32_t> first;  ///< per vertex + 1
  std::vector<std::uint32_t> neighbours;
};

inline VertexAdjacency buildVertexAdjacency(const EdgeTable& edges, std::size_t vertexCount) {
  VertexAdjacency adjacency;
  adjacency.first.assign(vertexCount + 1, 0);
  for (const auto& [a, b] : edges.ends) {
    ++adjacency.first[a + 1];
    ++adjacency.first[b + 1];
  }
  std::partial_sum(adjacency.first.begin(), adjacency.first.end(), adjacency.first.begin());
  adjacency.neighbours.resize(adjacency.first.back());
  std::vector<std::uint32_t> cursor(adjacency.first.begin(), adjacency.first.end() - 1);
  for (const auto& [a, b] : edges.ends) {
    adjacency.neighbours[cursor[a]++] = b;
    adjacency.neighbours[cursor[b]++] = a;
  }
  // Edges come in ascending (lo, hi) order, so each vertex receives its lower neighbours first, in
  // ascending order, then its higher ones: the lists are sorted without sorting.
  return adjacency;
}

}  // namespace unfurl::segment::topology
