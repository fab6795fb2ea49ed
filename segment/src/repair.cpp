// Topology repair (see repair.hpp): drop unusable faces, make edges manifold, split vertex fans,
// orient (cutting Möbius-like patches), cut closed and higher-genus components open.

#include "unfurl/segment/repair.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <queue>
#include <utility>
#include <vector>

#include "mesh_topology.hpp"
#include "unfurl/core/error.hpp"
#include "unfurl/segment/topology.hpp"

namespace unfurl::segment {

namespace {

using topology::kNone;

std::uint64_t edgeKey(std::uint32_t a, std::uint32_t b) {
  return a < b ? (std::uint64_t(a) << 32) | b : (std::uint64_t(b) << 32) | a;
}

// The working mesh: faces with their input index, positions (and attributes) with their origin.
struct Work {
  Mesh mesh;
  std::vector<std::uint32_t> vertexOrigin, faceOrigin;
};

// Unique edges of a mesh whose edges have at most two faces: per edge its ends and faces, per
// half-edge its edge.
struct Edges {
  std::vector<std::array<std::uint32_t, 2>> ends;
  std::vector<std::array<std::uint32_t, 2>> faces;  // faces[e][1] == kNone on the boundary
  std::vector<std::uint32_t> ofHalfedge;
};

Edges buildEdges(const std::vector<Face>& faces) {
  std::vector<std::pair<std::uint64_t, std::uint32_t>> keys;
  keys.reserve(3 * faces.size());
  for (std::uint32_t f = 0; f < faces.size(); ++f) {
    for (std::uint32_t c = 0; c < 3; ++c) keys.push_back({edgeKey(faces[f][c], faces[f][(c + 1) % 3]), 3 * f + c});
  }
  std::sort(keys.begin(), keys.end());
  Edges edges;
  edges.ofHalfedge.assign(keys.size(), kNone);
  for (std::size_t i = 0; i < keys.size();) {
    std::size_t j = i;
    const auto e = std::uint32_t(edges.ends.size());
    edges.ends.push_back({std::uint32_t(keys[i].first >> 32), std::uint32_t(keys[i].first & 0xffffffffu)});
    edges.faces.push_back({kNone, kNone});
    for (; j < keys.size() && keys[j].first == keys[i].first; ++j) {
      edges.ofHalfedge[keys[j].second] = e;
      if (j - i < 2) edges.faces[e][j - i] = keys[j].second / 3;
    }
    i = j;
  }
  return edges;
}

// Gives every fan of faces around a vertex its own vertex: corners are joined across two-face
// edges that are not in `cut` (sorted edge keys). The lowest-corner fan keeps the vertex; the
// others get copies appended. Returns the number of copies per vertex (before the call's ids).
std::vector<std::uint32_t> splitFans(Work& w, const std::vector<std::uint64_t>& cut) {
  std::vector<Face>& faces = w.mesh.faces;
  const std::size_t n = w.mesh.positions.size();
  const topology::EdgeTable table = topology::buildEdgeTable(faces, n);
  topology::UnionFind corners(faces.size() * 3);
  for (std::uint32_t h = 0; h < faces.size() * 3; ++h) {
    const std::uint32_t m = table.mate[h];
    if (m == kNone || m < h) continue;
    const std::uint64_t key = edgeKey(topology::halfedgeFrom(faces, h), topology::halfedgeTo(faces, h));
    if (std::binary_search(cut.begin(), cut.end(), key)) continue;
    if (table.forward[h] != table.forward[m]) {
      corners.unite(h, topology::nextCorner(m));
      corners.unite(topology::nextCorner(h), m);
    } else {
      corners.unite(h, m);
      corners.unite(topology::nextCorner(h), topology::nextCorner(m));
    }
  }
  for (std::uint32_t f = 0; f < faces.size(); ++f) {  // a repeated index: one fan
    for (std::uint32_t c = 0; c < 3; ++c) {
      if (faces[f][c] == faces[f][(c + 1) % 3]) corners.unite(3 * f + c, 3 * f + (c + 1) % 3);
    }
  }
  std::vector<std::uint32_t> copies(n, 0);
  std::vector<std::uint8_t> taken(n, 0);
  std::vector<std::uint32_t> vertexOfRoot(faces.size() * 3, kNone);
  Mesh& m = w.mesh;
  for (std::uint32_t corner = 0; corner < faces.size() * 3; ++corner) {
    if (corners.find(corner) != corner) continue;
    const std::uint32_t v = faces[corner / 3][corner % 3];
    if (!taken[v]) {
      taken[v] = 1;
      vertexOfRoot[corner] = v;
      continue;
    }
    ++copies[v];
    vertexOfRoot[corner] = std::uint32_t(m.positions.size());
    m.positions.push_back(m.positions[v]);
    if (m.hasNormals()) m.normals.push_back(m.normals[v]);
    if (m.hasUvs()) m.uvs.push_back(m.uvs[v]);
    w.vertexOrigin.push_back(w.vertexOrigin[v]);
  }
  for (std::uint32_t corner = 0; corner < faces.size() * 3; ++corner) {
    faces[corner / 3][corner % 3] = vertexOfRoot[corners.find(corner)];
  }
  return copies;
}

void keepFaces(Work& w, const std::vector<std::uint8_t>& drop) {
  std::size_t out = 0;
  for (std::size_t f = 0; f < w.mesh.faces.size(); ++f) {
    if (drop[f]) continue;
    w.mesh.faces[out] = w.mesh.faces[f];
    w.faceOrigin[out] = w.faceOrigin[f];
    ++out;
  }
  w.mesh.faces.resize(out);
  w.faceOrigin.resize(out);
}

// Step 2: fewest faces (greedy) so that every edge has at most two.
std::vector<std::uint8_t> facesToDropForManifoldEdges(const std::vector<Face>& faces, std::size_t& overfullEdges) {
  std::vector<std::pair<std::uint64_t, std::uint32_t>> keys;
  keys.reserve(3 * faces.size());
  for (std::uint32_t f = 0; f < faces.size(); ++f) {
    for (std::uint32_t c = 0; c < 3; ++c) keys.push_back({edgeKey(faces[f][c], faces[f][(c + 1) % 3]), f});
  }
  std::sort(keys.begin(), keys.end());
  std::vector<std::pair<std::size_t, std::size_t>> overfull;  // ranges of keys
  for (std::size_t i = 0; i < keys.size();) {
    std::size_t j = i;
    while (j < keys.size() && keys[j].first == keys[i].first) ++j;
    if (j - i > 2) overfull.push_back({i, j});
    i = j;
  }
  overfullEdges = overfull.size();
  std::vector<std::uint8_t> drop(faces.size(), 0);
  if (overfull.empty()) return drop;
  std::vector<std::uint32_t> score(faces.size(), 0);  // still over-full edges the face is on
  std::vector<std::vector<std::uint32_t>> edgesOfFace(faces.size());
  std::vector<std::size_t> excess(overfull.size());
  for (std::size_t e = 0; e < overfull.size(); ++e) {
    excess[e] = overfull[e].second - overfull[e].first - 2;
    for (std::size_t k = overfull[e].first; k < overfull[e].second; ++k) {
      ++score[keys[k].second];
      edgesOfFace[keys[k].second].push_back(std::uint32_t(e));
    }
  }
  for (std::size_t e = 0; e < overfull.size(); ++e) {
    while (excess[e] > 0) {
      std::uint32_t best = kNone;
      for (std::size_t k = overfull[e].first; k < overfull[e].second; ++k) {
        const std::uint32_t f = keys[k].second;
        if (drop[f]) continue;
        if (best == kNone || score[f] > score[best] || (score[f] == score[best] && f > best)) best = f;
      }
      drop[best] = 1;
      for (std::uint32_t e2 : edgesOfFace[best]) {
        if (excess[e2] == 0) continue;
        if (--excess[e2] == 0) {
          for (std::size_t k = overfull[e2].first; k < overfull[e2].second; ++k) --score[keys[k].second];
        }
      }
    }
  }
  return drop;
}

// Dijkstra over mesh edges (plus optional extra adjacency), resetting only what it touched.
struct Graph {
  std::vector<std::uint32_t> first;                           // CSR per vertex
  std::vector<std::pair<std::uint32_t, std::uint32_t>> arcs;  // (to, edge)
  std::vector<double> length;                                 // per edge
};

Graph buildGraph(std::size_t vertexCount, const std::vector<std::array<std::uint32_t, 2>>& ends,
                 const std::vector<double>& length) {
  Graph g;
  g.first.assign(vertexCount + 1, 0);
  for (const auto& e : ends) {
    ++g.first[e[0] + 1];
    ++g.first[e[1] + 1];
  }
  for (std::size_t v = 0; v < vertexCount; ++v) g.first[v + 1] += g.first[v];
  g.arcs.resize(g.first.back());
  std::vector<std::uint32_t> fill(g.first.begin(), g.first.end() - 1);
  for (std::uint32_t e = 0; e < ends.size(); ++e) {
    g.arcs[fill[ends[e][0]]++] = {ends[e][1], e};
    g.arcs[fill[ends[e][1]]++] = {ends[e][0], e};
  }
  g.length = length;
  return g;
}

struct ShortestPaths {
  std::vector<double> dist;
  std::vector<std::uint32_t> parentEdge;
  std::vector<std::uint32_t> touched;
  explicit ShortestPaths(std::size_t n) : dist(n, std::numeric_limits<double>::infinity()), parentEdge(n, kNone) {}
  void reset() {
    for (std::uint32_t v : touched) {
      dist[v] = std::numeric_limits<double>::infinity();
      parentEdge[v] = kNone;
    }
    touched.clear();
  }
  // Returns the vertex farthest from the sources (ties: lowest index).
  std::uint32_t run(const Graph& g, const std::vector<std::uint32_t>& sources) {
    reset();
    using Item = std::pair<double, std::uint32_t>;
    std::priority_queue<Item, std::vector<Item>, std::greater<Item>> queue;
    for (std::uint32_t s : sources) {
      dist[s] = 0.0;
      touched.push_back(s);
      queue.push({0.0, s});
    }
    std::uint32_t far = sources.empty() ? kNone : sources.front();
    while (!queue.empty()) {
      const auto [d, v] = queue.top();
      queue.pop();
      if (d > dist[v]) continue;
      if (d > dist[far] || (d == dist[far] && v < far)) far = v;
      for (std::uint32_t k = g.first[v]; k < g.first[v + 1]; ++k) {
        const auto [w, e] = g.arcs[k];
        const double nd = d + g.length[e];
        if (nd < dist[w]) {
          if (!std::isfinite(dist[w])) touched.push_back(w);
          dist[w] = nd;
          parentEdge[w] = e;
          queue.push({nd, w});
        }
      }
    }
    return far;
  }
  // Edges of the path from v back to a source.
  std::vector<std::uint32_t> pathTo(std::uint32_t v, const std::vector<std::array<std::uint32_t, 2>>& ends) const {
    std::vector<std::uint32_t> path;
    while (parentEdge[v] != kNone) {
      const std::uint32_t e = parentEdge[v];
      path.push_back(e);
      v = ends[e][0] == v ? ends[e][1] : ends[e][0];
    }
    return path;
  }
};

struct CutSet {
  std::vector<RepairCut> cuts;
  std::vector<std::uint64_t> keys;  // sorted edge keys (current vertex ids)
};

void addCut(CutSet& set, const Work& w, const Edges& edges, const std::vector<double>& length,
            const std::vector<std::uint32_t>& cutEdges, CutReason reason, std::size_t genus) {
  if (cutEdges.empty()) return;
  RepairCut cut;
  cut.reason = reason;
  cut.genus = genus;
  for (std::uint32_t e : cutEdges) {
    const auto [a, b] = edges.ends[e];
    cut.edges.push_back({w.vertexOrigin[a], w.vertexOrigin[b]});
    cut.length += length[e];
    set.keys.push_back(edgeKey(a, b));
  }
  set.cuts.push_back(std::move(cut));
}

// Step 3: orient; the edges where a patch contradicts itself are returned as cuts.
CutSet orientAndCutMobius(Work& w, std::vector<std::uint32_t>& flippedFaces) {
  std::vector<Face>& faces = w.mesh.faces;
  const topology::EdgeTable table = topology::buildEdgeTable(faces, w.mesh.positions.size());
  const topology::Orientation o = topology::orientFaces(faces, table, true);
  std::vector<std::vector<std::uint64_t>> perPatch(o.patchCount());
  for (std::uint32_t h = 0; h < faces.size() * 3; ++h) {
    const std::uint32_t m = table.mate[h];
    if (m == kNone || m < h) continue;
    const std::uint32_t f = h / 3, g = m / 3;
    const std::uint8_t wanted = o.flipped[f] ^ std::uint8_t(table.forward[h] == table.forward[m]);
    if (o.flipped[g] != wanted) {
      perPatch[o.patchOf[f]].push_back(edgeKey(topology::halfedgeFrom(faces, h), topology::halfedgeTo(faces, h)));
    }
  }
  for (std::uint32_t f = 0; f < faces.size(); ++f) {
    if (!o.flipped[f]) continue;
    std::swap(faces[f][1], faces[f][2]);
    flippedFaces.push_back(w.faceOrigin[f]);
  }
  std::sort(flippedFaces.begin(), flippedFaces.end());
  CutSet set;
  for (auto& keys : perPatch) {
    if (keys.empty()) continue;
    std::sort(keys.begin(), keys.end());
    RepairCut cut;
    cut.reason = CutReason::NonOrientable;
    for (std::uint64_t k : keys) {
      const auto a = std::uint32_t(k >> 32), b = std::uint32_t(k & 0xffffffffu);
      cut.edges.push_back({w.vertexOrigin[a], w.vertexOrigin[b]});
      cut.length += norm(w.mesh.positions[a] - w.mesh.positions[b]);
      set.keys.push_back(k);
    }
    set.cuts.push_back(std::move(cut));
  }
  std::sort(set.keys.begin(), set.keys.end());
  return set;
}

// Step 5: cuts for closed, nearly closed and higher-genus components (manifold, oriented mesh).
CutSet openComponents(const Work& w, const RepairOptions& options) {
  const std::vector<Face>& faces = w.mesh.faces;
  const std::size_t n = w.mesh.positions.size();
  const Edges edges = buildEdges(faces);
  const std::size_t edgeCount = edges.ends.size();
  std::vector<double> length(edgeCount);
  for (std::size_t e = 0; e < edgeCount; ++e) {
    length[e] = norm(w.mesh.positions[edges.ends[e][0]] - w.mesh.positions[edges.ends[e][1]]);
  }
  const topology::Components comps = topology::findComponents(faces, n);
  struct Info {
    std::int64_t v = 0, e = 0, f = 0;
    double area = 0.0;
    std::uint32_t lowest = kNone;
    std::vector<std::uint32_t> boundaryVertices;
    std::size_t loops = 0;
    double longestLoop = 0.0;
  };
  std::vector<Info> info(comps.count);
  for (std::uint32_t v = 0; v < n; ++v) {
    if (comps.ofVertex[v] == kNone) continue;
    Info& c = info[comps.ofVertex[v]];
    ++c.v;
    c.lowest = std::min(c.lowest, v);
  }
  for (std::size_t f = 0; f < faces.size(); ++f) {
    Info& c = info[comps.ofFace(faces, f)];
    ++c.f;
    c.area += topology::triangleArea(w.mesh.positions, faces[f]);
  }
  // Boundary loops: boundary vertices joined along boundary edges.
  topology::UnionFind loops(n);
  std::vector<std::uint8_t> onBoundary(n, 0);
  std::vector<std::array<std::uint32_t, 2>> boundaryEdgesAt(n, {kNone, kNone});
  std::vector<std::uint32_t> boundaryIndex(edgeCount, kNone);
  std::uint32_t boundaryCount = 0;
  for (std::uint32_t e = 0; e < edgeCount; ++e) {
    ++info[comps.ofVertex[edges.ends[e][0]]].e;
    if (edges.faces[e][1] != kNone) continue;
    boundaryIndex[e] = boundaryCount++;
    const auto [a, b] = edges.ends[e];
    loops.unite(a, b);
    for (std::uint32_t v : {a, b}) {
      onBoundary[v] = 1;
      auto& slot = boundaryEdgesAt[v];
      (slot[0] == kNone ? slot[0] : slot[1]) = e;
    }
  }
  std::vector<double> loopLength(n, 0.0);
  std::vector<std::uint32_t> loopIndex(n, kNone);
  std::uint32_t loopCount = 0;
  for (std::uint32_t e = 0; e < edgeCount; ++e) {
    if (boundaryIndex[e] != kNone) loopLength[loops.find(edges.ends[e][0])] += length[e];
  }
  for (std::uint32_t v = 0; v < n; ++v) {
    if (!onBoundary[v]) continue;
    Info& c = info[comps.ofVertex[v]];
    c.boundaryVertices.push_back(v);
    const std::uint32_t root = loops.find(v);
    if (root == v) {
      loopIndex[v] = loopCount++;
      ++c.loops;
      c.longestLoop = std::max(c.longestLoop, loopLength[v]);
    }
  }
  for (std::uint32_t v = 0; v < n; ++v) {
    if (onBoundary[v]) loopIndex[v] = loopIndex[loops.find(v)];
  }

  CutSet set;
  const Graph graph = buildGraph(n, edges.ends, length);
  ShortestPaths paths(n);
  std::vector<std::uint8_t> handles(comps.count, 0);
  std::vector<std::size_t> genus(comps.count, 0);
  for (std::uint32_t c = 0; c < comps.count; ++c) {
    const Info& k = info[c];
    const std::int64_t chi = k.v - k.e + k.f;
    const std::int64_t g2 = 2 - chi - std::int64_t(k.loops);
    genus[c] = g2 > 0 ? std::size_t(g2 / 2) : 0;
    if (genus[c] > 0) {
      handles[c] = options.cutHandles;
      continue;
    }
    if (k.loops == 0 && options.cutClosed) {
      const std::uint32_t a = paths.run(graph, {k.lowest});
      const std::uint32_t b = paths.run(graph, {a});
      std::vector<std::uint32_t> path = paths.pathTo(b, edges.ends);
      if (path.size() == 1) {  // an interior slit needs two edges to open: go on to another neighbour
        for (std::uint32_t i = graph.first[b]; i < graph.first[b + 1]; ++i) {
          if (graph.arcs[i].first != a) {
            path.push_back(graph.arcs[i].second);
            break;
          }
        }
      }
      addCut(set, w, edges, length, path, CutReason::Closed, 0);
    } else if (k.loops > 0 && options.minBoundaryRatio > 0.0 && k.area > 0.0 &&
               k.longestLoop * k.longestLoop / (4.0 * kPi * k.area) < options.minBoundaryRatio) {
      const std::uint32_t far = paths.run(graph, k.boundaryVertices);
      addCut(set, w, edges, length, paths.pathTo(far, edges.ends), CutReason::NearlyClosed, 0);
    }
  }

  if (std::find(handles.begin(), handles.end(), 1) != handles.end()) {
    // Tree-cotree on the components with handles, each boundary loop filled by a virtual vertex
    // (n + loop) so that the cuts close handles only. Virtual edges are long: the shortest-path
    // tree reaches a virtual vertex last and never passes through it.
    double total = 1.0;
    for (double l : length) total += l;
    std::vector<std::array<std::uint32_t, 2>> ends = edges.ends;
    std::vector<double> lengths = length;
    std::vector<std::uint32_t> virtualEdgeOf(n, kNone);
    for (std::uint32_t v = 0; v < n; ++v) {
      if (!onBoundary[v] || !handles[comps.ofVertex[v]]) continue;
      virtualEdgeOf[v] = std::uint32_t(ends.size());
      ends.push_back({v, std::uint32_t(n) + loopIndex[v]});
      lengths.push_back(1.0e6 * total);
    }
    const std::size_t extended = n + loopCount;
    const Graph g = buildGraph(extended, ends, lengths);
    ShortestPaths tree(extended);
    std::vector<std::uint32_t> roots;
    for (std::uint32_t c = 0; c < comps.count; ++c) {
      if (handles[c]) roots.push_back(info[c].lowest);
    }
    tree.run(g, roots);
    std::vector<std::uint8_t> inTree(ends.size(), 0);
    for (std::uint32_t v : tree.touched) {
      if (tree.parentEdge[v] != kNone) inTree[tree.parentEdge[v]] = 1;
    }
    // Dual spanning tree over the edges not in the tree: virtual ones first.
    const std::uint32_t faceCount = std::uint32_t(faces.size());
    topology::UnionFind dual(faceCount + boundaryCount);
    auto sideFaces = [&](std::uint32_t e) -> std::array<std::uint32_t, 2> {
      if (e >= edgeCount) {  // virtual edge at a boundary vertex: its two virtual faces
        const auto& at = boundaryEdgesAt[ends[e][0]];
        return {faceCount + boundaryIndex[at[0]], at[1] == kNone ? kNone : faceCount + boundaryIndex[at[1]]};
      }
      return {edges.faces[e][0], edges.faces[e][1] != kNone ? edges.faces[e][1] : faceCount + boundaryIndex[e]};
    };
    std::vector<std::uint8_t> inCut(ends.size(), 0);
    auto consider = [&](std::uint32_t e) {
      if (inTree[e] || !handles[comps.ofVertex[ends[e][0]]]) return;
      const auto [f0, f1] = sideFaces(e);
      if (f1 == kNone) return;
      if (dual.find(f0) == dual.find(f1)) {
        inCut[e] = 1;  // a leftover edge: it closes a handle loop
      } else {
        dual.unite(f0, f1);
      }
    };
    for (std::uint32_t e = std::uint32_t(edgeCount); e < ends.size(); ++e) consider(e);
    for (std::uint32_t e = 0; e < edgeCount; ++e) consider(e);
    // Cut graph: tree ∪ leftovers, dangling branches pruned.
    std::vector<std::uint32_t> degree(extended, 0);
    for (std::uint32_t e = 0; e < ends.size(); ++e) {
      inCut[e] = inCut[e] || inTree[e];
      if (inCut[e]) ++degree[ends[e][0]], ++degree[ends[e][1]];
    }
    std::vector<std::uint32_t> leaves;
    for (std::uint32_t v = 0; v < extended; ++v) {
      if (degree[v] == 1) leaves.push_back(v);
    }
    while (!leaves.empty()) {
      const std::uint32_t v = leaves.back();
      leaves.pop_back();
      if (degree[v] != 1) continue;
      for (std::uint32_t i = g.first[v]; i < g.first[v + 1]; ++i) {
        const auto [w2, e] = g.arcs[i];
        if (!inCut[e]) continue;
        inCut[e] = 0;
        --degree[v];
        if (--degree[w2] == 1) leaves.push_back(w2);
        break;
      }
    }
    std::vector<std::vector<std::uint32_t>> perComponent(comps.count);
    for (std::uint32_t e = 0; e < edgeCount; ++e) {
      if (inCut[e]) perComponent[comps.ofVertex[edges.ends[e][0]]].push_back(e);
    }
    for (std::uint32_t c = 0; c < comps.count; ++c) {
      addCut(set, w, edges, length, perComponent[c], CutReason::Handles, genus[c]);
    }
  }
  std::sort(set.keys.begin(), set.keys.end());
  return set;
}

}  // namespace

RepairResult repairMesh(const Mesh& input, const RepairOptions& options) {
  input.validate("mesh");
  for (std::size_t v = 0; v < input.positions.size(); ++v) {
    if (!isFinite(input.positions[v])) {
      throw InvalidInputError("mesh: vertex " + std::to_string(v) + " has a non-finite position");
    }
  }
  topology::checkFaces(input.faces, input.positions.size(), "mesh");
  Work w;
  w.mesh = input;
  w.vertexOrigin.resize(input.positions.size());
  for (std::uint32_t v = 0; v < w.vertexOrigin.size(); ++v) w.vertexOrigin[v] = v;
  w.faceOrigin.resize(input.faces.size());
  for (std::uint32_t f = 0; f < w.faceOrigin.size(); ++f) w.faceOrigin[f] = f;
  RepairResult r;

  // 1. Unusable faces.
  if (options.dropDegenerateFaces || options.dropDuplicateFaces) {
    const topology::EdgeTable table = topology::buildEdgeTable(w.mesh.faces, w.mesh.positions.size());
    const double meanEdge = topology::meanEdgeLength(w.mesh.positions, table);
    const std::vector<std::uint8_t> degenerate = topology::degenerateFaces(w.mesh.positions, w.mesh.faces, meanEdge);
    const std::vector<std::uint8_t> duplicate = topology::duplicateFaces(w.mesh.faces, w.mesh.positions.size());
    std::vector<std::uint8_t> drop(w.mesh.faces.size(), 0);
    for (std::uint32_t f = 0; f < drop.size(); ++f) {
      if (options.dropDegenerateFaces && degenerate[f]) {
        drop[f] = 1;
        r.droppedDegenerateFaces.push_back(f);
      } else if (options.dropDuplicateFaces && duplicate[f]) {
        drop[f] = 1;
        r.droppedDuplicateFaces.push_back(f);
      }
    }
    keepFaces(w, drop);
  }
  // 2. Non-manifold edges.
  if (options.fixNonManifoldEdges) {
    const std::vector<std::uint8_t> drop = facesToDropForManifoldEdges(w.mesh.faces, r.nonManifoldEdges);
    for (std::uint32_t f = 0; f < drop.size(); ++f) {
      if (drop[f]) r.droppedNonManifoldFaces.push_back(w.faceOrigin[f]);
    }
    keepFaces(w, drop);
  }
  // 4 (before 3, so that orientation runs on manifold fans). Non-manifold vertices.
  if (options.splitNonManifoldVertices) {
    const std::vector<std::uint32_t> copies = splitFans(w, {});
    for (std::uint32_t v = 0; v < copies.size(); ++v) {
      if (copies[v] > 0) r.splitVertices.push_back({w.vertexOrigin[v], copies[v]});
    }
  }
  // 3. Orientation, cutting non-orientable patches.
  if (options.orient) {
    CutSet mobius = orientAndCutMobius(w, r.flippedFaces);
    if (!mobius.keys.empty()) {
      splitFans(w, mobius.keys);
      for (auto& c : mobius.cuts) r.cuts.push_back(std::move(c));
    }
  }
  // 5. Closed, nearly closed and higher-genus components.
  if (options.cutClosed || options.cutHandles || options.minBoundaryRatio > 0.0) {
    CutSet open = openComponents(w, options);
    if (!open.keys.empty()) {
      splitFans(w, open.keys);
      for (auto& c : open.cuts) r.cuts.push_back(std::move(c));
    }
  }
  r.addedVertices = w.mesh.positions.size() - input.positions.size();
  r.components = faceComponents(w.mesh);
  r.mesh = std::move(w.mesh);
  r.vertexOrigin = std::move(w.vertexOrigin);
  r.faceOrigin = std::move(w.faceOrigin);
  return r;
}

}  // namespace unfurl::segment
