#include "unfurl/flatten/slim.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <map>
#include <string>

#include "test_support.hpp"
#include "unfurl/core/error.hpp"
#include "unfurl/flatten/flatten.hpp"
#include "unfurl/flatten/metrics.hpp"
#include "unfurl/flatten/tutte.hpp"
#include "unfurl/segment/io.hpp"
#include "unfurl/segment/topology.hpp"

using namespace unfurl;
using namespace unfurl::flatten;
namespace fs = std::filesystem;

namespace {

/// A grid with smooth bumps along z (not developable: the solver has real work).
segment::Mesh bumpyGrid(int nx, int ny) {
  segment::Mesh mesh = test::makeGrid(nx, ny, 1.0);
  for (Vec3d& p : mesh.positions) {
    p.z = 3.0 * std::exp(-((p.x - 0.3 * nx) * (p.x - 0.3 * nx) + (p.y - 0.5 * ny) * (p.y - 0.5 * ny)) / 12.0) +
          1.5 * std::sin(0.4 * p.x) * std::cos(0.3 * p.y);
  }
  return mesh;
}

std::size_t flips(const segment::Mesh& mesh, const std::vector<Vec2d>& uv) {
  std::size_t count = 0;
  for (std::size_t f = 0; f < mesh.faceCount(); ++f) count += !(signedUvArea(mesh, uv, f) > 0.0);
  return count;
}

/// Runs SLIM from `start` and checks that every accepted iterate is flip-free and strictly lowers
/// the energy (recomputed independently of the solver).
SlimResult expectMonotoneFlipFree(const segment::Mesh& mesh, const std::vector<Vec2d>& start,
                                  SlimOptions options = {}) {
  double previous = symmetricDirichletEnergy(mesh, start);
  int calls = 0;
  options.onIteration = [&](int iteration, const std::vector<Vec2d>& uv) {
    ++calls;
    EXPECT_EQ(iteration, calls);
    EXPECT_EQ(flips(mesh, uv), 0u) << "iteration " << iteration;
    const double e = symmetricDirichletEnergy(mesh, uv);
    EXPECT_LT(e, previous) << "iteration " << iteration;
    previous = e;
  };
  const SlimResult r = flattenSlim(mesh, start, options);
  EXPECT_EQ(calls, r.iterations);
  EXPECT_EQ(r.energyHistory.size(), std::size_t(r.iterations));
  EXPECT_GT(r.minSignedArea, 0.0);
  return r;
}

/// `converged` and `stop` agree with the stopping rule and the history.
void expectStopAgrees(const SlimResult& r, const SlimOptions& options) {
  EXPECT_EQ(r.converged,
            r.stop == SlimStop::RelativeEnergy || r.stop == SlimStop::AbsoluteEnergy || r.stop == SlimStop::Stationary);
  const auto& h = r.energyHistory;
  const std::size_t w = std::size_t(options.relativeEnergyWindow);
  const auto ruleHolds = [&](std::size_t k) {  // after accepted iteration k (1-based)
    if (k < w) return false;
    const double before = k == w ? r.initialEnergy : h[k - w - 1];
    return before - h[k - 1] < double(w) * options.relativeEnergyTolerance * (before + 4.0);
  };
  if (r.stop == SlimStop::RelativeEnergy) {
    ASSERT_GE(h.size(), w);
    EXPECT_TRUE(ruleHolds(h.size()));
  }
  for (std::size_t k = 1; k < h.size(); ++k) EXPECT_FALSE(ruleHolds(k)) << "the rule held earlier, at iteration " << k;
  if (r.stop == SlimStop::MaxIterations) {
    EXPECT_EQ(r.iterations, options.maxIterations);
  }
  if (r.stop == SlimStop::AbsoluteEnergy) {
    EXPECT_LT(r.energy, options.absoluteEnergyTolerance);
  }
}

}  // namespace

TEST(Tutte, MapsADiskFlipFreeOntoACircleOfTheMeshArea) {
  const segment::Mesh mesh = bumpyGrid(20, 14);
  for (const TutteWeights w : {TutteWeights::Uniform, TutteWeights::CotanClamped}) {
    SCOPED_TRACE(tutteWeightsName(w));
    TutteOptions options;
    options.weights = w;
    const TutteResult r = tutteMap(mesh, options);
    EXPECT_EQ(flips(mesh, r.uv), 0u);
    EXPECT_EQ(r.boundaryVertices, 2u * (20 + 14));
    double area3 = 0.0;
    for (const auto& t : mesh.faces) {
      area3 +=
          0.5 * norm(cross(mesh.positions[t[1]] - mesh.positions[t[0]], mesh.positions[t[2]] - mesh.positions[t[0]]));
    }
    EXPECT_NEAR(kPi * r.radius * r.radius, area3, 1e-9 * area3);
    // Boundary vertices on the circle.
    const std::vector<std::uint8_t> interior = segment::interiorVertexFlags(mesh);
    for (std::size_t v = 0; v < mesh.vertexCount(); ++v) {
      if (!interior[v]) {
        EXPECT_NEAR(norm(r.uv[v]), r.radius, 1e-9 * r.radius);
      }
    }
  }
}

TEST(Tutte, RefusesAMeshWithAHole) {
  segment::Mesh mesh = test::makeGrid(6, 6, 1.0);
  // Drop the two faces of the centre quad: a second boundary loop.
  mesh.faces.erase(mesh.faces.begin() + 2 * (3 * 6 + 3), mesh.faces.begin() + 2 * (3 * 6 + 3) + 2);
  test::expectError([&] { tutteMap(mesh); }, Status::Topology, {"more than one boundary loop"});
}

TEST(Slim, EveryIterationIsFlipFreeAndLowersTheEnergyOnABumpyMesh) {
  const segment::Mesh mesh = bumpyGrid(24, 16);
  const TutteResult start = tutteMap(mesh);
  SlimOptions options;
  const SlimResult r = expectMonotoneFlipFree(mesh, start.uv, options);
  EXPECT_TRUE(r.converged) << slimStopName(r.stop);
  expectStopAgrees(r, options);
  EXPECT_LT(r.energy, r.initialEnergy);
  EXPECT_GT(r.iterations, 1);
}

TEST(Slim, EveryIterationIsFlipFreeAndLowersTheEnergyOnSharedMeshes) {
  UNFURL_REQUIRE_SHARED_DATA(data);
  for (const char* name : {"cgal_three_peaks.off", "cgal_lion-head.off", "igl_camel_b.obj"}) {
    SCOPED_TRACE(name);
    const auto path = data / "meshes" / "disk" / name;
    if (!fs::exists(path)) GTEST_SKIP() << path << " not found";
    const segment::Mesh mesh = segment::readMesh(path).mesh;
    SlimOptions options;
    const SlimResult r = expectMonotoneFlipFree(mesh, tutteMap(mesh).uv, options);
    expectStopAgrees(r, options);
    EXPECT_TRUE(r.converged) << slimStopName(r.stop);
  }
}

TEST(Slim, BadlyScaledStartsConverge) {
  const segment::Mesh mesh = bumpyGrid(20, 12);
  const TutteResult start = tutteMap(mesh);
  const SlimResult reference = flattenSlim(mesh, start.uv);
  const double referenceL2 = computeMetrics(mesh, reference.uv).l2;
  for (const double scale : {30.0, 1.0 / 30.0}) {
    SCOPED_TRACE(scale);
    std::vector<Vec2d> uv = start.uv;
    for (Vec2d& p : uv) p = p * scale;
    SlimOptions options;
    const SlimResult r = expectMonotoneFlipFree(mesh, uv, options);
    EXPECT_TRUE(r.converged) << slimStopName(r.stop);
    expectStopAgrees(r, options);
    EXPECT_NEAR(computeMetrics(mesh, r.uv).l2, referenceL2, 2e-3 * referenceL2);
  }
}

// The issue's case: ABF++ of a mesh with L2 ≈ 10 (tiny triangles, a huge energy) as the start.
TEST(Slim, AbfPlusPlusStartOfThreePeaksConverges) {
  UNFURL_REQUIRE_SHARED_DATA(data);
  const auto path = data / "meshes" / "disk" / "cgal_three_peaks.off";
  if (!fs::exists(path)) GTEST_SKIP() << path << " not found";
  const segment::Mesh mesh = segment::readMesh(path).mesh;
  FlattenOptions abf;
  abf.method = Method::AbfPlusPlus;
  const FlattenResult start = flatten::flatten(mesh, abf);
  ASSERT_GT(computeMetrics(mesh, start.map.uv).l2, 5.0);
  SlimOptions options;
  const SlimResult r = expectMonotoneFlipFree(mesh, start.map.uv, options);
  EXPECT_TRUE(r.converged) << slimStopName(r.stop) << " after " << r.iterations;
  expectStopAgrees(r, options);
  const DistortionMetrics m = computeMetrics(mesh, r.uv);
  EXPECT_LT(m.l2, 1.02 * 1.238);
  EXPECT_EQ(m.flips, 0u);
}

// factorizationReuse k refactors every k-th iteration; the steps between use the kept factorization
// with the current gradient. Every iterate stays flip-free and lowers the energy, and the result
// is SLIM's own (k = 1) to the stopping rule's accuracy.
TEST(Slim, ReusedFactorizationsReachSlimsEnergyWithFewerFactorizations) {
  const segment::Mesh mesh = bumpyGrid(24, 16);
  const TutteResult start = tutteMap(mesh);
  SlimOptions exact;
  exact.factorizationReuse = 1;
  exact.newtonSwitchTolerance = 0.0;  // SLIM's steps only
  const SlimResult reference = expectMonotoneFlipFree(mesh, start.uv, exact);
  ASSERT_TRUE(reference.converged);
  EXPECT_EQ(reference.factorizations, reference.iterations);
  for (const int k : {2, 4}) {
    SCOPED_TRACE(k);
    SlimOptions options;
    options.factorizationReuse = k;
    options.newtonSwitchTolerance = 0.0;
    const SlimResult r = expectMonotoneFlipFree(mesh, start.uv, options);
    EXPECT_TRUE(r.converged) << slimStopName(r.stop);
    expectStopAgrees(r, options);
    // Iterations 1, k + 1, 2k + 1, ... factor (the run may stop on a line-search test before).
    EXPECT_EQ(r.factorizations, (r.iterations + k - 1) / k);
    EXPECT_EQ(r.newtonIterations, 0);
    EXPECT_NEAR(r.energy, reference.energy, 1e-3 * reference.energy);
    EXPECT_NEAR(computeMetrics(mesh, r.uv).l2, computeMetrics(mesh, reference.uv).l2, 1e-4);
  }
  SlimOptions bad;
  bad.factorizationReuse = 0;
  EXPECT_THROW(flattenSlim(mesh, start.uv, bad), InvalidInputError);
}

// A strongly bumped strip: SLIM's steps crawl near the minimum (70 iterations to its stopping
// rule). The projected Newton steps that take over in the tail converge within 40 iterations, where
// SLIM alone has not, every iterate flip-free and lower, to SLIM's minimum or below it.
TEST(Slim, ProjectedNewtonTailConvergesWhereSlimAloneCrawls) {
  segment::Mesh mesh = bumpyGrid(40, 8);
  for (Vec3d& p : mesh.positions) p.z *= 2.5;
  const TutteResult start = tutteMap(mesh);
  SlimOptions slimOnly;
  slimOnly.newtonSwitchTolerance = 0.0;
  slimOnly.maxIterations = 40;
  const SlimResult crawl = flattenSlim(mesh, start.uv, slimOnly);
  EXPECT_FALSE(crawl.converged);
  EXPECT_EQ(crawl.stop, SlimStop::MaxIterations);
  EXPECT_EQ(crawl.newtonIterations, 0);
  slimOnly.maxIterations = 3000;
  const SlimResult slim = flattenSlim(mesh, start.uv, slimOnly);
  ASSERT_TRUE(slim.converged) << slimStopName(slim.stop);

  SlimOptions options;
  options.maxIterations = 40;
  const SlimResult r = expectMonotoneFlipFree(mesh, start.uv, options);
  EXPECT_TRUE(r.converged) << slimStopName(r.stop) << " after " << r.iterations;
  expectStopAgrees(r, options);
  EXPECT_GT(r.newtonIterations, 0);
  EXPECT_LT(r.newtonIterations, r.iterations);  // SLIM's steps first
  EXPECT_LE(r.factorizations, r.iterations + 1);
  EXPECT_LT(r.energy, crawl.energy);
  EXPECT_LE(r.energy, slim.energy * (1.0 + 1e-6));
}

// The pinned vertex (the translation gauge) has only a few faces, which alone resist moving the
// rest of the map against it: Newton steps on the free unknowns alone would drag the map away from
// the pin and distort its faces (measured before the fix, on this nearly developable grid with a
// stronger damping, which makes the drift larger: their energy 290 times the map's mean; the
// bumpy scroll sheet's worst face stretch rose from 1.015 to 1.113 at 10 M faces with the default
// damping, to 1.08 at 1 M faces with this one). With the whole system's step they stay as good as
// the rest.
TEST(Slim, ProjectedNewtonStepsLeaveThePinnedVertexsFacesUndistorted) {
  segment::Mesh mesh = bumpyGrid(200, 150);
  for (Vec3d& p : mesh.positions) p.z *= 0.15;  // nearly developable: every face can be nearly isometric
  const TutteResult start = tutteMap(mesh);
  SlimOptions slimOnly;
  slimOnly.newtonSwitchTolerance = 0.0;
  const SlimResult slim = flattenSlim(mesh, start.uv, slimOnly);
  SlimOptions options;
  options.newtonRegularization = 1e-5;
  const SlimResult r = flattenSlim(mesh, start.uv, options);
  ASSERT_GT(r.newtonIterations, 0);
  EXPECT_TRUE(r.converged) << slimStopName(r.stop);
  EXPECT_LT(r.energy, slim.energy);
  segment::Mesh pinFaces = mesh;  // the faces around the pin, mesh.faces[0][0]
  pinFaces.faces.clear();
  for (const auto& f : mesh.faces) {
    if (f[0] == mesh.faces[0][0] || f[1] == mesh.faces[0][0] || f[2] == mesh.faces[0][0]) pinFaces.faces.push_back(f);
  }
  ASSERT_FALSE(pinFaces.faces.empty());
  EXPECT_LT(symmetricDirichletEnergy(pinFaces, r.uv), 10.0 * r.energy);
  EXPECT_LE(computeMetrics(mesh, r.uv).linf, computeMetrics(mesh, slim.uv).linf);
}

// On a developable patch the minimum is an isometry (E = 0). SLIM's rule stops once E_SD = E + 4
// barely falls (E ≈ 3e-6 here); the Newton tail gets a thousand times closer to the isometry.
TEST(Slim, ProjectedNewtonTailTakesADevelopablePatchCloserToAnIsometry) {
  const segment::Mesh mesh = test::makeCylinderPatch(30, 10, 5.0, 5.5, 3.0);
  const TutteResult start = tutteMap(mesh);
  SlimOptions slimOnly;
  slimOnly.newtonSwitchTolerance = 0.0;
  const SlimResult slim = flattenSlim(mesh, start.uv, slimOnly);
  ASSERT_TRUE(slim.converged);
  SlimOptions options;
  const SlimResult r = expectMonotoneFlipFree(mesh, start.uv, options);
  EXPECT_TRUE(r.converged) << slimStopName(r.stop);
  expectStopAgrees(r, options);
  EXPECT_GT(r.newtonIterations, 0);
  EXPECT_LT(r.energy, 1e-3 * slim.energy);
  EXPECT_LT(r.energy, 1e-9);
  const DistortionMetrics m = computeMetrics(mesh, r.uv);
  EXPECT_NEAR(m.l2, 1.0, 1e-5);
  EXPECT_NEAR(m.linf, 1.0, 1e-5);
  EXPECT_EQ(m.flips, 0u);
  SlimOptions bad;
  bad.newtonRegularization = 0.0;
  EXPECT_THROW(flattenSlim(mesh, start.uv, bad), InvalidInputError);
}

TEST(Slim, ConvergedAgreesWithTheStoppingRule) {
  const segment::Mesh mesh = bumpyGrid(16, 10);
  const TutteResult start = tutteMap(mesh);
  SlimOptions capped;
  capped.maxIterations = 2;
  capped.relativeEnergyTolerance = 0.0;
  const SlimResult a = flattenSlim(mesh, start.uv, capped);
  EXPECT_FALSE(a.converged);
  EXPECT_EQ(a.stop, SlimStop::MaxIterations);
  EXPECT_EQ(a.iterations, 2);
  expectStopAgrees(a, capped);

  SlimOptions loose;
  loose.relativeEnergyTolerance = 0.02;
  const SlimResult b = flattenSlim(mesh, start.uv, loose);
  EXPECT_TRUE(b.converged);
  EXPECT_EQ(b.stop, SlimStop::RelativeEnergy);
  expectStopAgrees(b, loose);

  SlimOptions none;
  none.maxIterations = 0;
  const SlimResult c = flattenSlim(mesh, start.uv, none);
  EXPECT_FALSE(c.converged);
  EXPECT_EQ(c.iterations, 0);
  EXPECT_EQ(c.uv, start.uv);
}

TEST(Slim, AnIsometryStopsAtOnceAsConverged) {
  const segment::Mesh mesh = test::makeGrid(6, 4, 1.0);
  std::vector<Vec2d> uv;
  for (const Vec3d& p : mesh.positions) uv.push_back({p.x, p.y});
  const SlimResult r = flattenSlim(mesh, uv);
  EXPECT_TRUE(r.converged);
  EXPECT_EQ(r.stop, SlimStop::AbsoluteEnergy);
  EXPECT_EQ(r.iterations, 0);
}

TEST(Slim, RefusesAFlippedStartNamingTheFace) {
  const segment::Mesh mesh = test::makeGrid(3, 3, 1.0);
  std::vector<Vec2d> uv;
  for (const Vec3d& p : mesh.positions) uv.push_back({p.x, -p.y});
  test::expectError([&] { flattenSlim(mesh, uv); }, Status::InvalidInput, {"face 0", "flip"});
  test::expectError([&] { flattenSlim(mesh, std::vector<Vec2d>(3)); }, Status::InvalidInput, {"uv", "vertices"});
  SlimOptions bad;
  bad.flipStepFraction = 1.5;
  uv.clear();
  for (const Vec3d& p : mesh.positions) uv.push_back({p.x, p.y});
  test::expectError([&] { flattenSlim(mesh, uv, bad); }, Status::InvalidInput, {"flipStepFraction"});
}

// Issue 19's goal: L2 and L∞ within 2 % of libigl's SLIM (20 iterations, harmonic start), 0 flips,
// and a start that says what it was.
TEST(Flatten, IsometricIsWithinTwoPercentOfLibiglSlimOnTheIssueMeshes) {
  UNFURL_REQUIRE_SHARED_DATA(data);
  const std::map<std::string, std::pair<double, double>> libigl = {{"cgal_three_peaks.off", {1.238, 3.22}},
                                                                   {"cgal_mushroom.off", {1.186, 1.62}},
                                                                   {"cgal_lion-head.off", {1.333, 3.82}},
                                                                   {"cgal_nefertiti.off", {1.0063, 1.44}}};
  for (const auto& [name, quoted] : libigl) {
    SCOPED_TRACE(name);
    const auto path = data / "meshes" / "disk" / name;
    if (!fs::exists(path)) continue;
    const segment::Mesh mesh = segment::readMesh(path).mesh;
    FlattenOptions options;
    options.method = Method::Isometric;
    const FlattenResult r = flatten::flatten(mesh, options);
    const DistortionMetrics m = computeMetrics(mesh, r.map.uv);
    EXPECT_EQ(m.flips, 0u);
    EXPECT_LE(m.l2, 1.02 * quoted.first);
    EXPECT_LE(m.linf, 1.02 * quoted.second);
    EXPECT_TRUE(r.converged) << r.isometricStop;
    EXPECT_FALSE(r.isometricStart.empty());
    EXPECT_EQ(r.usedMethod, Method::Isometric);
  }
}
