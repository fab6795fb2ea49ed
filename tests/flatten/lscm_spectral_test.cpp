// Spectral conformal parameterization (LscmPins::Spectral) and its place among Best's candidates.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "lscm_test_meshes.hpp"
#include "test_support.hpp"
#include "unfurl/core/error.hpp"
#include "unfurl/flatten/flatten.hpp"
#include "unfurl/flatten/lscm.hpp"
#include "unfurl/flatten/metrics.hpp"
#include "unfurl/segment/io.hpp"

namespace {

using namespace unfurl::test::lscm;  // the shared test meshes

using unfurl::Vec2d;
using unfurl::Vec3d;
using unfurl::flatten::LscmOptions;
using unfurl::flatten::LscmPins;
using unfurl::flatten::LscmResult;
using unfurl::segment::Mesh;

LscmOptions spectralOptions() {
  LscmOptions options;
  options.pinChoice = LscmPins::Spectral;
  return options;
}

/// A doubly curved, asymmetric patch (not developable).
Mesh bumpyPatch(int nx, int ny) {
  Mesh mesh = jitteredGrid(nx, ny, 1.0, 0.2);
  const double cx = 0.5 * nx, cy = 0.5 * ny, s = 1.0 / nx;
  for (Vec3d& p : mesh.positions) {
    const double x = p.x - cx, y = p.y - cy;
    p.z = 0.8 * s * (x * x - y * y) + 1.5 * std::exp(-((p.x - 4.0) * (p.x - 4.0) + (p.y - 7.0) * (p.y - 7.0)) / 6.0);
  }
  return mesh;
}

/// Largest relative deviation of the UV/3D edge-length ratio from 1 over all edges.
double edgeRatioError(const Mesh& mesh, const std::vector<Vec2d>& uv) {
  double worst = 0.0;
  for (const auto& f : mesh.faces) {
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t a = f[k], b = f[(k + 1) % 3];
      const double ratio = unfurl::norm(uv[a] - uv[b]) / unfurl::norm(mesh.positions[a] - mesh.positions[b]);
      worst = std::max(worst, std::abs(ratio - 1.0));
    }
  }
  return worst;
}

void expectIsometric(const Mesh& mesh) {
  const LscmResult r = unfurl::flatten::lscm(mesh, spectralOptions());
  EXPECT_EQ(r.pinStrategy, LscmPins::Spectral);
  EXPECT_TRUE(r.spectral.ran);
  EXPECT_TRUE(r.spectral.converged);
  EXPECT_TRUE(r.converged);
  EXPECT_GE(r.spectral.iterations, 1);
  EXPECT_LE(r.spectral.iterations, 5);  // λ₁ = 0 is far below λ₂: a step or two
  // Scaled to the 3D area, the map of a developable mesh is its isometry.
  EXPECT_LT(edgeRatioError(mesh, r.uv), 1e-6);
  const unfurl::flatten::DistortionMetrics m = unfurl::flatten::computeMetrics(mesh, r.uv, {false});
  EXPECT_NEAR(m.l2, 1.0, 1e-6);
  EXPECT_NEAR(m.linf, 1.0, 1e-6);
  EXPECT_EQ(m.flips, 0u);
  // Placed like the pinned maps: the reference pair at (0, 0) and on +x.
  EXPECT_EQ(r.uv[r.pins[0]], (Vec2d{0.0, 0.0}));
  EXPECT_NEAR(r.uv[r.pins[1]].y, 0.0, 1e-9 * uvExtent(r.uv));
  EXPECT_GT(r.uv[r.pins[1]].x, 0.0);
  EXPECT_NEAR(r.energy, unfurl::flatten::conformalEnergy(mesh, r.uv), 1e-9 * unfurl::segment::totalArea(mesh));
}

}  // namespace

TEST(LscmSpectral, PlanarMeshMapsToItselfIsometrically) { expectIsometric(jitteredGrid(12, 9, 1.5, 0.3)); }

TEST(LscmSpectral, DevelopableCylinderPatchIsFlattenedIsometricallyWithoutFlips) {
  expectIsometric(cylinderPatch(24, 10, 10.0, 2.5, 12.0));
}

TEST(LscmSpectral, CurvedPatchConvergesToAFlipFreeEigenvector) {
  const Mesh mesh = bumpyPatch(16, 11);
  const LscmResult r = unfurl::flatten::lscm(mesh, spectralOptions());
  ASSERT_TRUE(r.spectral.converged);
  EXPECT_LT(r.spectral.change, 1e-9);     // the tolerance or, below it, the rounding level of λ
  EXPECT_GT(r.spectral.eigenvalue, 0.0);  // not developable: positive energy
  EXPECT_EQ(unfurl::flatten::computeMetrics(mesh, r.uv, {false}).flips, 0u);
  // The energy of the placed map, recomputed per triangle, and the area normalization.
  const double energy = unfurl::flatten::conformalEnergy(mesh, r.uv);
  EXPECT_GT(energy, 0.0);
  EXPECT_NEAR(r.energy, energy, 1e-6 * energy);
  double area = 0.0;
  for (const auto& f : mesh.faces) area += 0.5 * unfurl::cross(r.uv[f[1]] - r.uv[f[0]], r.uv[f[2]] - r.uv[f[0]]);
  EXPECT_NEAR(area, unfurl::segment::totalArea(mesh), 1e-9 * area);
  // A minimizer: moving one vertex raises the energy per unit boundary mass only if the map keeps
  // its boundary mass, so compare against random perturbations of the whole map re-normalized by
  // the same boundary norm instead: E(U + εW) / ‖U + εW‖²_B ≥ E(U) / ‖U‖²_B.
  std::mt19937 random(3);
  std::normal_distribution<double> normal;
  std::vector<double> mass(mesh.vertexCount(), 0.0);
  for (const auto& f : mesh.faces) {
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t a = f[k], b = f[(k + 1) % 3];
      const bool boundary = std::none_of(mesh.faces.begin(), mesh.faces.end(), [&](const auto& g) {
        return (g[0] == b && g[1] == a) || (g[1] == b && g[2] == a) || (g[2] == b && g[0] == a);
      });
      if (boundary) {
        const double half = 0.5 * unfurl::norm(mesh.positions[a] - mesh.positions[b]);
        mass[a] += half;
        mass[b] += half;
      }
    }
  }
  const auto quotient = [&](const std::vector<Vec2d>& uv) {
    Vec2d mean{0.0, 0.0};
    double total = 0.0;
    for (std::size_t v = 0; v < uv.size(); ++v) {
      mean += uv[v] * mass[v];
      total += mass[v];
    }
    mean = mean / total;
    double norm2 = 0.0;
    for (std::size_t v = 0; v < uv.size(); ++v) norm2 += mass[v] * unfurl::dot(uv[v] - mean, uv[v] - mean);
    return unfurl::flatten::conformalEnergy(mesh, uv) / norm2;
  };
  const double q0 = quotient(r.uv);
  for (int trial = 0; trial < 5; ++trial) {
    std::vector<Vec2d> moved = r.uv;
    for (Vec2d& p : moved) p += Vec2d{normal(random), normal(random)} * 0.01;
    EXPECT_GT(quotient(moved), q0 * (1.0 + 1e-9)) << trial;
  }
}

TEST(LscmSpectral, InvariantToRigidMotionsAndVertexOrder) {
  const Mesh mesh = bumpyPatch(16, 11);
  std::vector<std::uint32_t> perm;
  const Mesh moved = renumberedAndMoved(mesh, perm);
  const LscmResult a = unfurl::flatten::lscm(mesh, spectralOptions());
  const LscmResult b = unfurl::flatten::lscm(moved, spectralOptions());
  ASSERT_TRUE(a.spectral.converged);
  ASSERT_TRUE(b.spectral.converged);
  EXPECT_NEAR(a.spectral.eigenvalue, b.spectral.eigenvalue, 1e-9 * a.spectral.eigenvalue);
  // The same map vertex by vertex (the reference pair is geometric; its order may swap, which
  // rotates the map by 180° about the pair's midpoint).
  const std::array<std::uint32_t, 2> mapped{perm[a.pins[0]], perm[a.pins[1]]};
  const bool same = b.pins == mapped;
  ASSERT_TRUE(same || (b.pins[0] == mapped[1] && b.pins[1] == mapped[0]));
  const Vec2d far = a.uv[a.pins[1]];
  double worst = 0.0;
  for (std::size_t v = 0; v < mesh.vertexCount(); ++v) {
    const Vec2d expected = same ? a.uv[v] : far - a.uv[v];
    worst = std::max(worst, unfurl::norm(b.uv[perm[v]] - expected));
  }
  EXPECT_LT(worst, 1e-6 * uvExtent(a.uv));
  // And the same per-face metrics.
  const auto ma = unfurl::flatten::computeMetrics(mesh, a.uv, {false});
  const auto mb = unfurl::flatten::computeMetrics(moved, b.uv, {false});
  EXPECT_NEAR(ma.l2, mb.l2, 1e-9 * ma.l2);
  EXPECT_NEAR(ma.linf, mb.linf, 1e-6 * ma.linf);
  EXPECT_EQ(ma.flips, mb.flips);
}

TEST(LscmSpectral, MeshWithoutBoundaryThrowsTopologyError) {
  const Mesh tetra = unfurl::test::makeTetrahedron();
  try {
    unfurl::flatten::lscm(tetra, spectralOptions());
    FAIL() << "expected TopologyError";
  } catch (const unfurl::TopologyError& e) {
    EXPECT_EQ(e.status(), unfurl::Status::Topology);
    EXPECT_NE(std::string(e.what()).find("closed"), std::string::npos) << e.what();
  }
}

TEST(LscmSpectral, NonConvergenceIsReportedInTheResultAndByFlatten) {
  const Mesh mesh = bumpyPatch(16, 11);
  LscmOptions options = spectralOptions();
  options.spectralMaxIterations = 1;
  const LscmResult r = unfurl::flatten::lscm(mesh, options);
  EXPECT_TRUE(r.spectral.ran);
  EXPECT_FALSE(r.spectral.converged);
  EXPECT_FALSE(r.converged);  // its map was kept: the only candidate
  EXPECT_EQ(r.spectral.iterations, 1);
  EXPECT_GT(r.spectral.change, options.spectralTolerance);
  EXPECT_EQ(r.uv.size(), mesh.vertexCount());

  unfurl::flatten::FlattenOptions fo;
  fo.method = unfurl::flatten::Method::Lscm;
  fo.lscm = options;
  const unfurl::flatten::FlattenResult f = unfurl::flatten::flatten(mesh, fo);
  EXPECT_FALSE(f.converged);
  EXPECT_EQ(f.iterations, 1);
  EXPECT_EQ(f.lscmPins, "spectral");
  EXPECT_TRUE(f.lscmSpectral.ran);
  EXPECT_FALSE(f.lscmSpectral.converged);
  EXPECT_TRUE(std::any_of(f.notes.begin(), f.notes.end(), [](const std::string& n) {
    return n.find("spectral eigen-iteration did not converge") != std::string::npos;
  }));
  // Converged with the default cap: flatten says so.
  fo.lscm.spectralMaxIterations = LscmOptions{}.spectralMaxIterations;
  const unfurl::flatten::FlattenResult g = unfurl::flatten::flatten(mesh, fo);
  EXPECT_TRUE(g.converged);
  EXPECT_TRUE(g.lscmSpectral.converged);
  EXPECT_EQ(g.iterations, g.lscmSpectral.iterations);
  EXPECT_GT(g.iterations, 1);
}

TEST(LscmSpectral, BestTriesSpectralLastAndKeepsTheLowestL2) {
  const Mesh mesh = bumpyPatch(16, 11);
  const LscmResult best = unfurl::flatten::lscm(mesh);
  ASSERT_GE(best.candidates.size(), 2u);
  EXPECT_EQ(best.candidates.back().strategy, LscmPins::Spectral);
  EXPECT_TRUE(best.candidates.back().converged);
  EXPECT_GT(best.candidates.back().iterations, 0);
  EXPECT_TRUE(best.spectral.ran);
  double lowest = INFINITY;
  for (const auto& c : best.candidates) {
    if (c.flips == 0) lowest = std::min(lowest, c.l2);
  }
  const double kept = unfurl::flatten::computeMetrics(mesh, best.uv, {false}).l2;
  EXPECT_NEAR(kept, lowest, 1e-9 * lowest);
  // The spectral candidate's figures are those of the Spectral choice alone.
  const LscmResult spectral = unfurl::flatten::lscm(mesh, spectralOptions());
  EXPECT_NEAR(best.candidates.back().l2, unfurl::flatten::computeMetrics(mesh, spectral.uv, {false}).l2, 1e-12);
  // Without it, Best solves the pin pairs only.
  LscmOptions pinsOnly;
  pinsOnly.bestTriesSpectral = false;
  const LscmResult pairs = unfurl::flatten::lscm(mesh, pinsOnly);
  EXPECT_EQ(pairs.candidates.size() + 1, best.candidates.size());
  EXPECT_FALSE(pairs.spectral.ran);
  // An unconverged spectral map is listed but not kept.
  LscmOptions capped;
  capped.spectralMaxIterations = 1;
  const LscmResult c = unfurl::flatten::lscm(mesh, capped);
  EXPECT_FALSE(c.candidates.back().converged);
  EXPECT_NE(c.pinStrategy, LscmPins::Spectral);
  EXPECT_TRUE(c.converged);
}

TEST(LscmSpectral, NamesRoundTripAndFromAnglesUsesFarthestPins) {
  EXPECT_STREQ(unfurl::flatten::lscmPinsName(LscmPins::Spectral), "spectral");
  for (const LscmPins p : {LscmPins::Best, LscmPins::Farthest3d, LscmPins::Geodesic, LscmPins::ArcHalfway,
                           LscmPins::ArcHalfwayOther, LscmPins::CountHalfway, LscmPins::Rotated, LscmPins::Spectral}) {
    EXPECT_EQ(unfurl::flatten::lscmPinsFromName(unfurl::flatten::lscmPinsName(p)), p);
  }
  EXPECT_THROW(unfurl::flatten::lscmPinsFromName("given"), unfurl::InvalidInputError);
  EXPECT_THROW(unfurl::flatten::lscmPinsFromName("spectrall"), unfurl::InvalidInputError);
  // lscmFromAngles treats Spectral as Farthest3d (exact angles: any two pins reproduce the shape).
  const Mesh mesh = jitteredGrid(5, 4, 1.0, 0.2);
  std::vector<double> angles;
  for (const auto& f : mesh.faces) {
    for (int k = 0; k < 3; ++k) {
      const Vec3d a = mesh.positions[f[(k + 1) % 3]] - mesh.positions[f[k]];
      const Vec3d b = mesh.positions[f[(k + 2) % 3]] - mesh.positions[f[k]];
      angles.push_back(std::atan2(unfurl::norm(unfurl::cross(a, b)), unfurl::dot(a, b)));
    }
  }
  const LscmResult r = unfurl::flatten::lscmFromAngles(mesh, angles, spectralOptions());
  EXPECT_EQ(r.pinStrategy, LscmPins::Farthest3d);
  EXPECT_FALSE(r.spectral.ran);
}
