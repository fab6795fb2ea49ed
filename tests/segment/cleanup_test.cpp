#include "unfurl/segment/cleanup.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <string>
#include <vector>

#include "test_support.hpp"
#include "unfurl/core/error.hpp"
#include "unfurl/segment/diagnostics.hpp"

namespace unfurl::segment {
namespace {

using test::makeGrid;

void append(Mesh& mesh, const Mesh& other, Vec3d offset = {}) {
  const auto base = std::uint32_t(mesh.positions.size());
  for (const Vec3d& p : other.positions) mesh.positions.push_back(p + offset);
  for (const Face& f : other.faces) mesh.faces.push_back({f[0] + base, f[1] + base, f[2] + base});
}

/// Two 2×2 grids side by side; the second one's left column has the positions of the first
/// one's right column, shifted by `gap` along x.
Mesh makeTwoGridsSharingAnEdge(double gap) {
  Mesh mesh = makeGrid(2, 2);
  append(mesh, makeGrid(2, 2), {2.0 + gap, 0, 0});
  return mesh;
}

/// Face normal's z sign per face (+1 / −1).
std::vector<int> zSigns(const Mesh& mesh) {
  std::vector<int> signs;
  for (std::size_t f = 0; f < mesh.faces.size(); ++f) signs.push_back(faceNormalVector(mesh, f).z > 0 ? 1 : -1);
  return signs;
}

TEST(Cleanup, WeldsTwoGridsSharingAnEdgeIntoOneDisk) {
  Mesh mesh = makeTwoGridsSharingAnEdge(0.0);
  ASSERT_EQ(diagnose(mesh).verdict, Verdict::SeveralComponents);
  const CleanupReport report = cleanup(mesh);
  EXPECT_EQ(report.weldedVertices, 3u);
  EXPECT_EQ(report.droppedUnreferencedVertices, 3u);
  EXPECT_EQ(report.flippedFaces, 0u);
  EXPECT_TRUE(report.changedAnything());
  EXPECT_EQ(mesh.vertexCount(), 15u);
  EXPECT_EQ(mesh.faceCount(), 16u);
  const MeshDiagnostics d = diagnose(mesh);
  EXPECT_EQ(d.verdict, Verdict::Disk);
  EXPECT_EQ(d.boundaryLoopLengths, std::vector<std::size_t>{12});
  EXPECT_DOUBLE_EQ(d.area, 8.0);
}

TEST(Cleanup, ExactWeldIgnoresNearbyVerticesThatAToleranceWelds) {
  Mesh exact = makeTwoGridsSharingAnEdge(1e-6);
  CleanupOptions options;
  EXPECT_EQ(cleanup(exact, options).weldedVertices, 0u);
  EXPECT_EQ(diagnose(exact).components, 2u);

  Mesh close = makeTwoGridsSharingAnEdge(1e-6);
  options.weldTolerance = 1e-3;
  const CleanupReport report = cleanup(close, options);
  EXPECT_EQ(report.weldedVertices, 3u);
  EXPECT_EQ(diagnose(close).verdict, Verdict::Disk);
  // The representative is the lowest index: the first grid's vertex, at x = 2 exactly.
  for (const Vec3d& p : close.positions) EXPECT_TRUE(p.x <= 2.0 || p.x >= 3.0) << p.x;

  Mesh tooFar = makeTwoGridsSharingAnEdge(1e-2);
  EXPECT_EQ(cleanup(tooFar, options).weldedVertices, 0u);
}

TEST(Cleanup, ToleranceWeldJoinsChainsAcrossGridCells) {
  Mesh mesh;
  // Four points 0.6 apart along x, tolerance 1: each welds to its neighbour, all to vertex 0.
  mesh.positions = {{0, 0, 0}, {0.6, 0, 0}, {1.2, 0, 0}, {1.8, 0, 0}, {0, 5, 0}, {5, 0, 0}};
  mesh.faces = {{0, 5, 4}, {1, 5, 4}, {2, 5, 4}, {3, 5, 4}};
  CleanupOptions options;
  options.weldTolerance = 1.0;
  options.dropDegenerateFaces = false;
  options.dropDuplicateFaces = false;
  options.dropUnreferencedVertices = false;
  const CleanupReport report = cleanup(mesh, options);
  EXPECT_EQ(report.weldedVertices, 3u);
  for (const Face& f : mesh.faces) EXPECT_EQ(f, (Face{0, 5, 4}));
}

TEST(Cleanup, WeldedVertexKeepsTheAttributesOfTheLowestIndex) {
  Mesh mesh;
  mesh.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 0, 0}, {1, 1, 0}};
  mesh.uvs = {{0, 0}, {0.1, 0.1}, {0.2, 0.2}, {0.3, 0.3}, {0.4, 0.4}};
  mesh.normals = {{0, 0, 1}, {0, 0, 1}, {0, 0, 1}, {1, 0, 0}, {0, 0, 1}};
  mesh.faces = {{0, 1, 2}, {3, 4, 2}};
  const CleanupReport report = cleanup(mesh);
  EXPECT_EQ(report.weldedVertices, 1u);
  ASSERT_EQ(mesh.vertexCount(), 4u);
  EXPECT_EQ(mesh.faces[1], (Face{1, 3, 2}));
  EXPECT_EQ(mesh.uvs[1], (Vec2d{0.1, 0.1}));
  EXPECT_EQ(mesh.normals[1], (Vec3d{0, 0, 1}));
  EXPECT_EQ(mesh.uvs[3], (Vec2d{0.4, 0.4}));
}

TEST(Cleanup, DropsDegenerateFacesAfterWeldingAndDuplicatesKeepingTheFirst) {
  Mesh mesh = makeGrid(2, 2);
  mesh.positions.push_back(mesh.positions[1]);                                   // 9: a copy of vertex 1
  mesh.faces.push_back({0, 1, 9});                                               // degenerate once welded
  mesh.faces.push_back({mesh.faces[3][1], mesh.faces[3][2], mesh.faces[3][0]});  // duplicate of face 3
  mesh.positions.push_back({0.5, 0, 0});                                         // 10: on the edge 0–1
  mesh.faces.push_back({0, 1, 10});                                              // zero area
  const std::vector<Face> grid = makeGrid(2, 2).faces;
  const CleanupReport report = cleanup(mesh);
  EXPECT_EQ(report.weldedVertices, 1u);
  EXPECT_EQ(report.droppedDegenerateFaces, 2u);
  EXPECT_EQ(report.droppedDuplicateFaces, 1u);
  EXPECT_EQ(report.droppedUnreferencedVertices, 2u);
  EXPECT_EQ(mesh.faces, grid);
  EXPECT_EQ(diagnose(mesh).verdict, Verdict::Disk);
}

TEST(Cleanup, OrientsShuffledFacesToTheStoredMajority) {
  // Like cgal_oblong-shuffled.off: a disk whose faces were flipped at random.
  const int n = 6;
  Mesh mesh = makeGrid(n, n);
  std::size_t flipped = 0;
  for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
    if ((f * 7 + 3) % 5 < 2) {  // 40 % of the faces, scattered
      std::swap(mesh.faces[f][1], mesh.faces[f][2]);
      ++flipped;
    }
  }
  ASSERT_GT(diagnose(mesh).inconsistentEdges, 0u);
  const CleanupReport report = cleanup(mesh);
  EXPECT_EQ(report.flippedFaces, flipped);
  EXPECT_EQ(report.nonOrientableComponents, 0u);
  EXPECT_EQ(diagnose(mesh).inconsistentEdges, 0u);
  for (int sign : zSigns(mesh)) EXPECT_EQ(sign, 1);

  // When most faces are flipped, the flipped orientation is the majority and wins.
  Mesh mostly = makeGrid(n, n);
  std::size_t kept = 0;
  for (std::size_t f = 0; f < mostly.faces.size(); ++f) {
    if ((f * 7 + 3) % 5 < 2) {
      ++kept;
    } else {
      std::swap(mostly.faces[f][1], mostly.faces[f][2]);
    }
  }
  EXPECT_EQ(cleanup(mostly).flippedFaces, kept);
  for (int sign : zSigns(mostly)) EXPECT_EQ(sign, -1);
}

TEST(Cleanup, OrientsEachComponentByItsOwnMajority) {
  Mesh mesh = makeGrid(3, 3);
  Mesh down = makeGrid(2, 2);
  for (Face& f : down.faces) std::swap(f[1], f[2]);
  std::swap(down.faces[0][1], down.faces[0][2]);  // one face of the down grid points up
  append(mesh, down, {10, 0, 0});
  const CleanupReport report = cleanup(mesh);
  EXPECT_EQ(report.flippedFaces, 1u);
  const std::vector<int> signs = zSigns(mesh);
  for (std::size_t f = 0; f < signs.size(); ++f) EXPECT_EQ(signs[f], f < 18 ? 1 : -1) << f;
}

TEST(Cleanup, ReportsAMoebiusStripAsNonOrientable) {
  Mesh mesh = test::makeMoebiusStrip(8);
  const CleanupReport report = cleanup(mesh);
  EXPECT_EQ(report.nonOrientableComponents, 1u);
  EXPECT_EQ(diagnose(mesh).inconsistentEdges, 1u);  // one edge must stay inconsistent
  EXPECT_NE(report.describe().find("1 component could not be oriented consistently"), std::string::npos)
      << report.describe();
}

TEST(Cleanup, KeepsTheLargestComponentByFaceCountThenArea) {
  Mesh mesh = makeGrid(1, 1);
  append(mesh, makeGrid(3, 3), {10, 0, 0});
  append(mesh, makeGrid(2, 1), {20, 0, 0});
  CleanupOptions options;
  options.keepLargestComponent = true;
  const CleanupReport report = cleanup(mesh, options);
  EXPECT_EQ(report.droppedComponents, 2u);
  EXPECT_EQ(report.droppedComponentFaces, 6u);
  EXPECT_EQ(report.droppedUnreferencedVertices, 10u);
  EXPECT_EQ(mesh.faceCount(), 18u);
  EXPECT_EQ(mesh.vertexCount(), 16u);
  EXPECT_EQ(mesh.positions.front(), (Vec3d{10, 0, 0}));

  // Equal face counts: the larger area wins; equal areas: the one with the lower face index.
  Mesh tie = makeGrid(2, 2, 1.0);
  append(tie, makeGrid(2, 2, 2.0), {10, 0, 0});
  cleanup(tie, options);
  EXPECT_EQ(tie.positions.front(), (Vec3d{10, 0, 0}));
  Mesh same = makeGrid(2, 2);
  append(same, makeGrid(2, 2), {10, 0, 0});
  cleanup(same, options);
  EXPECT_EQ(same.positions.front(), (Vec3d{0, 0, 0}));
}

TEST(Cleanup, CompactionKeepsAttributesWithTheirVertices) {
  Mesh mesh = makeGrid(2, 2);
  // Insert unreferenced vertices at the front, in the middle and at the end.
  Mesh spaced;
  for (std::size_t v = 0; v < mesh.positions.size(); ++v) {
    if (v == 0 || v == 4) spaced.positions.push_back({-1, -1, -1});
    spaced.positions.push_back(mesh.positions[v]);
  }
  spaced.positions.push_back({-1, -1, -1});
  const auto shifted = [](std::uint32_t v) { return v + 1 + (v >= 4 ? 1 : 0); };
  for (const Face& f : mesh.faces) spaced.faces.push_back({shifted(f[0]), shifted(f[1]), shifted(f[2])});
  for (std::size_t v = 0; v < spaced.positions.size(); ++v) {
    spaced.uvs.push_back({double(v), -double(v)});
    spaced.normals.push_back({0, 0, double(v)});
  }
  const CleanupReport report = cleanup(spaced);
  EXPECT_EQ(report.droppedUnreferencedVertices, 3u);
  EXPECT_EQ(report.weldedVertices, 2u);  // the three (-1, -1, -1) are one position
  ASSERT_EQ(spaced.vertexCount(), 9u);
  EXPECT_EQ(spaced.positions, mesh.positions);
  EXPECT_EQ(spaced.faces, mesh.faces);
  for (std::uint32_t v = 0; v < 9; ++v) {
    EXPECT_EQ(spaced.uvs[v], (Vec2d{double(shifted(v)), -double(shifted(v))}));
    EXPECT_EQ(spaced.normals[v], (Vec3d{0, 0, double(shifted(v))}));
  }
}

TEST(Cleanup, StepsCanBeSwitchedOff) {
  Mesh mesh = makeTwoGridsSharingAnEdge(0.0);
  mesh.positions.push_back({7, 7, 7});
  std::swap(mesh.faces[0][1], mesh.faces[0][2]);
  const Mesh before = mesh;
  CleanupOptions options;
  options.weldVertices = false;
  options.dropDegenerateFaces = false;
  options.dropDuplicateFaces = false;
  options.orientConsistently = false;
  options.dropUnreferencedVertices = false;
  const CleanupReport report = cleanup(mesh, options);
  EXPECT_FALSE(report.changedAnything());
  EXPECT_EQ(report.describe(), "");
  EXPECT_EQ(mesh.positions, before.positions);
  EXPECT_EQ(mesh.faces, before.faces);
}

TEST(Cleanup, DescribesEachStepThatChangedSomething) {
  Mesh mesh = makeTwoGridsSharingAnEdge(0.0);
  std::swap(mesh.faces[0][1], mesh.faces[0][2]);
  const std::string text = cleanup(mesh).describe();
  EXPECT_EQ(text,
            "welded 3 vertices into others\n"
            "flipped 1 face to a consistent orientation\n"
            "dropped 3 unreferenced vertices\n");
}

TEST(Cleanup, CancelThroughProgressThrowsAndLeavesTheMeshAlone) {
  Mesh mesh = makeTwoGridsSharingAnEdge(0.0);
  const Mesh before = mesh;
  std::vector<std::string> stages;
  CleanupOptions options;
  options.progress = Progress([&stages](double, std::string_view stage) {
    stages.emplace_back(stage);
    return stages.size() < 3;  // cancel at the third step
  });
  EXPECT_THROW(cleanup(mesh, options), CancelledError);
  EXPECT_EQ(stages.size(), 3u);
  EXPECT_EQ(mesh.positions, before.positions);
  EXPECT_EQ(mesh.faces, before.faces);
}

TEST(Cleanup, RejectsInvalidInput) {
  Mesh mesh = makeGrid(1, 1);
  EXPECT_THROW(cleanup(mesh, CleanupOptions{.weldTolerance = -1.0}), InvalidInputError);
  test::expectFaceIndexOutOfRangeRejected([](Mesh& m) { cleanup(m); }, 9);
}

TEST(Cleanup, IsDeterministic) {
  Mesh a = makeTwoGridsSharingAnEdge(1e-4);
  for (std::size_t f = 0; f < a.faces.size(); f += 3) std::swap(a.faces[f][1], a.faces[f][2]);
  Mesh b = a;
  CleanupOptions options;
  options.weldTolerance = 1e-3;
  cleanup(a, options);
  cleanup(b, options);
  EXPECT_EQ(a.positions, b.positions);
  EXPECT_EQ(a.faces, b.faces);
}

}  // namespace
}  // namespace unfurl::segment
