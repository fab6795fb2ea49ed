#include "unfurl/segment/repair.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "test_support.hpp"
#include "unfurl/segment/diagnostics.hpp"

namespace unfurl::segment {
namespace {

// A strip of nu × nv quads around a circle of radius R, width w; with `twist` the far end is
// glued to the start after a half turn (a Möbius strip), else straight (an annulus).
Mesh makeStrip(int nu, int nv, bool twist, double radius = 5.0, double width = 2.0) {
  Mesh m;
  for (int i = 0; i < nu; ++i) {
    const double t = 2.0 * kPi * i / nu, half = 0.5 * t;
    for (int j = 0; j <= nv; ++j) {
      const double s = width * (double(j) / nv - 0.5);
      const double r = radius + s * (twist ? std::cos(half) : 1.0), z = twist ? s * std::sin(half) : 0.0;
      m.positions.push_back({r * std::cos(t), r * std::sin(t), z});
    }
  }
  auto id = [&](int i, int j) -> std::uint32_t {
    if (i == nu) {
      i = 0;
      if (twist) j = nv - j;
    }
    return std::uint32_t(i * (nv + 1) + j);
  };
  for (int i = 0; i < nu; ++i) {
    for (int j = 0; j < nv; ++j) {
      m.faces.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      m.faces.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  }
  return m;
}

Mesh makeTorus(int nu, int nv, double R = 3.0, double r = 1.0) {
  Mesh m;
  for (int i = 0; i < nu; ++i) {
    for (int j = 0; j < nv; ++j) {
      const double a = 2.0 * kPi * i / nu, b = 2.0 * kPi * j / nv;
      m.positions.push_back(
          {(R + r * std::cos(b)) * std::cos(a), (R + r * std::cos(b)) * std::sin(a), r * std::sin(b)});
    }
  }
  auto id = [&](int i, int j) { return std::uint32_t((i % nu) * nv + (j % nv)); };
  for (int i = 0; i < nu; ++i) {
    for (int j = 0; j < nv; ++j) {
      m.faces.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      m.faces.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  }
  return m;
}

// A UV sphere: poles plus (rings − 1) × segments vertices, outward-facing.
Mesh makeSphere(int rings, int segments, double radius = 2.0) {
  Mesh m;
  m.positions.push_back({0, 0, radius});
  for (int i = 1; i < rings; ++i) {
    const double p = kPi * i / rings;
    for (int j = 0; j < segments; ++j) {
      const double a = 2.0 * kPi * j / segments;
      m.positions.push_back(
          {radius * std::sin(p) * std::cos(a), radius * std::sin(p) * std::sin(a), radius * std::cos(p)});
    }
  }
  m.positions.push_back({0, 0, -radius});
  const auto south = std::uint32_t(m.positions.size() - 1);
  auto id = [&](int ring, int j) { return std::uint32_t(1 + (ring - 1) * segments + (j % segments)); };
  for (int j = 0; j < segments; ++j) m.faces.push_back({0, id(1, j), id(1, j + 1)});
  for (int i = 1; i + 1 < rings; ++i) {
    for (int j = 0; j < segments; ++j) {
      m.faces.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      m.faces.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  }
  for (int j = 0; j < segments; ++j) m.faces.push_back({id(rings - 1, j), south, id(rings - 1, j + 1)});
  return m;
}

// Every component of the repaired mesh is a manifold, oriented disk (possibly with holes).
void expectFlattenable(const RepairResult& r) {
  const MeshDiagnostics d = diagnose(r.mesh);
  EXPECT_EQ(d.nonManifoldEdges, 0u);
  EXPECT_EQ(d.nonManifoldVertices, 0u);
  EXPECT_TRUE(d.orientable);
  EXPECT_EQ(d.inconsistentEdges, 0u);
  EXPECT_EQ(d.genus, 0);
  EXPECT_GE(d.boundaryLoops, d.components);
  EXPECT_EQ(r.vertexOrigin.size(), r.mesh.positions.size());
  EXPECT_EQ(r.faceOrigin.size(), r.mesh.faces.size());
}

TEST(Repair, LeavesADiskUnchanged) {
  const Mesh grid = test::makeGrid(4, 3);
  const RepairResult r = repairMesh(grid);
  EXPECT_FALSE(r.changed());
  EXPECT_TRUE(r.describe().empty());
  EXPECT_EQ(r.mesh.faces, grid.faces);
  EXPECT_EQ(r.mesh.positions.size(), grid.positions.size());
  EXPECT_EQ(r.components, 1u);
}

TEST(Repair, SplitsABowTieVertexIntoTwoCharts) {
  Mesh bowtie;
  bowtie.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {-1, 0, 0}, {0, -1, 0}};
  bowtie.faces = {{0, 1, 2}, {0, 3, 4}};
  const RepairResult r = repairMesh(bowtie);
  ASSERT_EQ(r.splitVertices.size(), 1u);
  EXPECT_EQ(r.splitVertices[0].vertex, 0u);
  EXPECT_EQ(r.splitVertices[0].copies, 1u);
  EXPECT_EQ(r.addedVertices, 1u);
  EXPECT_EQ(r.mesh.positions.size(), 6u);
  EXPECT_EQ(r.vertexOrigin[5], 0u);
  EXPECT_EQ(r.components, 2u);
  EXPECT_TRUE(r.cuts.empty());
  expectFlattenable(r);
  ASSERT_FALSE(r.describe().empty());
  EXPECT_NE(r.describe()[0].find("split 1 non-manifold vertex"), std::string::npos) << r.describe()[0];
}

TEST(Repair, DropsOneFaceOfThreeOnAnEdge) {
  Mesh fin;
  fin.positions = {{0, 0, 0}, {1, 0, 0}, {0.5, 1, 0}, {0.5, -1, 0}, {0.5, 0, 1}};
  fin.faces = {{0, 1, 2}, {1, 0, 3}, {0, 1, 4}};
  const RepairResult r = repairMesh(fin);
  EXPECT_EQ(r.nonManifoldEdges, 1u);
  ASSERT_EQ(r.droppedNonManifoldFaces.size(), 1u);
  EXPECT_EQ(r.droppedNonManifoldFaces[0], 2u);  // ties go to the higher index
  EXPECT_EQ(r.mesh.faces.size(), 2u);
  EXPECT_EQ(r.faceOrigin, (std::vector<std::uint32_t>{0, 1}));
  EXPECT_EQ(r.components, 1u);
  expectFlattenable(r);
}

TEST(Repair, DropsDegenerateAndDuplicateFaces) {
  Mesh m = test::makeGrid(2, 1);
  m.faces.push_back(m.faces[1]);  // face 4 duplicates face 1
  m.faces.push_back({0, 0, 1});   // face 5 repeats a vertex
  const RepairResult r = repairMesh(m);
  EXPECT_EQ(r.droppedDuplicateFaces, (std::vector<std::uint32_t>{4}));
  EXPECT_EQ(r.droppedDegenerateFaces, (std::vector<std::uint32_t>{5}));
  EXPECT_EQ(r.mesh.faces.size(), 4u);
  expectFlattenable(r);
}

TEST(Repair, OrientsAnInconsistentDiskWithoutCutting) {
  Mesh m = test::makeGrid(3, 3);
  std::swap(m.faces[4][1], m.faces[4][2]);
  const RepairResult r = repairMesh(m);
  EXPECT_EQ(r.flippedFaces, (std::vector<std::uint32_t>{4}));
  EXPECT_TRUE(r.cuts.empty());
  EXPECT_EQ(r.addedVertices, 0u);
  expectFlattenable(r);
}

TEST(Repair, CutsAMobiusStripIntoAnOrientableDisk) {
  const Mesh mobius = makeStrip(24, 3, true);
  ASSERT_FALSE(diagnose(mobius).orientable);
  const RepairResult r = repairMesh(mobius);
  ASSERT_EQ(r.cuts.size(), 1u);
  EXPECT_EQ(r.cuts[0].reason, CutReason::NonOrientable);
  // Across the strip, where the two fronts of the search meet: at least its 3 rows of quads.
  EXPECT_GE(r.cuts[0].edges.size(), 3u);
  EXPECT_LE(r.cuts[0].edges.size(), 7u);
  EXPECT_EQ(r.components, 1u);
  expectFlattenable(r);
  EXPECT_EQ(diagnose(r.mesh).verdict, Verdict::Disk);
}

TEST(Repair, LeavesAnAnnulusAlone) {
  const RepairResult r = repairMesh(makeStrip(24, 3, false));
  EXPECT_FALSE(r.changed());
}

TEST(Repair, CutsAClosedTetrahedronOpenAlongTwoEdges) {
  const RepairResult r = repairMesh(test::makeTetrahedron());
  ASSERT_EQ(r.cuts.size(), 1u);
  EXPECT_EQ(r.cuts[0].reason, CutReason::Closed);
  EXPECT_EQ(r.cuts[0].edges.size(), 2u);
  EXPECT_EQ(r.addedVertices, 1u);
  EXPECT_EQ(r.mesh.faces.size(), 4u);
  expectFlattenable(r);
  EXPECT_EQ(diagnose(r.mesh).verdict, Verdict::Disk);
}

TEST(Repair, CutsASphereBetweenItsPoles) {
  const Mesh sphere = makeSphere(8, 12);
  const RepairResult r = repairMesh(sphere);
  ASSERT_EQ(r.cuts.size(), 1u);
  EXPECT_EQ(r.cuts[0].reason, CutReason::Closed);
  // The farthest pair of a UV sphere are its poles: a meridian of `rings` edges, length ≈ π r.
  EXPECT_EQ(r.cuts[0].edges.size(), 8u);
  EXPECT_NEAR(r.cuts[0].length, kPi * 2.0, 0.1);
  EXPECT_EQ(r.addedVertices, 7u);  // the interior vertices of the path
  expectFlattenable(r);
  EXPECT_EQ(diagnose(r.mesh).verdict, Verdict::Disk);
}

TEST(Repair, CutsATorusAlongTwoLoopsIntoADisk) {
  const Mesh torus = makeTorus(16, 8);
  ASSERT_EQ(diagnose(torus).genus, 1);
  const RepairResult r = repairMesh(torus);
  ASSERT_EQ(r.cuts.size(), 1u);
  EXPECT_EQ(r.cuts[0].reason, CutReason::Handles);
  EXPECT_EQ(r.cuts[0].genus, 1u);
  expectFlattenable(r);
  EXPECT_EQ(diagnose(r.mesh).verdict, Verdict::Disk);
  // Two loops meeting at one vertex: that vertex becomes 4 corners (+3), the others 2 (+1 each).
  EXPECT_EQ(r.addedVertices, r.cuts[0].edges.size() + 1);
}

TEST(Repair, CutsAHandleOfATorusWithAHoleAndKeepsTheHole) {
  Mesh torus = makeTorus(16, 8);
  torus.faces.erase(torus.faces.begin(), torus.faces.begin() + 2);  // one quad removed: a hole
  const RepairResult r = repairMesh(torus);
  ASSERT_EQ(r.cuts.size(), 1u);
  EXPECT_EQ(r.cuts[0].reason, CutReason::Handles);
  expectFlattenable(r);
  EXPECT_EQ(diagnose(r.mesh).components, 1u);
}

TEST(Repair, CutsASphereWithAPinholeFromItsBoundary) {
  Mesh sphere = makeSphere(24, 32);
  sphere.faces.erase(sphere.faces.begin());  // one tiny triangle at the north pole
  const RepairResult r = repairMesh(sphere);
  ASSERT_EQ(r.cuts.size(), 1u);
  EXPECT_EQ(r.cuts[0].reason, CutReason::NearlyClosed);
  expectFlattenable(r);
}

}  // namespace
}  // namespace unfurl::segment
