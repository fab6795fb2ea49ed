#include "unfurl/flatten/isometric.hpp"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "test_support.hpp"
#include "unfurl/core/error.hpp"
#include "unfurl/flatten/lscm.hpp"
#include "unfurl/flatten/metrics.hpp"
#include "unfurl/flatten/uv_map.hpp"

namespace unfurl::flatten {
namespace {

constexpr int kNu = 16, kNv = 8;
constexpr double kRadius = 5.0, kAngle = 2.0, kHeight = 6.0;

/// A smooth, flip-free but strongly non-isometric map of the cylinder patch (makeCylinderPatch
/// vertex (i, j) has index j·(nu+1) + i): its Jacobian is upper triangular with a positive diagonal.
std::vector<Vec2d> distortedCylinderUv(int nu, int nv) {
  const double w = kRadius * kAngle, h = kHeight;
  std::vector<Vec2d> uv;
  for (int j = 0; j <= nv; ++j) {
    for (int i = 0; i <= nu; ++i) {
      const double s = double(i) / nu, t = double(j) / nv;
      uv.push_back({w * (s + 0.6 * s * s) + 0.3 * h * t, h * (t + 0.4 * t * t) + 0.2 * w * s * t});
    }
  }
  return uv;
}

double minSignedArea(const segment::Mesh& mesh, const std::vector<Vec2d>& uv) {
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t f = 0; f < mesh.faceCount(); ++f) best = std::min(best, signedUvArea(mesh, uv, f));
  return best;
}

/// A non-developable bumpy sheet (a grid with a Gaussian-ish bump), flattened by LSCM.
segment::Mesh bumpySheet(int n) {
  segment::Mesh mesh = test::makeGrid(n, n, 1.0);
  for (auto& p : mesh.positions) {
    const double x = p.x / n - 0.5, y = p.y / n - 0.5;
    p.z = 0.35 * n * std::exp(-12.0 * (x * x + y * y));
  }
  return mesh;
}

struct Variant {
  const char* name;
  IsometricEnergy energy;
  double exponent;
};

class IsometricVariant : public ::testing::TestWithParam<Variant> {};

TEST_P(IsometricVariant, DevelopableCylinderReachesIsometry) {
  const segment::Mesh mesh = test::makeCylinderPatch(kNu, kNv, kRadius, kAngle, kHeight);
  const std::vector<Vec2d> start = distortedCylinderUv(kNu, kNv);
  const DistortionMetrics before = computeMetrics(mesh, start, {false});
  ASSERT_GT(before.l2 - 1.0, 1e-2);
  IsometricOptions options;
  options.energy = GetParam().energy;
  options.exponent = GetParam().exponent;
  options.maxIterations = 2000;
  options.relativeEnergyTolerance = 0.0;
  const IsometricResult r = flattenIsometric(mesh, start, options);
  const DistortionMetrics after = computeMetrics(mesh, r.uv, {false});
  EXPECT_LT(after.l2 - 1.0, 1e-6);
  EXPECT_LT(after.linf - 1.0, 1e-3);
  EXPECT_EQ(after.flips, 0u);
  EXPECT_GT(r.iterations, 0);
  EXPECT_LT(r.energy, r.initialEnergy);
  EXPECT_GT(r.minSignedArea, 0.0);
  // An isometry keeps the area: no normalization needed.
  EXPECT_NEAR(after.scale, 1.0, 1e-4);
  double previous = r.initialEnergy;
  for (const double e : r.energyHistory) {
    EXPECT_LE(e, previous);
    previous = e;
  }
}

TEST_P(IsometricVariant, ExactIsometryIsAFixedPoint) {
  // The exact unrolling of the cylinder patch (its columns are chords of length
  // 2 r sin(Δθ / 2)): energy ≈ 0 already, so the map must not move.
  const segment::Mesh mesh = test::makeCylinderPatch(kNu, kNv, kRadius, kAngle, kHeight);
  const double chord = 2.0 * kRadius * std::sin(0.5 * kAngle / kNu);
  std::vector<Vec2d> exact;
  for (int j = 0; j <= kNv; ++j) {
    for (int i = 0; i <= kNu; ++i) exact.push_back({chord * i, kHeight * j / kNv});
  }
  IsometricOptions options;
  options.energy = GetParam().energy;
  options.exponent = GetParam().exponent;
  const IsometricResult r = flattenIsometric(mesh, exact, options);
  EXPECT_LT(r.initialEnergy, 1e-20);
  EXPECT_TRUE(r.converged);
  for (std::size_t v = 0; v < exact.size(); ++v) {
    EXPECT_NEAR(r.uv[v].x, exact[v].x, 1e-9);
    EXPECT_NEAR(r.uv[v].y, exact[v].y, 1e-9);
  }
}

TEST_P(IsometricVariant, PointConstraintsPlaceTheIsometryWhereTheyPoint) {
  // Targets: the exact unrolling, rotated by 0.3 rad and shifted, at points inside four faces.
  // Energy 0 is reachable (an isometry meeting every target), so the map must get there.
  const segment::Mesh mesh = test::makeCylinderPatch(kNu, kNv, kRadius, kAngle, kHeight);
  const double chord = 2.0 * kRadius * std::sin(0.5 * kAngle / kNu);
  const double c = std::cos(0.3), s = std::sin(0.3);
  std::vector<Vec2d> target;
  for (int j = 0; j <= kNv; ++j) {
    for (int i = 0; i <= kNu; ++i) {
      const Vec2d p{chord * i, kHeight * j / kNv};
      target.push_back(Vec2d{c * p.x - s * p.y, s * p.x + c * p.y} + Vec2d{40.0, -7.0});
    }
  }
  IsometricOptions options;
  options.energy = GetParam().energy;
  options.exponent = GetParam().exponent;
  options.maxIterations = 3000;
  options.relativeEnergyTolerance = 0.0;
  for (const std::uint32_t f : {0u, 31u, 140u, 255u}) {
    const std::array<double, 3> bary{0.2, 0.5, 0.3};
    Vec2d uv{0.0, 0.0};
    for (int k = 0; k < 3; ++k) uv += bary[std::size_t(k)] * target[mesh.faces[f][std::size_t(k)]];
    options.constraints.push_back({f, bary, uv, 10.0});
  }
  // Start from the distorted map moved near the targets (flip-free, far from them).
  std::vector<Vec2d> start = distortedCylinderUv(kNu, kNv);
  for (Vec2d& p : start) p += Vec2d{35.0, -5.0};
  const IsometricResult r = flattenIsometric(mesh, start, options);
  EXPECT_GT(r.minSignedArea, 0.0);
  EXPECT_LT(computeMetrics(mesh, r.uv, {false}).l2 - 1.0, 1e-5);
  if (GetParam().exponent == 1.0) {
    for (std::size_t v = 0; v < target.size(); ++v) {
      ASSERT_NEAR(r.uv[v].x, target[v].x, 1e-3) << v;
      ASSERT_NEAR(r.uv[v].y, target[v].y, 1e-3) << v;
    }
    EXPECT_LT(r.constraintRms, 1e-4);
  } else {
    // e³ is so flat near an isometry (a 1e-2 voxel bend costs ~1e-12) that far vertices settle
    // slowly: only the constraints and the stretch are checked.
    EXPECT_LT(r.constraintRms, 1e-3);
  }
  // The reported constraint energy, computed again from the result.
  double sum = 0.0, weights = 0.0;
  for (const PointConstraint& pc : options.constraints) {
    Vec2d at{0.0, 0.0};
    for (int k = 0; k < 3; ++k) at += pc.bary[std::size_t(k)] * r.uv[mesh.faces[pc.face][std::size_t(k)]];
    sum += pc.weight * dot(at - pc.uv, at - pc.uv);
    weights += pc.weight;
  }
  EXPECT_NEAR(r.constraintRms, std::sqrt(sum / weights), 1e-12);
  double previous = r.initialEnergy;
  for (const double e : r.energyHistory) {
    EXPECT_LE(e, previous);
    previous = e;
  }
}

INSTANTIATE_TEST_SUITE_P(Energies, IsometricVariant,
                         ::testing::Values(Variant{"SymmetricDirichlet", IsometricEnergy::SymmetricDirichlet, 1.0},
                                           Variant{"SymmetricDirichletCubed", IsometricEnergy::SymmetricDirichlet, 3.0},
                                           Variant{"Arap", IsometricEnergy::Arap, 1.0}),
                         [](const ::testing::TestParamInfo<Variant>& info) { return std::string(info.param.name); });

TEST(Isometric, EnergyNeverIncreasesAndNoIterateFlips) {
  const segment::Mesh mesh = bumpySheet(20);
  const LscmResult lscmMap = lscm(mesh);
  const UvMap start = normalizeUvMap(mesh, lscmMap.uv);
  ASSERT_GT(minSignedArea(mesh, start.uv), 0.0);
  IsometricOptions options;
  options.maxIterations = 30;
  int calls = 0;
  double smallest = std::numeric_limits<double>::infinity();
  options.onIteration = [&](int iteration, const std::vector<Vec2d>& uv) {
    ++calls;
    EXPECT_EQ(iteration, calls);
    smallest = std::min(smallest, minSignedArea(mesh, uv));
  };
  const IsometricResult r = flattenIsometric(mesh, start.uv, options);
  ASSERT_GT(r.iterations, 2);
  EXPECT_EQ(calls, r.iterations);
  EXPECT_EQ(r.energyHistory.size(), std::size_t(r.iterations));
  EXPECT_GT(smallest, 0.0);
  EXPECT_GT(r.minSignedArea, 0.0);
  double previous = r.initialEnergy;
  for (const double e : r.energyHistory) {
    EXPECT_LE(e, previous);
    previous = e;
  }
  EXPECT_DOUBLE_EQ(r.energy, r.energyHistory.back());
  EXPECT_LT(r.energy, r.initialEnergy);
  // Less stretch than the conformal start.
  const DistortionMetrics a = computeMetrics(mesh, start.uv, {false}), b = computeMetrics(mesh, r.uv, {false});
  EXPECT_LT(b.l2, a.l2);
  EXPECT_EQ(b.flips, 0u);
}

TEST(Isometric, MomentumKeepsTheEnergyMonotoneAndTheMapFlipFree) {
  const segment::Mesh mesh = bumpySheet(20);
  const UvMap start = normalizeUvMap(mesh, lscm(mesh).uv);
  IsometricOptions options;
  options.maxIterations = 30;
  options.momentum = 0.9;
  bool allPositive = true;
  options.onIteration = [&](int, const std::vector<Vec2d>& uv) {
    allPositive = allPositive && minSignedArea(mesh, uv) > 0.0;
  };
  const IsometricResult r = flattenIsometric(mesh, start.uv, options);
  EXPECT_TRUE(allPositive);
  ASSERT_GT(r.iterations, 2);
  double previous = r.initialEnergy;
  for (const double e : r.energyHistory) {
    EXPECT_LT(e, previous);
    previous = e;
  }
  EXPECT_LT(r.energy, r.initialEnergy);
  EXPECT_LT(computeMetrics(mesh, r.uv, {false}).l2, computeMetrics(mesh, start.uv, {false}).l2);
}

TEST(Isometric, StepIsCutByTheFlipBoundNearAFold) {
  // Start from a map where a column of faces is almost collapsed: the first global step would
  // invert faces, so the line search must limit it, and every iterate stays flip-free.
  const segment::Mesh mesh = test::makeGrid(10, 4, 1.0);
  std::vector<Vec2d> uv;
  for (int j = 0; j <= 4; ++j) {
    for (int i = 0; i <= 10; ++i) {
      const double x = i <= 5 ? i * 0.02 : 0.1 + (i - 5) * 2.0;
      uv.push_back({x, double(j) + (i % 2) * 0.9 * (i <= 5 ? 0.02 : 0.0)});
    }
  }
  ASSERT_GT(minSignedArea(mesh, uv), 0.0);
  IsometricOptions options;
  options.maxIterations = 50;
  bool allPositive = true;
  options.onIteration = [&](int, const std::vector<Vec2d>& it) {
    allPositive = allPositive && minSignedArea(mesh, it) > 0.0;
  };
  const IsometricResult r = flattenIsometric(mesh, uv, options);
  EXPECT_TRUE(allPositive);
  EXPECT_GT(r.flipLimitedSteps, 0u);
  EXPECT_GT(r.iterations, 0);
  EXPECT_LT(r.energy, r.initialEnergy);
  EXPECT_GT(r.minSignedArea, 0.0);
}

TEST(Isometric, RejectsFlippedInitialMapNamingTheFace) {
  const segment::Mesh mesh = test::makeCylinderPatch(kNu, kNv, kRadius, kAngle, kHeight);
  std::vector<Vec2d> uv = distortedCylinderUv(kNu, kNv);
  // Mirror the whole map: every face is clockwise, face 0 first.
  for (Vec2d& p : uv) p.x = -p.x;
  test::expectError([&] { flattenIsometric(mesh, uv); }, Status::InvalidInput, {"face 0", "flip"});
  // One vertex reflected across the opposite edge of face 7: the first face with a negative
  // signed area is named.
  uv = distortedCylinderUv(kNu, kNv);
  const segment::Face& f = mesh.faces[7];
  const Vec2d a = uv[f[0]], e = uv[f[1]] - uv[f[0]], p = uv[f[2]] - uv[f[0]];
  uv[f[2]] = a + e * (2.0 * dot(p, e) / dot(e, e)) - p;
  std::size_t first = mesh.faceCount();
  for (std::size_t g = 0; g < mesh.faceCount() && first == mesh.faceCount(); ++g) {
    if (signedUvArea(mesh, uv, g) <= 0.0) first = g;
  }
  ASSERT_LE(first, 7u);
  test::expectError([&] { flattenIsometric(mesh, uv); }, Status::InvalidInput,
                    {"face " + std::to_string(first) + " has signed uv area", "flip-free"});
}

TEST(Isometric, RejectsBadInput) {
  const segment::Mesh mesh = test::makeCylinderPatch(4, 3, kRadius, kAngle, kHeight);
  const std::vector<Vec2d> uv = distortedCylinderUv(4, 3);
  std::vector<Vec2d> shorter(uv.begin(), uv.end() - 1);
  test::expectError([&] { flattenIsometric(mesh, shorter); }, Status::InvalidInput, {"uv", "vertices"});
  std::vector<Vec2d> nonFinite = uv;
  nonFinite[3].y = std::numeric_limits<double>::quiet_NaN();
  test::expectError([&] { flattenIsometric(mesh, nonFinite); }, Status::InvalidInput, {"vertex 3", "non-finite"});
  segment::Mesh badPosition = mesh;
  badPosition.positions[5].z = std::numeric_limits<double>::infinity();
  test::expectError([&] { flattenIsometric(badPosition, uv); }, Status::InvalidInput, {"vertex 5", "non-finite"});
  segment::Mesh degenerate = mesh;
  const segment::Face f = degenerate.faces[4];
  degenerate.positions[f[2]] = (degenerate.positions[f[0]] + degenerate.positions[f[1]]) * 0.5;
  const std::string message = test::errorOf([&] { flattenIsometric(degenerate, uv); });
  EXPECT_NE(message.find("degenerate"), std::string::npos) << message;
  segment::Mesh empty;
  test::expectError([&] { flattenIsometric(empty, {}); }, Status::InvalidInput, {"no faces"});
}

TEST(Isometric, HeavierConstraintsTradeDistortionForCloserTargets) {
  // A non-developable cap cannot meet targets from a stretched layout and stay isometric: the
  // weight sets the trade-off, monotonically.
  const segment::Mesh mesh = test::makeSphericalCap(10, 12.0, 6.0);
  const LscmResult start = lscm(mesh);
  IsometricOptions options;
  options.maxIterations = 300;
  for (std::uint32_t f = 0; f < mesh.faceCount(); f += 7) {
    Vec2d uv{0.0, 0.0};
    for (const std::uint32_t v : mesh.faces[f]) uv += start.uv[v] * (1.1 / 3.0);  // 10 % larger
    options.constraints.push_back({f, {1.0 / 3, 1.0 / 3, 1.0 / 3}, uv, 0.0});
  }
  double previousRms = std::numeric_limits<double>::infinity(), previousL2 = 0.0;
  for (const double w : {0.01, 1.0, 100.0}) {
    for (auto& pc : options.constraints) pc.weight = w;
    const IsometricResult r = flattenIsometric(mesh, start.uv, options);
    const double l2 = computeMetrics(mesh, r.uv, {false}).l2;
    EXPECT_LT(r.constraintRms, previousRms) << w;
    EXPECT_GT(l2, previousL2) << w;
    EXPECT_GT(r.minSignedArea, 0.0);
    previousRms = r.constraintRms;
    previousL2 = l2;
  }
  options.constraints[2].face = std::uint32_t(mesh.faceCount());
  test::expectError([&] { flattenIsometric(mesh, start.uv, options); }, Status::InvalidInput, {"constraint 2", "face"});
  options.constraints[2].face = 0;
  options.constraints[2].weight = -1.0;
  test::expectError([&] { flattenIsometric(mesh, start.uv, options); }, Status::InvalidInput,
                    {"constraint 2", "weight"});
}

TEST(Isometric, RejectsBadOptionsAndDisconnectedMeshes) {
  const segment::Mesh mesh = test::makeCylinderPatch(4, 3, kRadius, kAngle, kHeight);
  const std::vector<Vec2d> uv = distortedCylinderUv(4, 3);
  IsometricOptions options;
  options.flipStepFraction = 1.0;
  test::expectError([&] { flattenIsometric(mesh, uv, options); }, Status::InvalidInput, {"flipStepFraction"});
  options = {};
  options.exponent = 0.5;
  test::expectError([&] { flattenIsometric(mesh, uv, options); }, Status::InvalidInput, {"exponent"});
  // Two copies side by side: two components.
  segment::Mesh two = mesh;
  std::vector<Vec2d> twoUv = uv;
  const auto offset = std::uint32_t(mesh.vertexCount());
  for (std::size_t v = 0; v < mesh.vertexCount(); ++v) {
    two.positions.push_back(mesh.positions[v] + Vec3d{100.0, 0.0, 0.0});
    twoUv.push_back(uv[v] + Vec2d{100.0, 0.0});
  }
  for (const segment::Face& f : mesh.faces) two.faces.push_back({f[0] + offset, f[1] + offset, f[2] + offset});
  test::expectError([&] { flattenIsometric(two, twoUv); }, Status::Topology, {"2 connected components"});
}

TEST(Isometric, ResultIsIndependentOfThreadCount) {
  // > 2 reduction chunks of faces so the parallel reductions really split.
  const segment::Mesh mesh = bumpySheet(70);
  const UvMap start = normalizeUvMap(mesh, lscm(mesh).uv);
  IsometricOptions options;
  options.maxIterations = 5;
  IsometricResult one, two;
  {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 1);
    one = flattenIsometric(mesh, start.uv, options);
  }
  {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 2);
    two = flattenIsometric(mesh, start.uv, options);
  }
  ASSERT_EQ(one.uv.size(), two.uv.size());
  for (std::size_t v = 0; v < one.uv.size(); ++v) {
    ASSERT_EQ(one.uv[v].x, two.uv[v].x) << v;
    ASSERT_EQ(one.uv[v].y, two.uv[v].y) << v;
  }
  EXPECT_EQ(one.energyHistory, two.energyHistory);
  EXPECT_EQ(one.iterations, two.iterations);
}

TEST(Isometric, CancelThroughProgressThrows) {
  const segment::Mesh mesh = test::makeCylinderPatch(kNu, kNv, kRadius, kAngle, kHeight);
  int reports = 0;
  IsometricOptions options;
  options.progress = Progress([&](double, std::string_view) { return ++reports < 3; });
  test::expectError([&] { flattenIsometric(mesh, distortedCylinderUv(kNu, kNv), options); }, Status::Cancelled, {});
  EXPECT_EQ(reports, 3);
}

TEST(Isometric, ZeroIterationsReturnsTheInputAndItsEnergy) {
  const segment::Mesh mesh = test::makeCylinderPatch(kNu, kNv, kRadius, kAngle, kHeight);
  const std::vector<Vec2d> start = distortedCylinderUv(kNu, kNv);
  IsometricOptions options;
  options.maxIterations = 0;
  const IsometricResult r = flattenIsometric(mesh, start, options);
  EXPECT_EQ(r.uv, start);
  EXPECT_EQ(r.iterations, 0);
  EXPECT_GT(r.initialEnergy, 0.0);
  EXPECT_EQ(r.energy, r.initialEnergy);
  EXPECT_FALSE(r.converged);
}

}  // namespace
}  // namespace unfurl::flatten
