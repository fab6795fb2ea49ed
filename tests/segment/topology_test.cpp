#include "unfurl/segment/topology.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <vector>

#include "test_support.hpp"
#include "unfurl/core/error.hpp"

using namespace unfurl;
using namespace unfurl::segment;

TEST(Topology, LabelsComponentsInOrderOfTheirFirstFace) {
  Mesh mesh = test::makeGrid(2, 1);  // 4 faces, one component
  EXPECT_EQ(faceComponents(mesh), 1u);
  const auto offset = std::uint32_t(mesh.positions.size());
  for (const Vec3d p : test::makeGrid(1, 1).positions) mesh.positions.push_back(p + Vec3d{10, 0, 0});
  // Interleave: a face of the second grid before the rest of the first one.
  mesh.faces.insert(mesh.faces.begin() + 1, Face{offset, offset + 1, offset + 3});
  mesh.faces.push_back({offset, offset + 3, offset + 2});
  std::vector<std::uint32_t> labels;
  EXPECT_EQ(faceComponents(mesh, &labels), 2u);
  EXPECT_EQ(labels, (std::vector<std::uint32_t>{0, 1, 0, 0, 0, 1}));
  EXPECT_EQ(faceComponents(Mesh{}), 0u);
}

TEST(Topology, TouchingAtOneVertexIsOneComponent) {
  Mesh bowtie;
  bowtie.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {-1, 0, 0}, {0, -1, 0}};
  bowtie.faces = {{0, 1, 2}, {0, 3, 4}};
  EXPECT_EQ(faceComponents(bowtie), 1u);
}

TEST(Topology, EdgeFaceCountsEqualTheCountOfSortedEdges) {
  // Two ways to count: the counting pass over each vertex's faces, and sorting the undirected edges.
  Mesh mesh = test::makeGrid(7, 5);
  const auto last = std::uint32_t(mesh.positions.size() - 1);
  mesh.faces.push_back({0, 1, last});      // a boundary edge of the grid, with a second face
  mesh.faces.push_back({1, 0, last - 1});  // and a third
  mesh.faces.push_back({2, 1, 8});         // reversed orientation: still counts for {1, 2} and {1, 8}
  std::vector<std::uint64_t> keys;
  for (const Face& t : mesh.faces) {
    for (int k = 0; k < 3; ++k) {
      const std::uint64_t a = t[k], b = t[(k + 1) % 3];
      keys.push_back(std::min(a, b) << 32 | std::max(a, b));
    }
  }
  std::sort(keys.begin(), keys.end());
  const std::vector<std::uint8_t> counts = edgeFaceCounts(mesh);
  ASSERT_EQ(counts.size(), 3 * mesh.faces.size());
  for (std::size_t h = 0; h < keys.size(); ++h) {
    const Face& t = mesh.faces[h / 3];
    const std::uint64_t a = t[h % 3], b = t[(h % 3 + 1) % 3], key = std::min(a, b) << 32 | std::max(a, b);
    const auto range = std::equal_range(keys.begin(), keys.end(), key);
    EXPECT_EQ(counts[h], std::size_t(range.second - range.first)) << "half-edge " << h;
  }
  EXPECT_EQ(counts[3 * (mesh.faces.size() - 3)], 3);  // the edge {0, 1}
  // A repeated index makes no edge; an index out of range is refused.
  Mesh sliver;
  sliver.positions = {{0, 0, 0}, {1, 0, 0}};
  sliver.faces = {{0, 0, 1}};
  EXPECT_EQ(edgeFaceCounts(sliver), (std::vector<std::uint8_t>{0, 1, 1}));
  sliver.faces = {{0, 1, 2}};
  EXPECT_THROW(edgeFaceCounts(sliver), InvalidInputError);
}

TEST(Topology, InteriorVerticesHaveOnlyTwoFaceEdges) {
  const Mesh grid = test::makeGrid(3, 3);  // 16 vertices, the 4 inner ones are interior
  const auto interior = interiorVertexFlags(grid);
  for (int j = 0; j <= 3; ++j) {
    for (int i = 0; i <= 3; ++i) {
      const bool inner = i > 0 && i < 3 && j > 0 && j < 3;
      EXPECT_EQ(interior[std::size_t(j * 4 + i)], inner ? 1 : 0) << i << "," << j;
    }
  }
  // Closed: every vertex interior; an unreferenced vertex never is.
  Mesh tet = test::makeTetrahedron();
  tet.positions.push_back({5, 5, 5});
  EXPECT_EQ(interiorVertexFlags(tet), (std::vector<std::uint8_t>{1, 1, 1, 1, 0}));
  // A third face on an edge makes its ends non-interior.
  Mesh fan = tet;
  fan.faces.push_back({0, 1, 4});
  const auto f = interiorVertexFlags(fan);
  EXPECT_EQ(f[0], 0);
  EXPECT_EQ(f[1], 0);
}

TEST(Topology, BoundaryDistanceOfAGridIsTheEdgeDistanceToTheNearestSide) {
  // A 10 x 6 grid of spacing 2: along grid edges the nearest side is min(i, 10 − i, j, 6 − j) steps.
  const Mesh grid = test::makeGrid(10, 6, 2.0);
  const std::vector<double> d = boundaryDistances(grid);
  ASSERT_EQ(d.size(), grid.vertexCount());
  for (int j = 0; j <= 6; ++j) {
    for (int i = 0; i <= 10; ++i) {
      EXPECT_DOUBLE_EQ(d[std::size_t(j * 11 + i)], 2.0 * std::min({i, 10 - i, j, 6 - j})) << i << " " << j;
    }
  }
}
