#include "unfurl/flatten/lscm.hpp"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "lscm_test_meshes.hpp"
#include "test_support.hpp"
#include "unfurl/core/error.hpp"
#include "unfurl/flatten/metrics.hpp"
#include "unfurl/segment/io.hpp"

namespace {

using namespace unfurl::test::lscm;  // the shared test meshes

using unfurl::Vec2d;
using unfurl::Vec3d;
using unfurl::flatten::conformalEnergy;
using unfurl::flatten::LscmOptions;
using unfurl::flatten::LscmPins;
using unfurl::flatten::LscmResult;
using unfurl::segment::Mesh;

/// A cone patch with half opening angle `alpha`: (φ, r) grid; each quad spans two generators and
/// is planar, so the mesh is exactly developable.
Mesh conePatch(int nu, int nv, double alpha, double angle, double r0, double r1) {
  Mesh mesh = unfurl::test::makeGrid(nu, nv, 1.0);
  for (Vec3d& p : mesh.positions) {
    const double phi = angle * p.x / nu, r = r0 + (r1 - r0) * p.y / nv;
    p = {r * std::sin(alpha) * std::cos(phi), r * std::sin(alpha) * std::sin(phi), r * std::cos(alpha)};
  }
  return mesh;
}

/// A doubly curved patch (not developable): z = c (x² − y²) over a jittered grid, plus a bump.
Mesh saddlePatch(int nx, int ny, double h) {
  Mesh mesh = jitteredGrid(nx, ny, h, 0.2);
  const double cx = 0.5 * nx * h, cy = 0.5 * ny * h, s = 1.0 / (nx * h);
  for (Vec3d& p : mesh.positions) {
    const double x = p.x - cx, y = p.y - cy;
    p.z = 0.8 * s * (x * x - y * y) + 0.3 * h * std::exp(-(x * x + y * y) * s * s * 20.0);
  }
  return mesh;
}

double signedArea(const Mesh& mesh, const std::vector<Vec2d>& uv, std::size_t f) {
  const auto& face = mesh.faces[f];
  return 0.5 * unfurl::cross(uv[face[1]] - uv[face[0]], uv[face[2]] - uv[face[0]]);
}

std::size_t flips(const Mesh& mesh, const std::vector<Vec2d>& uv) {
  std::size_t count = 0;
  for (std::size_t f = 0; f < mesh.faceCount(); ++f) count += signedArea(mesh, uv, f) <= 0.0 ? 1 : 0;
  return count;
}

/// Largest relative deviation of `ratios` from their mean (stored in *meanOut when given).
double relativeSpread(const std::vector<double>& ratios, double* meanOut = nullptr) {
  double mean = 0.0;
  for (const double r : ratios) mean += r;
  mean /= double(ratios.size());
  double spread = 0.0;
  for (const double r : ratios) spread = std::max(spread, std::abs(r - mean) / mean);
  if (meanOut) *meanOut = mean;
  return spread;
}

/// Largest relative deviation of |uv_a − uv_b| / |p_a − p_b| from its mean over all vertex pairs.
double pairDistanceRatioSpread(const Mesh& mesh, const std::vector<Vec2d>& uv, double* meanRatio = nullptr) {
  std::vector<double> ratios;
  for (std::size_t a = 0; a < mesh.vertexCount(); ++a) {
    for (std::size_t b = a + 1; b < mesh.vertexCount(); ++b) {
      ratios.push_back(unfurl::norm(uv[a] - uv[b]) / unfurl::norm(mesh.positions[a] - mesh.positions[b]));
    }
  }
  return relativeSpread(ratios, meanRatio);
}

/// Largest relative deviation of the UV/3D edge-length ratio from its mean over all edges.
double edgeRatioSpread(const Mesh& mesh, const std::vector<Vec2d>& uv) {
  std::vector<double> ratios;
  for (const auto& f : mesh.faces) {
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t a = f[k], b = f[(k + 1) % 3];
      ratios.push_back(unfurl::norm(uv[a] - uv[b]) / unfurl::norm(mesh.positions[a] - mesh.positions[b]));
    }
  }
  return relativeSpread(ratios);
}

/// The 3 corner angles of every face, in corner order.
std::vector<double> cornerAngles(const Mesh& mesh) {
  std::vector<double> angles;
  for (const auto& f : mesh.faces) {
    for (int k = 0; k < 3; ++k) {
      const Vec3d a = mesh.positions[f[(k + 1) % 3]] - mesh.positions[f[k]];
      const Vec3d b = mesh.positions[f[(k + 2) % 3]] - mesh.positions[f[k]];
      angles.push_back(std::atan2(unfurl::norm(unfurl::cross(a, b)), unfurl::dot(a, b)));
    }
  }
  return angles;
}

double maxUvDifference(const std::vector<Vec2d>& a, const std::vector<Vec2d>& b) {
  double d = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) d = std::max(d, unfurl::norm(a[i] - b[i]));
  return d;
}

TEST(Lscm, PlanarGridMapsToItselfUpToASimilarity) {
  const Mesh mesh = unfurl::test::makeGrid(9, 6, 1.5);
  const LscmResult r = unfurl::flatten::lscm(mesh);
  ASSERT_EQ(r.uv.size(), mesh.vertexCount());
  double mean = 0.0;
  EXPECT_LT(pairDistanceRatioSpread(mesh, r.uv, &mean), 1e-9);
  // Pinned at their 3D distance: the similarity is an isometry.
  EXPECT_NEAR(mean, 1.0, 1e-9);
  EXPECT_EQ(flips(mesh, r.uv), 0u);
  const double area = unfurl::segment::totalArea(mesh);
  EXPECT_LT(conformalEnergy(mesh, r.uv), 1e-20 * area);
  EXPECT_LT(r.energy, 1e-9 * area);  // the solver's form cancels large terms
}

TEST(Lscm, IrregularPlanarMeshMapsToItselfUpToASimilarity) {
  const Mesh mesh = jitteredGrid(10, 7, 1.0, 0.3);
  const LscmResult r = unfurl::flatten::lscm(mesh);
  EXPECT_LT(pairDistanceRatioSpread(mesh, r.uv), 1e-9);
  EXPECT_EQ(flips(mesh, r.uv), 0u);
}

TEST(Lscm, DefaultPinsAreTheFarthestBoundaryPairAtTheirDistance) {
  const Mesh mesh = unfurl::test::makeGrid(8, 3, 1.0);  // farthest pair: opposite corners
  const LscmResult r = unfurl::flatten::lscm(mesh);
  const std::uint32_t lo = std::min(r.pins[0], r.pins[1]), hi = std::max(r.pins[0], r.pins[1]);
  EXPECT_TRUE((lo == 0 && hi == 35) || (lo == 8 && hi == 27)) << lo << " " << hi;
  const double d = unfurl::norm(mesh.positions[r.pins[0]] - mesh.positions[r.pins[1]]);
  EXPECT_EQ(r.uv[r.pins[0]], (Vec2d{0.0, 0.0}));
  EXPECT_EQ(r.uv[r.pins[1]], (Vec2d{d, 0.0}));
}

TEST(Lscm, DevelopableCylinderPatchIsFlattenedIsometricallyWithoutFlips) {
  const Mesh mesh = cylinderPatch(16, 8, 10.0, 2.0, 12.0);
  const LscmResult r = unfurl::flatten::lscm(mesh);
  EXPECT_LT(edgeRatioSpread(mesh, r.uv), 1e-6);
  EXPECT_EQ(flips(mesh, r.uv), 0u);
}

TEST(Lscm, DevelopableConePatchIsFlattenedIsometricallyWithoutFlips) {
  const Mesh mesh = conePatch(14, 9, 0.5, 2.5, 3.0, 11.0);
  const LscmResult r = unfurl::flatten::lscm(mesh);
  EXPECT_LT(edgeRatioSpread(mesh, r.uv), 1e-6);
  EXPECT_EQ(flips(mesh, r.uv), 0u);
}

TEST(Lscm, SolverEnergyMatchesThePerTriangleConformalEnergy) {
  const Mesh mesh = saddlePatch(14, 11, 1.0);
  const LscmResult r = unfurl::flatten::lscm(mesh);
  const double perTriangle = conformalEnergy(mesh, r.uv);
  ASSERT_GT(perTriangle, 1e-6 * unfurl::segment::totalArea(mesh));  // a curved patch: not zero
  EXPECT_NEAR(r.energy, perTriangle, 1e-9 * perTriangle);
  EXPECT_EQ(flips(mesh, r.uv), 0u);
}

TEST(Lscm, SolutionMinimizesTheConformalEnergy) {
  const Mesh mesh = saddlePatch(8, 7, 1.0);
  const LscmResult r = unfurl::flatten::lscm(mesh);
  const double e0 = conformalEnergy(mesh, r.uv);
  for (std::uint32_t v : {10u, 25u, 40u}) {
    for (const Vec2d delta : {Vec2d{1e-3, 0.0}, Vec2d{0.0, -1e-3}}) {
      std::vector<Vec2d> moved = r.uv;
      moved[v] += delta;
      EXPECT_GT(conformalEnergy(mesh, moved), e0) << "vertex " << v;
    }
  }
}

TEST(Lscm, ConformalEnergyOfAnIsometryIsZeroAndOfAMirrorIsTwiceTheArea) {
  const Mesh mesh = jitteredGrid(5, 4, 2.0, 0.25);
  std::vector<Vec2d> identity, mirrored;
  for (const Vec3d& p : mesh.positions) {
    identity.push_back({p.x, p.y});
    mirrored.push_back({-p.x, p.y});
  }
  EXPECT_NEAR(conformalEnergy(mesh, identity), 0.0, 1e-12);
  // |∇v − R90 ∇u|² = 4 for the mirror (u = −x, v = y): E = A/2 · 4 = 2A.
  EXPECT_NEAR(conformalEnergy(mesh, mirrored), 2.0 * unfurl::segment::totalArea(mesh), 1e-9);
  EXPECT_THROW(conformalEnergy(mesh, std::vector<Vec2d>(3)), unfurl::InvalidInputError);
}

TEST(Lscm, ResultFollowsTheFaceOrientation) {
  Mesh mesh = saddlePatch(6, 5, 1.0);
  for (auto& f : mesh.faces) std::swap(f[1], f[2]);  // seen from the other side
  const LscmResult r = unfurl::flatten::lscm(mesh);
  EXPECT_EQ(flips(mesh, r.uv), 0u);
}

TEST(Lscm, RigidMotionAndUniformScalingChangeTheResultOnlyByTheScale) {
  const Mesh mesh = saddlePatch(10, 8, 1.0);
  Mesh moved = mesh;
  const double scale = 3.7, c = std::cos(0.7), s = std::sin(0.7);
  for (Vec3d& p : moved.positions) {
    // Rotation about (1, 1, 1)/√3-ish axis composed of two plane rotations, then scale and shift.
    Vec3d q{c * p.x - s * p.y, s * p.x + c * p.y, p.z};
    q = {q.x, c * q.y - s * q.z, s * q.y + c * q.z};
    p = q * scale + Vec3d{100.0, -20.0, 5.0};
  }
  const LscmResult a = unfurl::flatten::lscm(mesh);
  const LscmResult b = unfurl::flatten::lscm(moved);
  ASSERT_EQ(a.pins, b.pins);  // the farthest pair does not change under a similarity
  std::vector<Vec2d> scaled = a.uv;
  for (Vec2d& p : scaled) p = p * scale;
  EXPECT_LT(maxUvDifference(scaled, b.uv), 1e-9 * uvExtent(b.uv));
  // Domain and map both scaled by s: the energy scales by s².
  EXPECT_NEAR(b.energy, scale * scale * a.energy, 1e-8 * b.energy);
}

TEST(Lscm, UserPinsAreHonoured) {
  const Mesh mesh = saddlePatch(7, 6, 1.0);
  LscmOptions options;
  options.pins = std::array<std::uint32_t, 2>{12, 40};  // interior vertices are allowed too
  const LscmResult r = unfurl::flatten::lscm(mesh, options);
  EXPECT_EQ(r.pins[0], 12u);
  EXPECT_EQ(r.pins[1], 40u);
  const double d = unfurl::norm(mesh.positions[12] - mesh.positions[40]);
  EXPECT_EQ(r.uv[12], (Vec2d{0.0, 0.0}));
  EXPECT_EQ(r.uv[40], (Vec2d{d, 0.0}));
  EXPECT_EQ(flips(mesh, r.uv), 0u);
  EXPECT_NEAR(r.energy, conformalEnergy(mesh, r.uv), 1e-9 * r.energy);
}

TEST(Lscm, BadPinsThrowInvalidInputError) {
  const Mesh mesh = unfurl::test::makeGrid(3, 3);
  LscmOptions same;
  same.pins = std::array<std::uint32_t, 2>{2, 2};
  EXPECT_THROW(unfurl::flatten::lscm(mesh, same), unfurl::InvalidInputError);
  LscmOptions outOfRange;
  outOfRange.pins = std::array<std::uint32_t, 2>{0, 16};
  try {
    unfurl::flatten::lscm(mesh, outOfRange);
    FAIL() << "expected InvalidInputError";
  } catch (const unfurl::InvalidInputError& e) {
    EXPECT_EQ(e.status(), unfurl::Status::InvalidInput);
    EXPECT_NE(std::string(e.what()).find("16"), std::string::npos) << e.what();
  }
  Mesh coincident = mesh;
  coincident.positions[5] = coincident.positions[0];
  LscmOptions samePlace;
  samePlace.pins = std::array<std::uint32_t, 2>{0, 5};
  EXPECT_THROW(unfurl::flatten::lscm(coincident, samePlace), unfurl::InvalidInputError);
  EXPECT_THROW(unfurl::flatten::lscmFromAngles(mesh, cornerAngles(mesh), same), unfurl::InvalidInputError);
}

TEST(Lscm, ClosedMeshThrowsTopologyError) {
  const Mesh tetra = unfurl::test::makeTetrahedron();
  try {
    unfurl::flatten::lscm(tetra);
    FAIL() << "expected TopologyError";
  } catch (const unfurl::TopologyError& e) {
    EXPECT_EQ(e.status(), unfurl::Status::Topology);
    EXPECT_NE(std::string(e.what()).find("closed"), std::string::npos) << e.what();
  }
  LscmOptions pinned;
  pinned.pins = std::array<std::uint32_t, 2>{0, 1};
  EXPECT_THROW(unfurl::flatten::lscm(tetra, pinned), unfurl::TopologyError);
  EXPECT_THROW(unfurl::flatten::lscmFromAngles(tetra, cornerAngles(tetra)), unfurl::TopologyError);
}

TEST(Lscm, SeveralComponentsThrowTopologyError) {
  Mesh mesh = unfurl::test::makeGrid(2, 2);
  const Mesh other = unfurl::test::makeGrid(2, 2);
  const std::uint32_t offset = std::uint32_t(mesh.vertexCount());
  for (Vec3d p : other.positions) mesh.positions.push_back(p + Vec3d{10.0, 0.0, 0.0});
  for (auto f : other.faces) mesh.faces.push_back({f[0] + offset, f[1] + offset, f[2] + offset});
  EXPECT_THROW(unfurl::flatten::lscm(mesh), unfurl::TopologyError);
}

TEST(Lscm, MalformedInputThrowsInvalidInputError) {
  EXPECT_THROW(unfurl::flatten::lscm(Mesh{}), unfurl::InvalidInputError);
  Mesh degenerate = unfurl::test::makeGrid(3, 2);
  degenerate.positions[5] = degenerate.positions[6];  // collapses the faces between them
  try {
    unfurl::flatten::lscm(degenerate);
    FAIL() << "expected InvalidInputError";
  } catch (const unfurl::InvalidInputError& e) {
    EXPECT_NE(std::string(e.what()).find("degenerate"), std::string::npos) << e.what();
  }
  Mesh unreferenced = unfurl::test::makeGrid(2, 2);
  unreferenced.positions.push_back({5.0, 5.0, 5.0});
  EXPECT_THROW(unfurl::flatten::lscm(unreferenced), unfurl::InvalidInputError);
  Mesh badIndex = unfurl::test::makeGrid(2, 2);
  badIndex.faces[1][2] = 99;
  EXPECT_THROW(unfurl::flatten::lscm(badIndex), unfurl::InvalidInputError);
}

TEST(LscmFromAngles, TrueAnglesOfAPlanarMeshReproduceTheShape) {
  const Mesh mesh = jitteredGrid(9, 7, 1.0, 0.3);
  const LscmResult r = unfurl::flatten::lscmFromAngles(mesh, cornerAngles(mesh));
  double mean = 0.0;
  EXPECT_LT(pairDistanceRatioSpread(mesh, r.uv, &mean), 1e-9);
  EXPECT_NEAR(mean, 1.0, 1e-9);
  EXPECT_EQ(flips(mesh, r.uv), 0u);
}

TEST(LscmFromAngles, TrueAnglesOfADevelopableMeshReproduceItsDevelopment) {
  for (const Mesh& mesh : {cylinderPatch(12, 6, 8.0, 2.2, 9.0), conePatch(10, 7, 0.6, 2.0, 2.0, 9.0)}) {
    const LscmResult r = unfurl::flatten::lscmFromAngles(mesh, cornerAngles(mesh));
    EXPECT_LT(edgeRatioSpread(mesh, r.uv), 1e-6);
    EXPECT_EQ(flips(mesh, r.uv), 0u);
  }
}

TEST(LscmFromAngles, ThreeDAnglesGiveTheSameMapAsLscm) {
  // Per triangle, both minimize the same scale-invariant conformal energy.
  const Mesh mesh = saddlePatch(12, 9, 1.0);
  LscmOptions farthest;
  farthest.pinChoice = LscmPins::Farthest3d;  // lscmFromAngles' choice
  const LscmResult a = unfurl::flatten::lscm(mesh, farthest);
  const LscmResult b = unfurl::flatten::lscmFromAngles(mesh, cornerAngles(mesh));
  EXPECT_EQ(a.pins, b.pins);
  EXPECT_LT(maxUvDifference(a.uv, b.uv), 1e-9 * uvExtent(a.uv));
  EXPECT_NEAR(a.energy, b.energy, 1e-8 * a.energy);
}

TEST(LscmFromAngles, BadAnglesThrowInvalidInputError) {
  const Mesh mesh = unfurl::test::makeGrid(3, 3);
  std::vector<double> angles = cornerAngles(mesh);
  EXPECT_THROW(unfurl::flatten::lscmFromAngles(mesh, std::vector<double>(angles.begin(), angles.end() - 1)),
               unfurl::InvalidInputError);
  angles[7] = -0.1;
  try {
    unfurl::flatten::lscmFromAngles(mesh, angles);
    FAIL() << "expected InvalidInputError";
  } catch (const unfurl::InvalidInputError& e) {
    EXPECT_NE(std::string(e.what()).find("face 2"), std::string::npos) << e.what();
  }
  angles[7] = std::nan("");
  EXPECT_THROW(unfurl::flatten::lscmFromAngles(mesh, angles), unfurl::InvalidInputError);
}

TEST(Lscm, OneAndTwoThreadsGiveBitIdenticalResults) {
  // Large enough for several parallel tasks in every loop (and several blocks of every sum).
  const Mesh mesh = saddlePatch(110, 90, 1.0);
  LscmResult one, two;
  {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 1);
    one = unfurl::flatten::lscm(mesh);
  }
  {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 2);
    two = unfurl::flatten::lscm(mesh);
  }
  ASSERT_EQ(one.uv.size(), two.uv.size());
  EXPECT_EQ(std::memcmp(one.uv.data(), two.uv.data(), one.uv.size() * sizeof(Vec2d)), 0);
  EXPECT_EQ(one.energy, two.energy);
  const std::vector<double> angles = cornerAngles(mesh);
  LscmResult oneA, twoA;
  {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 1);
    oneA = unfurl::flatten::lscmFromAngles(mesh, angles);
  }
  {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 2);
    twoA = unfurl::flatten::lscmFromAngles(mesh, angles);
  }
  EXPECT_EQ(std::memcmp(oneA.uv.data(), twoA.uv.data(), oneA.uv.size() * sizeof(Vec2d)), 0);
}

TEST(Lscm, ReportsProgressStagesAndTimings) {
  const Mesh mesh = saddlePatch(20, 15, 1.0);
  std::vector<std::string> stages;
  std::vector<double> fractions;
  LscmOptions options;
  options.pinChoice = LscmPins::Farthest3d;  // one candidate: one solve
  options.progress = unfurl::Progress([&](double f, std::string_view stage) {
    if (stages.empty() || stages.back() != stage) stages.emplace_back(stage);
    fractions.push_back(f);
    return true;
  });
  const LscmResult r = unfurl::flatten::lscm(mesh, options);
  const std::vector<std::string> expected{"lscm: assembling", "lscm: analyzing", "lscm: factorizing", "lscm: solving",
                                          "lscm: done"};
  EXPECT_EQ(stages, expected);
  EXPECT_TRUE(std::is_sorted(fractions.begin(), fractions.end()));
  EXPECT_EQ(fractions.back(), 1.0);
  EXPECT_GT(r.seconds, 0.0);
  EXPECT_GE(r.assemblySeconds, 0.0);
  EXPECT_GT(r.factorSeconds, 0.0);
  EXPECT_GE(r.solveSeconds, 0.0);
  EXPECT_LE(r.assemblySeconds + r.factorSeconds + r.solveSeconds, r.seconds * 1.0001);
  // Best: one analysis and factorization shared by every candidate, then their solves, in
  // increasing fractions.
  stages.clear();
  fractions.clear();
  options.pinChoice = LscmPins::Best;
  const LscmResult best = unfurl::flatten::lscm(mesh, options);
  ASSERT_GE(best.candidates.size(), 2u);
  EXPECT_EQ(stages, expected);
  EXPECT_TRUE(std::is_sorted(fractions.begin(), fractions.end()));
  EXPECT_EQ(fractions.back(), 1.0);
}

TEST(Lscm, CancellingThrowsCancelledError) {
  const Mesh mesh = saddlePatch(10, 10, 1.0);
  for (const std::string stop : {"lscm: assembling", "lscm: factorizing", "lscm: solving"}) {
    LscmOptions options;
    options.progress = unfurl::Progress([&](double, std::string_view stage) { return stage != stop; });
    try {
      unfurl::flatten::lscm(mesh, options);
      FAIL() << "expected CancelledError at " << stop;
    } catch (const unfurl::CancelledError& e) {
      EXPECT_EQ(e.status(), unfurl::Status::Cancelled);
    }
  }
}

}  // namespace

namespace {

void expectSamePinChoice(const Mesh& mesh) {
  std::vector<std::uint32_t> perm;
  const Mesh moved = renumberedAndMoved(mesh, perm);
  const LscmResult a = unfurl::flatten::lscm(mesh);
  const LscmResult b = unfurl::flatten::lscm(moved);
  EXPECT_EQ(a.pinStrategy, b.pinStrategy);
  ASSERT_EQ(a.candidates.size(), b.candidates.size());
  for (std::size_t k = 0; k < a.candidates.size(); ++k) {
    SCOPED_TRACE(k);
    EXPECT_EQ(a.candidates[k].strategy, b.candidates[k].strategy);
    const std::array<std::uint32_t, 2> mapped{perm[a.candidates[k].pins[0]], perm[a.candidates[k].pins[1]]};
    const std::array<std::uint32_t, 2> swapped{mapped[1], mapped[0]};
    EXPECT_TRUE(b.candidates[k].pins == mapped || b.candidates[k].pins == swapped);
    EXPECT_NEAR(a.candidates[k].l2, b.candidates[k].l2, 1e-9);
    EXPECT_EQ(a.candidates[k].flips, b.candidates[k].flips);
  }
  // The kept pins are the same vertices (as geometry), and the map has the same L2.
  const std::array<std::uint32_t, 2> mapped{perm[a.pins[0]], perm[a.pins[1]]};
  const std::array<std::uint32_t, 2> reversed{mapped[1], mapped[0]};
  EXPECT_TRUE(b.pins == mapped || b.pins == reversed);
  EXPECT_NEAR(unfurl::flatten::computeMetrics(mesh, a.uv).l2, unfurl::flatten::computeMetrics(moved, b.uv).l2, 1e-9);
}

}  // namespace

TEST(Lscm, PinChoiceIsInvariantToRigidMotionsAndVertexOrder) {
  Mesh mesh = saddlePatch(16, 11, 1.0);
  // An asymmetric bump so that no two candidates tie.
  for (Vec3d& p : mesh.positions) p.z += 1.5 * std::exp(-((p.x - 4.0) * (p.x - 4.0) + (p.y - 7.0) * (p.y - 7.0)) / 6.0);
  expectSamePinChoice(mesh);
}

TEST(Lscm, PinChoiceIsInvariantToRigidMotionsAndVertexOrderOnSharedMeshes) {
  UNFURL_REQUIRE_SHARED_DATA(data);
  for (const char* name : {"cgal_mushroom.off", "cgal_lion-head.off", "cgal_nefertiti.off"}) {
    SCOPED_TRACE(name);
    const auto path = data / "meshes" / "disk" / name;
    if (!std::filesystem::exists(path)) continue;
    expectSamePinChoice(unfurl::segment::readMesh(path).mesh);
  }
}

// Issue 19's goal: L2 within 1 % of libigl's LSCM on the issue's meshes (quoted figures).
TEST(Lscm, BestPinsAreWithinOnePercentOfLibiglOnTheIssueMeshes) {
  UNFURL_REQUIRE_SHARED_DATA(data);
  const std::pair<const char*, double> quoted[] = {{"cgal_three_peaks.off", 282.7},
                                                   {"cgal_mushroom.off", 2.585},
                                                   {"cgal_lion-head.off", 5.633},
                                                   {"cgal_nefertiti.off", 1.0283}};
  for (const auto& [name, libigl] : quoted) {
    SCOPED_TRACE(name);
    const auto path = data / "meshes" / "disk" / name;
    if (!std::filesystem::exists(path)) continue;
    const Mesh mesh = unfurl::segment::readMesh(path).mesh;
    const LscmResult r = unfurl::flatten::lscm(mesh);
    const double l2 = unfurl::flatten::computeMetrics(mesh, r.uv).l2;
    EXPECT_LE(l2, 1.01 * libigl);
    // The kept candidate is the best of those solved.
    const bool anyFlipFree =
        std::any_of(r.candidates.begin(), r.candidates.end(), [](const auto& c) { return c.flips == 0; });
    for (const auto& c : r.candidates) {
      if (!anyFlipFree || c.flips == 0) {
        EXPECT_GE(c.l2, l2 * (1.0 - 1e-9));
      }
    }
  }
}

// Best solves every pin pair on the first pair's factorization (a constrained solve,
// lscm_pinned.cpp): each candidate's energy and L2 must be those of the pair's own pinned solve.
TEST(Lscm, EveryBestCandidateEqualsThePairsOwnPinnedSolve) {
  for (const Mesh& mesh : {saddlePatch(16, 11, 1.0), cylinderPatch(14, 9, 8.0, 1.8, 6.0)}) {
    LscmOptions options;
    options.bestTriesSpectral = false;
    const LscmResult best = unfurl::flatten::lscm(mesh, options);
    ASSERT_GE(best.candidates.size(), 3u);
    for (const auto& c : best.candidates) {
      LscmOptions own;
      own.pins = c.pins;
      const LscmResult r = unfurl::flatten::lscm(mesh, own);
      const double l2 = unfurl::flatten::computeMetrics(mesh, r.uv, {false}).l2;
      EXPECT_NEAR(c.energy, r.energy, 1e-9 * r.energy + 1e-12) << c.pins[0] << "," << c.pins[1];
      EXPECT_NEAR(c.l2, l2, 1e-9 * l2) << c.pins[0] << "," << c.pins[1];
      if (c.pins == best.pins) {
        double largest = 0.0;
        for (std::size_t v = 0; v < r.uv.size(); ++v) largest = std::max(largest, unfurl::norm(best.uv[v] - r.uv[v]));
        EXPECT_LT(largest, 1e-9 * uvExtent(r.uv));
      }
    }
  }
}
