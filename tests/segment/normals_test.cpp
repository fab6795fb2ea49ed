#include "unfurl/segment/normals.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "test_support.hpp"
#include "unfurl/core/error.hpp"

namespace unfurl::segment {
namespace {

using test::makeGrid;

/// An open tube of radius r around the z axis: n segments around, m rings along.
Mesh makeTube(int n, int m, double r) {
  Mesh mesh;
  for (int j = 0; j <= m; ++j) {
    for (int i = 0; i < n; ++i) {
      const double t = 2 * kPi * i / n;
      mesh.positions.push_back({r * std::cos(t), r * std::sin(t), 0.25 * j});
    }
  }
  const auto id = [n](int i, int j) { return std::uint32_t(j * n + i % n); };
  for (int j = 0; j < m; ++j) {
    for (int i = 0; i < n; ++i) {  // counter-clockwise seen from outside
      mesh.faces.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      mesh.faces.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  }
  return mesh;
}

/// The band of a latitude-longitude sphere of radius r between latitudes ±60° (no pole caps,
/// whose slivers make any per-vertex normal less accurate).
Mesh makeSphereBand(int n, int m, double r) {
  Mesh mesh;
  for (int j = 0; j <= m; ++j) {
    const double lat = (-60.0 + 120.0 * j / m) * kPi / 180.0;
    for (int i = 0; i < n; ++i) {
      const double lon = 2 * kPi * i / n;
      mesh.positions.push_back(
          {r * std::cos(lat) * std::cos(lon), r * std::cos(lat) * std::sin(lon), r * std::sin(lat)});
    }
  }
  const auto id = [n](int i, int j) { return std::uint32_t(j * n + i % n); };
  for (int j = 0; j < m; ++j) {
    for (int i = 0; i < n; ++i) {
      mesh.faces.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      mesh.faces.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  }
  return mesh;
}

double angleBetween(Vec3d a, Vec3d b) { return std::atan2(norm(cross(a, b)), dot(a, b)); }

TEST(Normals, PlaneGetsExactlyPlusZWithBothWeightings) {
  for (NormalWeighting weighting : {NormalWeighting::Area, NormalWeighting::Angle}) {
    Mesh mesh = makeGrid(4, 3, 0.7);
    NormalOptions options;
    options.weighting = weighting;
    computeVertexNormals(mesh, options);
    ASSERT_EQ(mesh.normals.size(), mesh.vertexCount());
    for (const Vec3d& n : mesh.normals) EXPECT_EQ(n, (Vec3d{0, 0, 1}));
  }
  Mesh down = makeGrid(3, 3);
  for (Face& f : down.faces) std::swap(f[1], f[2]);
  computeVertexNormals(down);
  for (const Vec3d& n : down.normals) EXPECT_EQ(n, (Vec3d{0, 0, -1}));
}

TEST(Normals, TubeNormalsAreRadial) {
  Mesh mesh = makeTube(96, 12, 5.0);
  computeVertexNormals(mesh);
  for (std::size_t v = 0; v < mesh.vertexCount(); ++v) {
    const Vec3d radial = normalized(Vec3d{mesh.positions[v].x, mesh.positions[v].y, 0.0});
    EXPECT_NEAR(norm(mesh.normals[v]), 1.0, 1e-12);
    EXPECT_LT(norm(mesh.normals[v] - radial), 1e-3) << "vertex " << v;
  }
}

TEST(Normals, SphereNormalsAreRadialAwayFromTheBorder) {
  const int n = 128, m = 48;
  for (NormalWeighting weighting : {NormalWeighting::Area, NormalWeighting::Angle}) {
    Mesh mesh = makeSphereBand(n, m, 3.0);
    NormalOptions options;
    options.weighting = weighting;
    computeVertexNormals(mesh, options);
    for (std::size_t v = n; v + n < mesh.vertexCount(); ++v) {  // skip the two border rows
      EXPECT_LT(norm(mesh.normals[v] - normalized(mesh.positions[v])), 1e-3) << "vertex " << v;
    }
  }
}

TEST(Normals, AreaAndAngleWeightingDifferOnAnAsymmetricFan) {
  // Vertex 0 with two faces of equal area 1/2: corner angles 90° (normal +z) and 45° (normal −x).
  Mesh mesh;
  mesh.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 1, -1}};
  mesh.faces = {{0, 1, 2}, {0, 2, 3}};
  NormalOptions options;
  options.weighting = NormalWeighting::Area;
  computeVertexNormals(mesh, options);
  const Vec3d byArea = mesh.normals[0];
  EXPECT_NEAR(byArea.x, -1 / std::sqrt(2.0), 1e-15);
  EXPECT_NEAR(byArea.y, 0.0, 1e-15);
  EXPECT_NEAR(byArea.z, 1 / std::sqrt(2.0), 1e-15);

  options.weighting = NormalWeighting::Angle;
  computeVertexNormals(mesh, options);
  const Vec3d byAngle = mesh.normals[0];  // (π/2)·(0, 0, 1) + (π/4)·(−1, 0, 0) ∝ (−1, 0, 2)
  EXPECT_NEAR(byAngle.x, -1 / std::sqrt(5.0), 1e-15);
  EXPECT_NEAR(byAngle.y, 0.0, 1e-15);
  EXPECT_NEAR(byAngle.z, 2 / std::sqrt(5.0), 1e-15);
  // Vertex 1 only touches the first face, vertex 3 only the second.
  EXPECT_EQ(mesh.normals[1], (Vec3d{0, 0, 1}));
  EXPECT_EQ(mesh.normals[3], (Vec3d{-1, 0, 0}));
}

TEST(Normals, FlippedFaceStillGetsConsistentNormals) {
  Mesh mesh = makeGrid(3, 3);
  std::swap(mesh.faces[8][1], mesh.faces[8][2]);  // an interior face
  std::swap(mesh.faces[4][1], mesh.faces[4][2]);  // the only face of corner vertex 3
  const Mesh stored = mesh;
  computeVertexNormals(mesh);
  for (const Vec3d& n : mesh.normals) EXPECT_EQ(n, (Vec3d{0, 0, 1}));
  EXPECT_EQ(mesh.faces, stored.faces);  // the mesh itself is not reoriented

  NormalOptions asStored;
  asStored.orientConsistently = false;
  computeVertexNormals(mesh, asStored);
  EXPECT_EQ(mesh.normals[3], (Vec3d{0, 0, -1}));
  EXPECT_EQ(mesh.normals[0], (Vec3d{0, 0, 1}));
}

TEST(Normals, VerticesWithoutProperFacesGetZero) {
  Mesh mesh = makeGrid(1, 1);
  mesh.positions.push_back({5, 5, 5});  // 4: unreferenced
  mesh.positions.push_back({6, 6, 6});  // 5
  mesh.positions.push_back({7, 7, 7});  // 6: collinear with 5 and 0
  mesh.faces.push_back({5, 5, 6});      // repeated index
  mesh.faces.push_back({0, 5, 6});      // zero area
  NormalOptions options;
  options.smoothingRadius = 2.0;
  computeVertexNormals(mesh, options);
  EXPECT_EQ(mesh.normals[4], Vec3d{});
  EXPECT_EQ(mesh.normals[5], Vec3d{});
  EXPECT_EQ(mesh.normals[6], Vec3d{});
  EXPECT_EQ(mesh.normals[0], (Vec3d{0, 0, 1}));
}

TEST(Normals, SmoothingReducesTheDeviationOfANoisyPlane) {
  Mesh mesh = makeGrid(30, 30);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> noise(-0.15, 0.15);
  for (Vec3d& p : mesh.positions) p.z = noise(rng);
  const auto meanDeviation = [&mesh] {
    double sum = 0.0;
    for (const Vec3d& n : mesh.normals) sum += angleBetween(n, {0, 0, 1});
    return sum / double(mesh.normals.size());
  };
  computeVertexNormals(mesh);
  const double raw = meanDeviation();
  NormalOptions options;
  options.smoothingRadius = 3.0;
  computeVertexNormals(mesh, options);
  const double smoothed = meanDeviation();
  for (const Vec3d& n : mesh.normals) EXPECT_NEAR(norm(n), 1.0, 1e-12);
  EXPECT_GT(raw, 0.05);
  EXPECT_LT(smoothed, 0.5 * raw) << "raw " << raw << ", smoothed " << smoothed;
}

TEST(Normals, SmoothingDoesNotMixParallelSheetsOneVoxelApart) {
  // Two wraps of a scroll 1 voxel apart facing opposite ways: reaching over space with r = 3
  // would mix them (and cancel); reaching over the mesh keeps each sheet's own normal.
  Mesh mesh = makeGrid(10, 10);
  Mesh back = makeGrid(10, 10);
  for (Face& f : back.faces) std::swap(f[1], f[2]);
  const auto base = std::uint32_t(mesh.positions.size());
  for (const Vec3d& p : back.positions) mesh.positions.push_back(p + Vec3d{0, 0, 1});
  for (const Face& f : back.faces) mesh.faces.push_back({f[0] + base, f[1] + base, f[2] + base});
  NormalOptions options;
  options.smoothingRadius = 3.0;
  computeVertexNormals(mesh, options);
  for (std::size_t v = 0; v < mesh.vertexCount(); ++v) {
    EXPECT_EQ(mesh.normals[v], (Vec3d{0, 0, v < base ? 1.0 : -1.0})) << "vertex " << v;
  }
}

TEST(Normals, SmoothingWeightsFallOffWithDistance) {
  // A strip folded by 90° along x = 1: the vertex at x = 0 sees only its own side within r = 1,
  // the vertices on the fold see both.
  Mesh mesh;
  mesh.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}, {1, 0, -1}, {1, 1, -1}};
  mesh.faces = {{0, 1, 3}, {0, 3, 2}, {1, 4, 5}, {1, 5, 3}};
  computeVertexNormals(mesh);
  const Vec3d fold = mesh.normals[1];
  NormalOptions options;
  options.smoothingRadius = 1.0;
  computeVertexNormals(mesh, options);
  // At x = 0, the fold vertices are at distance 1 (weight 0) and √2: the normal stays +z.
  EXPECT_EQ(mesh.normals[0], (Vec3d{0, 0, 1}));
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(mesh.normals[1][i], fold[i], 1e-15);  // neighbours at d = r: weight 0
  options.smoothingRadius = 2.0;
  computeVertexNormals(mesh, options);
  EXPECT_GT(mesh.normals[0].x, 0.0);  // now the other side pulls it over the fold
  EXPECT_GT(mesh.normals[0].z, mesh.normals[0].x);
}

TEST(Normals, CancelThroughProgressThrowsAndKeepsTheMesh) {
  Mesh mesh = makeGrid(50, 50);
  NormalOptions options;
  options.smoothingRadius = 2.0;
  int calls = 0;
  options.progress = Progress([&calls](double, std::string_view) { return ++calls < 2; });
  EXPECT_THROW(computeVertexNormals(mesh, options), CancelledError);
  EXPECT_TRUE(mesh.normals.empty());
}

TEST(Normals, RejectsBadInput) {
  Mesh mesh = makeGrid(1, 1);
  EXPECT_THROW(computeVertexNormals(mesh, NormalOptions{.smoothingRadius = -1.0}), InvalidInputError);
  test::expectFaceIndexOutOfRangeRejected([](Mesh& m) { computeVertexNormals(m); }, 4);
}

TEST(ScrollAxis, CylinderPatchGivesItsAxisAndWhichWayItsNormalsPoint) {
  // makeCylinderPatch: x = r sin θ, z = r (1 − cos θ), y along the axis, which is the line
  // x = 0, z = r; counter-clockwise seen from outside, so the winding normals point outward.
  Mesh mesh = test::makeCylinderPatch(24, 10, 40.0, 1.2, 30.0);
  computeVertexNormals(mesh);
  const AxisEstimate e = estimateScrollAxis(mesh);
  EXPECT_TRUE(e.reliable);
  EXPECT_LT(e.flatness, 1e-3);
  EXPECT_GT(std::abs(e.axis.direction.y), 0.999);
  // Within 1 % of the radius: the faces are chords, their normal lines miss the axis slightly.
  EXPECT_NEAR(e.axis.point.x, 0.0, 0.4);
  EXPECT_NEAR(e.axis.point.z, 40.0, 0.4);
  const double outward = outwardFraction(mesh, e.axis);
  for (Vec3d& n : mesh.normals) n = -n;
  EXPECT_NEAR(outward + outwardFraction(mesh, e.axis), 1.0, 1e-12);
  EXPECT_TRUE(outward == 1.0 || outward == 0.0);
}

TEST(ScrollAxis, FlatSheetIsNotReliable) {
  Mesh mesh = makeGrid(8, 8, 1.0);
  const AxisEstimate e = estimateScrollAxis(mesh);
  EXPECT_FALSE(e.reliable);
  EXPECT_THROW(estimateScrollAxis(Mesh{}), InvalidInputError);
}

}  // namespace
}  // namespace unfurl::segment
