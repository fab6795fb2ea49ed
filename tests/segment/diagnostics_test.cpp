#include "unfurl/segment/diagnostics.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <utility>
#include <vector>

#include "test_support.hpp"
#include "unfurl/core/error.hpp"

namespace unfurl::segment {
namespace {

using test::makeGrid;
using test::makeMoebiusStrip;
using test::makeTetrahedron;

/// Appends `other` to `mesh` as a separate piece (indices shifted).
void append(Mesh& mesh, const Mesh& other, Vec3d offset = {}) {
  const auto base = std::uint32_t(mesh.positions.size());
  for (const Vec3d& p : other.positions) mesh.positions.push_back(p + offset);
  for (const Face& f : other.faces) mesh.faces.push_back({f[0] + base, f[1] + base, f[2] + base});
}

/// A unit cube, 8 vertices, 12 outward counter-clockwise triangles.
Mesh makeCube() {
  Mesh mesh;
  mesh.positions = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}};
  const std::uint32_t quads[6][4] = {{0, 3, 2, 1}, {4, 5, 6, 7}, {0, 1, 5, 4},
                                     {1, 2, 6, 5}, {2, 3, 7, 6}, {3, 0, 4, 7}};
  for (const auto& q : quads) {
    mesh.faces.push_back({q[0], q[1], q[2]});
    mesh.faces.push_back({q[0], q[2], q[3]});
  }
  return mesh;
}

/// A torus as an n × m grid wrapped in both directions.
Mesh makeTorus(int n, int m) {
  Mesh mesh;
  for (int j = 0; j < m; ++j) {
    for (int i = 0; i < n; ++i) {
      const double u = 2 * kPi * i / n, v = 2 * kPi * j / m;
      mesh.positions.push_back({(3 + std::cos(v)) * std::cos(u), (3 + std::cos(v)) * std::sin(u), std::sin(v)});
    }
  }
  const auto id = [n, m](int i, int j) { return std::uint32_t((j % m) * n + (i % n)); };
  for (int j = 0; j < m; ++j) {
    for (int i = 0; i < n; ++i) {
      mesh.faces.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      mesh.faces.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  }
  return mesh;
}

/// Index of the two triangles of grid cell (i, j) in makeGrid's face order.
std::size_t cellFace(int nx, int i, int j) { return 2 * std::size_t(j * nx + i); }

/// Expects none of the defects diagnose() counts: non-manifold edges or vertices, inconsistently
/// oriented edges, degenerate or duplicate faces, unreferenced or non-finite vertices.
void expectNoDefects(const MeshDiagnostics& d) {
  const std::pair<const char*, std::size_t> defects[] = {
      {"nonManifoldEdges", d.nonManifoldEdges},   {"nonManifoldVertices", d.nonManifoldVertices},
      {"inconsistentEdges", d.inconsistentEdges}, {"degenerateFaces", d.degenerateFaces},
      {"duplicateFaces", d.duplicateFaces},       {"unreferencedVertices", d.unreferencedVertices},
      {"nonfiniteVertices", d.nonfiniteVertices}};
  for (const auto& [name, count] : defects) EXPECT_EQ(count, 0u) << name;
}

TEST(Diagnostics, GridIsADiskWithOneBoundaryLoop) {
  const int nx = 5, ny = 3;
  const MeshDiagnostics d = diagnose(makeGrid(nx, ny));
  EXPECT_EQ(d.vertices, std::size_t((nx + 1) * (ny + 1)));
  EXPECT_EQ(d.storedVertices, d.vertices);
  EXPECT_EQ(d.faces, std::size_t(2 * nx * ny));
  EXPECT_EQ(d.edges, std::size_t(nx * (ny + 1) + ny * (nx + 1) + nx * ny));
  EXPECT_EQ(d.eulerCharacteristic, 1);
  EXPECT_EQ(d.components, 1u);
  EXPECT_EQ(d.boundaryLoops, 1u);
  EXPECT_EQ(d.boundaryLoopLengths, std::vector<std::size_t>{std::size_t(2 * (nx + ny))});
  EXPECT_EQ(d.boundaryEdges, std::size_t(2 * (nx + ny)));
  EXPECT_EQ(d.genus, 0);
  EXPECT_TRUE(d.orientable);
  expectNoDefects(d);
  EXPECT_EQ(d.verdict, Verdict::Disk);
}

TEST(Diagnostics, GridWithAHoleIsADiskWithHoles) {
  const int n = 4;
  Mesh mesh = makeGrid(n, n);
  const std::size_t f = cellFace(n, 1, 1);
  mesh.faces.erase(mesh.faces.begin() + std::ptrdiff_t(f), mesh.faces.begin() + std::ptrdiff_t(f + 2));
  const MeshDiagnostics d = diagnose(mesh);
  EXPECT_EQ(d.boundaryLoops, 2u);
  EXPECT_EQ(d.boundaryLoopLengths, (std::vector<std::size_t>{16, 4}));
  EXPECT_EQ(d.eulerCharacteristic, 0);
  EXPECT_EQ(d.genus, 0);
  EXPECT_EQ(d.verdict, Verdict::DiskWithHoles);
}

TEST(Diagnostics, TetrahedronAndCubeAreClosedGenusZero) {
  const MeshDiagnostics tet = diagnose(makeTetrahedron());
  EXPECT_EQ(tet.vertices, 4u);
  EXPECT_EQ(tet.edges, 6u);
  EXPECT_EQ(tet.eulerCharacteristic, 2);
  EXPECT_EQ(tet.boundaryLoops, 0u);
  EXPECT_TRUE(tet.boundaryLoopLengths.empty());
  EXPECT_EQ(tet.genus, 0);
  EXPECT_EQ(tet.inconsistentEdges, 0u);
  EXPECT_EQ(tet.verdict, Verdict::Closed);

  const MeshDiagnostics cube = diagnose(makeCube());
  EXPECT_EQ(cube.edges, 18u);
  EXPECT_EQ(cube.eulerCharacteristic, 2);
  EXPECT_EQ(cube.inconsistentEdges, 0u);
  EXPECT_EQ(cube.verdict, Verdict::Closed);
  EXPECT_DOUBLE_EQ(cube.area, 6.0);
}

TEST(Diagnostics, TorusHasGenusOne) {
  const MeshDiagnostics d = diagnose(makeTorus(12, 8));
  EXPECT_EQ(d.vertices, 96u);
  EXPECT_EQ(d.edges, 3u * 96u);
  EXPECT_EQ(d.eulerCharacteristic, 0);
  EXPECT_EQ(d.boundaryLoops, 0u);
  EXPECT_TRUE(d.orientable);
  EXPECT_EQ(d.genus, 1);
  EXPECT_EQ(d.verdict, Verdict::HigherGenus);
}

TEST(Diagnostics, MoebiusStripIsNotOrientable) {
  const int n = 10;
  const MeshDiagnostics d = diagnose(makeMoebiusStrip(n));
  EXPECT_EQ(d.eulerCharacteristic, 0);
  EXPECT_EQ(d.boundaryLoops, 1u);
  EXPECT_EQ(d.boundaryLoopLengths.front(), std::size_t(2 * n));  // one boundary that goes round twice
  EXPECT_FALSE(d.orientable);
  EXPECT_EQ(d.genus, 1);               // one cross-cap: χ = 2 − k − b
  EXPECT_EQ(d.inconsistentEdges, 1u);  // the rung where the strip closes with a twist
  EXPECT_EQ(d.nonManifoldEdges, 0u);
  EXPECT_EQ(d.verdict, Verdict::HigherGenus);
}

TEST(Diagnostics, TwoGridsAreSeveralComponents) {
  Mesh mesh = makeGrid(2, 2);
  append(mesh, makeGrid(3, 1), {10, 0, 0});
  const MeshDiagnostics d = diagnose(mesh);
  EXPECT_EQ(d.components, 2u);
  EXPECT_EQ(d.boundaryLoopLengths, (std::vector<std::size_t>{8, 8}));
  EXPECT_EQ(d.eulerCharacteristic, 2);
  EXPECT_EQ(d.genus, 0);  // per component: 2 − 1 − 1 = 0
  EXPECT_EQ(d.verdict, Verdict::SeveralComponents);
}

TEST(Diagnostics, ThreeTrianglesOnOneEdgeAreNonManifold) {
  Mesh mesh;  // the shape of gc_fan3.obj
  mesh.positions = {{0, 0, -3.6511}, {0, -2, 1.5}, {3, 0, 0}, {0, 2, 1.5}, {-3, 0, 0}};
  mesh.faces = {{0, 2, 4}, {3, 2, 4}, {2, 4, 1}};
  const MeshDiagnostics d = diagnose(mesh);
  EXPECT_EQ(d.nonManifoldEdges, 1u);
  EXPECT_EQ(d.nonManifoldVertices, 2u);
  EXPECT_EQ(d.boundaryEdges, 6u);
  // Boundary edges connected through shared vertices form one loop (as in the data table).
  EXPECT_EQ(d.boundaryLoopLengths, std::vector<std::size_t>{6});
  EXPECT_EQ(d.eulerCharacteristic, 1);
  EXPECT_EQ(d.verdict, Verdict::NonManifold);
}

TEST(Diagnostics, TrianglesTouchingAtAVertexAreABowtie) {
  Mesh mesh;
  mesh.positions = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {-1, 0, 0}, {-1, -1, 0}};
  mesh.faces = {{0, 1, 2}, {0, 3, 4}};
  const MeshDiagnostics d = diagnose(mesh);
  EXPECT_EQ(d.components, 1u);
  EXPECT_EQ(d.nonManifoldEdges, 0u);
  EXPECT_EQ(d.nonManifoldVertices, 1u);
  EXPECT_EQ(d.boundaryLoopLengths, std::vector<std::size_t>{6});
  EXPECT_EQ(d.verdict, Verdict::NonManifold);
}

TEST(Diagnostics, ClosedFansMeetingAtAVertexAreNonManifold) {
  // Two tetrahedra sharing one vertex: every edge has two faces, yet the shared vertex has two
  // fans.
  Mesh mesh = makeTetrahedron();
  Mesh second = makeTetrahedron();
  for (Vec3d& p : second.positions) p = -1.0 * p;
  const std::uint32_t base = 4;
  for (std::size_t v = 1; v < 4; ++v) mesh.positions.push_back(second.positions[v]);
  for (Face f : second.faces) {
    for (std::uint32_t& i : f) i = i == 0 ? 0 : i - 1 + base;
    std::swap(f[1], f[2]);  // the point reflection turned it inside out
    mesh.faces.push_back(f);
  }
  const MeshDiagnostics d = diagnose(mesh);
  EXPECT_EQ(d.boundaryLoops, 0u);
  EXPECT_EQ(d.nonManifoldEdges, 0u);
  EXPECT_EQ(d.nonManifoldVertices, 1u);
  EXPECT_EQ(d.inconsistentEdges, 0u);
  EXPECT_EQ(d.verdict, Verdict::NonManifold);
}

TEST(Diagnostics, FlippedInteriorFaceMakesItsThreeEdgesInconsistent) {
  const int n = 3;
  Mesh mesh = makeGrid(n, n);
  Face& f = mesh.faces[cellFace(n, 1, 1)];
  std::swap(f[1], f[2]);
  const MeshDiagnostics d = diagnose(mesh);
  EXPECT_EQ(d.inconsistentEdges, 3u);
  EXPECT_TRUE(d.orientable);  // it could be flipped back
  EXPECT_EQ(d.boundaryLoops, 1u);
  EXPECT_EQ(d.verdict, Verdict::Disk);

  Mesh corner = makeGrid(n, n);
  Face& g = corner.faces[cellFace(n, n - 1, 0)];  // two of its edges are on the boundary
  std::swap(g[1], g[2]);
  EXPECT_EQ(diagnose(corner).inconsistentEdges, 1u);
}

TEST(Diagnostics, CountsDuplicateFacesInAnyVertexOrder) {
  Mesh mesh = makeGrid(2, 2);
  const Face first = mesh.faces[0];
  mesh.faces.push_back(first);
  mesh.faces.push_back({first[2], first[1], first[0]});
  const MeshDiagnostics d = diagnose(mesh);
  EXPECT_EQ(d.faces, 10u);
  EXPECT_EQ(d.duplicateFaces, 2u);
}

TEST(Diagnostics, CountsDegenerateFaces) {
  Mesh mesh = makeGrid(2, 2);
  mesh.faces.push_back({0, 0, 1});                                         // repeated index
  mesh.positions.push_back({0.5, 0, 0});                                   // on the edge 0–1
  mesh.faces.push_back({0, 1, std::uint32_t(mesh.positions.size() - 1)});  // zero area
  mesh.positions.push_back({0.5, 1e-9, 0});  // area 5e-10 > 1e-12 × mean edge²: not degenerate
  mesh.faces.push_back({0, 1, std::uint32_t(mesh.positions.size() - 1)});
  const MeshDiagnostics d = diagnose(mesh);
  EXPECT_EQ(d.degenerateFaces, 2u);
}

TEST(Diagnostics, NonFiniteVertexIsCountedAndLeftOutOfTheBox) {
  Mesh mesh = makeGrid(2, 2);
  mesh.positions[8] = {std::numeric_limits<double>::quiet_NaN(), 0, 0};  // corner (2, 2)
  mesh.positions.push_back({std::numeric_limits<double>::infinity(), 0, 0});
  const MeshDiagnostics d = diagnose(mesh);
  EXPECT_EQ(d.nonfiniteVertices, 2u);
  EXPECT_EQ(d.unreferencedVertices, 1u);
  EXPECT_EQ(d.bbox.max.x, 2.0);
  EXPECT_EQ(d.bbox.max.y, 2.0);
  EXPECT_TRUE(std::isfinite(d.area));
  EXPECT_DOUBLE_EQ(d.area, 3.0);  // the two faces at the NaN corner are left out
  EXPECT_TRUE(std::isfinite(d.meanEdgeLength));
}

TEST(Diagnostics, CountsUnreferencedVertices) {
  Mesh mesh = makeGrid(1, 1);
  mesh.positions.insert(mesh.positions.begin(), {100, 100, 100});
  for (Face& f : mesh.faces) {
    for (std::uint32_t& i : f) ++i;
  }
  const MeshDiagnostics d = diagnose(mesh);
  EXPECT_EQ(d.storedVertices, 5u);
  EXPECT_EQ(d.vertices, 4u);
  EXPECT_EQ(d.unreferencedVertices, 1u);
  EXPECT_EQ(d.eulerCharacteristic, 1);
  EXPECT_EQ(d.bbox.max.x, 1.0);  // the unreferenced vertex is not in the box
  EXPECT_EQ(d.verdict, Verdict::Disk);
}

TEST(Diagnostics, EmptyMeshHasTheEmptyVerdict) {
  const MeshDiagnostics empty = diagnose(Mesh{});
  EXPECT_EQ(empty.verdict, Verdict::Empty);
  EXPECT_EQ(empty.faces, 0u);
  EXPECT_EQ(empty.edges, 0u);
  EXPECT_TRUE(empty.bbox.empty());

  Mesh points;
  points.positions = {{0, 0, 0}, {1, 1, 1}};
  const MeshDiagnostics d = diagnose(points);
  EXPECT_EQ(d.verdict, Verdict::Empty);
  EXPECT_EQ(d.vertices, 0u);
  EXPECT_EQ(d.unreferencedVertices, 2u);
}

TEST(Diagnostics, MeasuresBoxAreaAndMeanEdgeLength) {
  const double h = 0.5;
  Mesh mesh = makeGrid(2, 1, h);
  for (Vec3d& p : mesh.positions) p += Vec3d{1, 2, 3};
  const MeshDiagnostics d = diagnose(mesh);
  EXPECT_EQ(d.bbox.min, (Vec3d{1, 2, 3}));
  EXPECT_EQ(d.bbox.max, (Vec3d{2, 2.5, 3}));
  EXPECT_DOUBLE_EQ(d.area, 0.5);
  // 4 horizontal + 3 vertical edges of length h, 2 diagonals of length h√2.
  EXPECT_DOUBLE_EQ(d.meanEdgeLength, (7 * h + 2 * h * std::sqrt(2.0)) / 9);
}

TEST(Diagnostics, RejectsFaceIndexOutOfRange) {
  Mesh mesh = makeGrid(1, 1);
  mesh.faces.push_back({0, 1, 7});
  try {
    diagnose(mesh);
    FAIL() << "expected InvalidInputError";
  } catch (const InvalidInputError& e) {
    EXPECT_EQ(e.status(), Status::InvalidInput);
    EXPECT_NE(std::string(e.what()).find("face 2 references vertex 7"), std::string::npos) << e.what();
  }
}

TEST(Diagnostics, NamesVerdictsForTheJsonContract) {
  EXPECT_STREQ(verdictName(Verdict::Empty), "empty");
  EXPECT_STREQ(verdictName(Verdict::Disk), "disk");
  EXPECT_STREQ(verdictName(Verdict::DiskWithHoles), "disk_with_holes");
  EXPECT_STREQ(verdictName(Verdict::Closed), "closed");
  EXPECT_STREQ(verdictName(Verdict::HigherGenus), "higher_genus");
  EXPECT_STREQ(verdictName(Verdict::SeveralComponents), "several_components");
  EXPECT_STREQ(verdictName(Verdict::NonManifold), "non_manifold");
}

TEST(Diagnostics, DescribesFindingsOneLineEach) {
  Mesh mesh = makeGrid(4, 4);
  mesh.faces.erase(mesh.faces.begin() + std::ptrdiff_t(cellFace(4, 1, 1)),
                   mesh.faces.begin() + std::ptrdiff_t(cellFace(4, 1, 1) + 2));
  mesh.positions.push_back({9, 9, 9});
  const std::string text = describe(diagnose(mesh));
  EXPECT_NE(text.find("boundary loops: 2 (longest 16 edges, shortest 4)\n"), std::string::npos) << text;
  EXPECT_NE(text.find("unreferenced vertices: 1\n"), std::string::npos) << text;
  EXPECT_NE(text.find("verdict: disk_with_holes\n"), std::string::npos) << text;
  EXPECT_EQ(text.find("degenerate"), std::string::npos) << text;  // only findings that are there

  const std::string disk = describe(diagnose(makeGrid(2, 2)));
  EXPECT_NE(disk.find("boundary loops: 1 (longest 8 edges)\n"), std::string::npos) << disk;
  EXPECT_NE(disk.find("verdict: disk\n"), std::string::npos) << disk;
}

}  // namespace
}  // namespace unfurl::segment
