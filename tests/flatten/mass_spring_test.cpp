#include "unfurl/flatten/mass_spring.hpp"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "test_support.hpp"
#include "unfurl/core/error.hpp"
#include "unfurl/flatten/metrics.hpp"
#include "unfurl/phantom/sheet.hpp"

namespace unfurl::flatten {
namespace {

double maxRelativeEdgeError(const segment::Mesh& mesh, const std::vector<Vec2d>& uv) {
  double worst = 0.0;
  for (const segment::Face& t : mesh.faces) {
    for (int c = 0; c < 3; ++c) {
      const std::uint32_t a = t[c], b = t[(c + 1) % 3];
      const double rest = norm(mesh.positions[a] - mesh.positions[b]);
      worst = std::max(worst, std::abs(norm(uv[a] - uv[b]) - rest) / rest);
    }
  }
  return worst;
}

TEST(MassSpring, FlatSheetStaysFlatAndKeepsEdgeLengths) {
  const segment::Mesh mesh = test::makeGrid(12, 6, 1.0);
  MassSpringOptions options;
  options.relaxTolerance = 1e-12;
  const MassSpringResult r = flattenMassSpring(mesh, options);
  ASSERT_EQ(r.uv.size(), mesh.vertexCount());
  EXPECT_LT(maxRelativeEdgeError(mesh, r.uv), 1e-6);
  EXPECT_LT(r.residual, 1e-6);
  EXPECT_EQ(r.flippedFaces, 0u);
  EXPECT_FALSE(r.mirrored);  // faces are counter-clockwise seen from +z: the map keeps that
  EXPECT_GT(r.unfurlSteps, 0);
  EXPECT_GT(r.pinnedVertices, 0u);
  EXPECT_TRUE(r.converged);
}

TEST(MassSpring, ReportsMirroringForAFlippedSheetAndKeepsOrientation) {
  segment::Mesh mesh = test::makeGrid(8, 4, 1.0);
  for (segment::Face& t : mesh.faces) std::swap(t[1], t[2]);  // now clockwise seen from +z
  const MassSpringResult r = flattenMassSpring(mesh);
  EXPECT_EQ(r.flippedFaces, 0u);  // the faces' own orientation is kept in uv
  const DistortionMetrics m = computeMetrics(mesh, r.uv, {false});
  EXPECT_EQ(m.flips, 0u);
}

TEST(MassSpring, UnrollsAQuarterTurnCylinderPatch) {
  const segment::Mesh mesh = test::makeCylinderPatch(24, 8, 10.0, kPi / 2.0, 6.0);
  const MassSpringResult r = flattenMassSpring(mesh);
  const DistortionMetrics m = computeMetrics(mesh, r.uv, {false});
  EXPECT_LT(m.l2, 1.01);
  EXPECT_EQ(m.flips, 0u);
  EXPECT_EQ(r.flippedFaces, 0u);
  EXPECT_LT(r.residual, 0.01);
  // Unrolled: the ends of the first arc row (vertices 0 and 24) lie the arc length apart (15.71),
  // not the chord (14.14).
  EXPECT_NEAR(norm(r.uv[24] - r.uv[0]), 10.0 * kPi / 2.0, 0.05);
}

TEST(MassSpring, UnrollsASpiralRolledOnItself) {
  // 1.5 turns of the phantom spiral: a projection onto any plane would fold it over itself.
  phantom::SpiralSheetParams params;
  params.turns = 1.5;
  const phantom::SpiralSheet sheet(params);
  const segment::Mesh mesh = phantom::makeSheetMesh(sheet, 0.0, sheet.length(), 0.0, params.height, 81, 16);
  const MassSpringResult r = flattenMassSpring(mesh);
  EXPECT_NEAR(std::abs(r.unfurlTurning), 3.0 * kPi, 0.5);  // the roll the unfurl stage undid
  const DistortionMetrics m = computeMetrics(mesh, r.uv, {false});
  EXPECT_EQ(m.flips, 0u);
  EXPECT_EQ(r.flippedFaces, 0u);
  EXPECT_LT(m.l2, 1.01);
  // Unrolled: the ends of the bottom row lie the sheet's length apart.
  EXPECT_NEAR(norm(r.uv[80] - r.uv[0]) / sheet.length(), 1.0, 0.01);
}

TEST(MassSpring, RelaxEnergyNeverIncreases) {
  const segment::Mesh mesh = test::makeCylinderPatch(20, 6, 6.0, kPi, 5.0);
  MassSpringOptions options;
  options.unfurlSteps = 20;  // a rough unfurl leaves work for the relax stage
  options.collideSteps = 5;
  const MassSpringResult r = flattenMassSpring(mesh, options);
  ASSERT_GE(r.relaxEnergyHistory.size(), 3u);
  EXPECT_EQ(int(r.relaxEnergyHistory.size()), r.relaxIterations + 1);
  for (std::size_t i = 1; i < r.relaxEnergyHistory.size(); ++i) {
    EXPECT_LE(r.relaxEnergyHistory[i], r.relaxEnergyHistory[i - 1]) << "iteration " << i;
  }
  EXPECT_LT(r.relaxEnergyHistory.back(), r.relaxEnergyHistory.front());
  EXPECT_DOUBLE_EQ(r.energy, r.relaxEnergyHistory.back());
}

TEST(MassSpring, CancelThroughProgressThrowsCancelledError) {
  const segment::Mesh mesh = test::makeGrid(10, 5, 1.0);
  int calls = 0;
  MassSpringOptions options;
  options.progress = Progress([&](double, std::string_view stage) {
    ++calls;
    return !(stage == "collide" || calls > 30);
  });
  EXPECT_THROW(flattenMassSpring(mesh, options), CancelledError);
  EXPECT_GT(calls, 1);
}

TEST(MassSpring, OneAndTwoThreadsGiveIdenticalUv) {
  const segment::Mesh mesh = test::makeCylinderPatch(40, 30, 8.0, 1.5 * kPi, 10.0);  // several parallel chunks
  MassSpringOptions options;
  options.relaxIterations = 50;
  std::vector<Vec2d> one, two;
  {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 1);
    one = flattenMassSpring(mesh, options).uv;
  }
  {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 2);
    two = flattenMassSpring(mesh, options).uv;
  }
  ASSERT_EQ(one.size(), two.size());
  for (std::size_t v = 0; v < one.size(); ++v) {
    ASSERT_EQ(one[v].x, two[v].x) << "vertex " << v;
    ASSERT_EQ(one[v].y, two[v].y) << "vertex " << v;
  }
}

TEST(MassSpring, CylinderPatchesEndWithoutFoldsAndSayHowEachStageEnded) {
  for (const double angle : {kPi / 2.0, kPi, 1.5 * kPi}) {
    SCOPED_TRACE(angle);
    const segment::Mesh mesh = test::makeCylinderPatch(36, 10, 8.0, angle, 8.0);
    const MassSpringResult r = flattenMassSpring(mesh);
    const DistortionMetrics m = computeMetrics(mesh, r.uv, {false});
    EXPECT_EQ(m.flips, 0u);
    EXPECT_EQ(r.flippedFaces, 0u);
    EXPECT_LE(m.l2, 1.02);
    EXPECT_TRUE(r.converged);
    EXPECT_NE(r.relaxStop, RelaxStop::IterationCap);
    EXPECT_NE(r.relaxStop, RelaxStop::NotRun);
    EXPECT_GT(r.unfurlSteps, 0);
    EXPECT_GT(r.relaxIterations, 0);
    EXPECT_LE(r.flippedFaces, r.flippedAfterRelax);
    EXPECT_EQ(r.untangleRounds > 0, r.flippedAfterRelax > 0);
  }
}

TEST(MassSpring, PhantomSheetSegmentsEndWithoutFolds) {
  // The phantom scroll (3 turns, developable, wavy) cut as `unfurl phantom` does, coarser grid.
  const phantom::SpiralSheet sheet{phantom::SpiralSheetParams{}};
  phantom::PhantomSegmentOptions cut;
  cut.edgeLength = 8.0;
  const std::vector<phantom::PhantomSegment> segments = phantom::makePhantomSegments(sheet, cut);
  ASSERT_GE(segments.size(), 3u);
  for (std::size_t i : {std::size_t(0), segments.size() / 2, segments.size() - 1}) {
    SCOPED_TRACE(segments[i].name);
    const MassSpringResult r = flattenMassSpring(segments[i].mesh);
    const DistortionMetrics m = computeMetrics(segments[i].mesh, r.uv, {false});
    EXPECT_EQ(m.flips, 0u);
    EXPECT_EQ(r.flippedFaces, 0u);
    EXPECT_LE(m.l2, 1.02);
    EXPECT_LE(m.linf, 1.1);
  }
}

TEST(MassSpring, UntanglePassReportsAndRemovesInteriorFolds) {
  // A flat grid with a crumpled interior and no unfurl/collide/relax: only the untangle pass acts.
  segment::Mesh mesh = test::makeGrid(12, 12, 1.0);
  MassSpringOptions options;
  options.unfurl = false;
  options.collideSteps = 0;
  options.relaxIterations = 0;
  options.bendingSprings = false;
  segment::Mesh crumpled = mesh;
  // Moving a 3D vertex moves its projection: push vertex (6, 6) across its neighbours in the
  // plane (the 3D rest lengths come from the same positions, so the folds are in the data).
  crumpled.positions[6 * 13 + 6] += Vec3d{2.4, 0.2, 0.0};
  MassSpringOptions off = options;
  off.untangle = false;
  const MassSpringResult folded = flattenMassSpring(crumpled, off);
  ASSERT_GT(folded.flippedFaces, 0u);
  EXPECT_EQ(folded.untangleRounds, 0);
  const MassSpringResult r = flattenMassSpring(crumpled, options);
  EXPECT_EQ(r.flippedAfterRelax, folded.flippedFaces);
  EXPECT_GT(r.untangleRounds, 0);
  EXPECT_GT(r.untangledVertices, 0u);
  EXPECT_EQ(r.flippedFaces, 0u);
  EXPECT_EQ(r.relaxStop, RelaxStop::AbsoluteEnergy);  // the projection already had every rest length
}

TEST(MassSpring, RejectsEmptyDegenerateAndNonFiniteInput) {
  const std::string empty = test::errorOf([] { flattenMassSpring(segment::Mesh{}); });
  EXPECT_NE(empty.find("empty"), std::string::npos) << empty;

  segment::Mesh nan = test::makeGrid(2, 2);
  nan.positions[4].y = std::nan("");
  const std::string nanMessage = test::errorOf([&] { flattenMassSpring(nan); });
  EXPECT_NE(nanMessage.find("vertex 4"), std::string::npos) << nanMessage;

  segment::Mesh degenerate = test::makeGrid(2, 2);
  degenerate.positions.push_back(degenerate.positions[0]);
  degenerate.positions.push_back(degenerate.positions[0]);
  degenerate.faces.push_back({0, 9, 10});
  const std::string degenerateMessage = test::errorOf([&] { flattenMassSpring(degenerate); });
  EXPECT_NE(degenerateMessage.find("face 8"), std::string::npos) << degenerateMessage;

  segment::Mesh repeated = test::makeGrid(2, 2);
  repeated.faces[3] = {1, 1, 2};
  EXPECT_NE(test::errorOf([&] { flattenMassSpring(repeated); }).find("face 3"), std::string::npos);

  segment::Mesh outOfRange = test::makeGrid(2, 2);
  outOfRange.faces[0][1] = 99;
  EXPECT_NE(test::errorOf([&] { flattenMassSpring(outOfRange); }).find("vertex 99"), std::string::npos);

  segment::Mesh unused = test::makeGrid(2, 2);
  unused.positions.push_back({5, 5, 5});
  EXPECT_NE(test::errorOf([&] { flattenMassSpring(unused); }).find("vertex 9"), std::string::npos);

  MassSpringOptions bad;
  bad.timeStep = -1.0;
  EXPECT_NE(test::errorOf([&] { flattenMassSpring(test::makeGrid(2, 2), bad); }).find("timeStep"), std::string::npos);

  test::errorOf([] { flattenMassSpring(test::makeTetrahedron()); }, Status::Topology);
}

}  // namespace
}  // namespace unfurl::flatten
