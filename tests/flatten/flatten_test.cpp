#include "unfurl/flatten/flatten.hpp"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <atomic>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <map>
#include <random>

#include "test_support.hpp"
#include "unfurl/core/error.hpp"
#include "unfurl/flatten/metrics.hpp"
#include "unfurl/phantom/sheet.hpp"
#include "unfurl/segment/io.hpp"

using namespace unfurl;
using namespace unfurl::flatten;
namespace fs = std::filesystem;

namespace {

const Method kAllMethods[] = {Method::Abf, Method::AbfPlusPlus, Method::Lscm};

FlattenResult run(const segment::Mesh& mesh, Method method) {
  FlattenOptions options;
  options.method = method;
  options.fallbackToLscm = false;
  return unfurl::flatten::flatten(mesh, options);
}

void expectIsometric(const segment::Mesh& mesh, const std::vector<Vec2d>& uv, double tolerance) {
  const DistortionMetrics m = computeMetrics(mesh, uv);
  EXPECT_LT(std::abs(m.l2 - 1.0), tolerance);
  EXPECT_LT(std::abs(m.linf - 1.0), tolerance * 10);
  EXPECT_EQ(m.flips, 0u);
  EXPECT_EQ(m.degenerate, 0u);
  EXPECT_NEAR(m.scale, 1.0, 1e-9);  // flatten already normalized the area
}

segment::Mesh makeConePatch(int nu, int nv) {
  // z = sqrt(x² + y²) sheared cone: a developable surface; grid over (angle, radius).
  segment::Mesh mesh = test::makeGrid(nu, nv, 1.0);
  for (auto& p : mesh.positions) {
    const double theta = 1.5 * p.x / nu, r = 5.0 + 10.0 * p.y / nv;
    p = {r * std::cos(theta), r * std::sin(theta), 0.8 * r};
  }
  return mesh;
}

// A torus of n × m vertices (genus 1).
segment::Mesh makeTorus(int n, int m) {
  segment::Mesh torus;
  for (int j = 0; j < m; ++j)
    for (int i = 0; i < n; ++i) {
      const double u = 2 * kPi * i / n, v = 2 * kPi * j / m;
      torus.positions.push_back({(3 + std::cos(v)) * std::cos(u), (3 + std::cos(v)) * std::sin(u), std::sin(v)});
    }
  for (int j = 0; j < m; ++j)
    for (int i = 0; i < n; ++i) {
      const auto id = [&](int a, int b) { return std::uint32_t(((b + m) % m) * n + (a + n) % n); };
      torus.faces.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      torus.faces.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  return torus;
}

/// The shared data's cgal_oblong-shuffled.off: a closed surface slit open, on which ABF++ does not
/// converge and its map folds.
segment::Mesh readOblong(const fs::path& data) {
  return segment::readMesh(data / "meshes" / "negative" / "cgal_oblong-shuffled.off").mesh;
}

/// Isometric flattening started from ABF++.
FlattenOptions isometricFromAbfPlusPlus() {
  FlattenOptions options;
  options.method = Method::Isometric;
  options.isometricStart = IsometricStart::AbfPlusPlus;
  return options;
}

/// Flattens `mesh` with `options` on 1 and on 2 threads: the maps must be the same to the bit.
void expectBitIdenticalOnOneAndTwoThreads(const segment::Mesh& mesh, const FlattenOptions& options) {
  std::vector<Vec2d> maps[2];
  for (int threads : {1, 2}) {
    tbb::global_control control(tbb::global_control::max_allowed_parallelism, std::size_t(threads));
    maps[threads - 1] = unfurl::flatten::flatten(mesh, options).map.uv;
  }
  ASSERT_EQ(maps[0].size(), maps[1].size());
  EXPECT_EQ(std::memcmp(maps[0].data(), maps[1].data(), maps[0].size() * sizeof(Vec2d)), 0);
}

}  // namespace

TEST(Flatten, PlanarGridFlattensToItselfUpToARigidMotion) {
  const auto grid = test::makeGrid(8, 5, 1.5);
  for (Method method : kAllMethods) {
    SCOPED_TRACE(methodName(method));
    const FlattenResult r = run(grid, method);
    const DistortionMetrics m = computeMetrics(grid, r.map.uv);
    EXPECT_NEAR(m.l2, 1.0, 1e-9);
    EXPECT_NEAR(m.linf, 1.0, 1e-9);
    EXPECT_NEAR(m.e, 0.0, 1e-9);
    EXPECT_NEAR(m.fDeg, 0.0, 1e-9);
    EXPECT_NEAR(m.angleErrorMaxDeg, 0.0, 1e-7);
    // Every pairwise distance is kept.
    for (std::size_t a = 0; a < grid.vertexCount(); a += 7) {
      for (std::size_t b = 0; b < grid.vertexCount(); b += 5) {
        EXPECT_NEAR(norm(r.map.uv[a] - r.map.uv[b]), norm(grid.positions[a] - grid.positions[b]), 1e-9);
      }
    }
    EXPECT_NEAR(r.map.max.x - r.map.min.x, 12.0, 1e-9);  // main axis horizontal
    EXPECT_NEAR(r.map.max.y - r.map.min.y, 7.5, 1e-9);
  }
}

TEST(Flatten, DevelopableSurfacesFlattenIsometrically) {
  const auto cylinder = test::makeCylinderPatch(30, 10, 12.0, 2.5, 15.0);
  const auto cone = makeConePatch(30, 10);
  const phantom::SpiralSheet sheet(phantom::SpiralSheetParams{});
  const auto spiral = phantom::makeSheetMesh(sheet, 0.0, sheet.length(), 0.0, 60.0, 400, 16);
  for (Method method : {Method::AbfPlusPlus, Method::Lscm}) {
    SCOPED_TRACE(methodName(method));
    expectIsometric(cylinder, run(cylinder, method).map.uv, 1e-6);
    expectIsometric(cone, run(cone, method).map.uv, 1e-6);
    expectIsometric(spiral, run(spiral, method).map.uv, 1e-6);
  }
}

TEST(Flatten, RigidMotionAndUniformScalingChangeNothing) {
  const auto cap = test::makeSphericalCap(12, 15.0, 6.0);
  auto moved = cap;
  const double c = std::cos(0.7), s = std::sin(0.7);
  for (auto& p : moved.positions) p = Vec3d{c * p.x - s * p.z, p.y, s * p.x + c * p.z} * 3.0 + Vec3d{5, -2, 9};
  for (Method method : kAllMethods) {
    SCOPED_TRACE(methodName(method));
    const DistortionMetrics a = computeMetrics(cap, run(cap, method).map.uv);
    const DistortionMetrics b = computeMetrics(moved, run(moved, method).map.uv);
    EXPECT_NEAR(a.l2, b.l2, 1e-8);
    EXPECT_NEAR(a.linf, b.linf, 1e-7);
    EXPECT_NEAR(a.fDeg, b.fDeg, 1e-7);
    EXPECT_NEAR(a.e, b.e, 1e-8);
  }
}

TEST(Flatten, KeepsTheOrientationOfTheSurface) {
  auto cap = test::makeSphericalCap(10, 12.0, 5.0);
  for (Method method : kAllMethods) {
    const FlattenResult r = run(cap, method);
    for (std::size_t f = 0; f < cap.faceCount(); ++f) EXPECT_GT(signedUvArea(cap, r.map.uv, f), 0.0);
  }
  // The same surface seen from the other side flattens mirrored: still positive in its own frame.
  for (auto& t : cap.faces) std::swap(t[1], t[2]);
  const FlattenResult flipped = run(cap, Method::AbfPlusPlus);
  for (std::size_t f = 0; f < cap.faceCount(); ++f) EXPECT_GT(signedUvArea(cap, flipped.map.uv, f), 0.0);
}

TEST(Flatten, NonConvergenceFallsBackToLscmAndSaysWhy) {
  const auto cap = test::makeSphericalCap(12, 12.0, 5.0);
  FlattenOptions options;
  options.abf.maxIterations = 1;
  // One iteration on a cap already gives a flip-free map: kept, reported as not converged.
  const FlattenResult kept = unfurl::flatten::flatten(cap, options);
  EXPECT_FALSE(kept.fellBack);
  EXPECT_FALSE(kept.converged);
  ASSERT_EQ(kept.notes.size(), 1u);
  EXPECT_NE(kept.notes[0].find("did not converge"), std::string::npos) << kept.notes[0];
  // The oblong (a closed surface slit open) does not converge and its map folds: LSCM takes over.
  UNFURL_REQUIRE_SHARED_DATA(data);
  const segment::Mesh oblong = readOblong(data);
  const FlattenResult r = unfurl::flatten::flatten(oblong);
  EXPECT_TRUE(r.fellBack);
  EXPECT_FALSE(r.converged);
  EXPECT_EQ(r.usedMethod, Method::Lscm);
  EXPECT_NE(r.fallbackReason.find("did not converge"), std::string::npos) << r.fallbackReason;
  EXPECT_NE(r.fallbackReason.find("flipped faces"), std::string::npos) << r.fallbackReason;
}

// usedMethod is what produced the map. Isometric whose start (ABF++, one iteration, kept without
// the LSCM fallback) folds is skipped: the map is ABF++'s, and the result says so.
TEST(Flatten, SkippedIsometricReportsTheStartsMethodAsTheOneThatRan) {
  UNFURL_REQUIRE_SHARED_DATA(data);
  const segment::Mesh oblong = readOblong(data);
  FlattenOptions options = isometricFromAbfPlusPlus();  // the ABF++ start, whose map may fold
  options.fallbackToLscm = false;
  options.abf.maxIterations = 1;
  const FlattenResult r = unfurl::flatten::flatten(oblong, options);
  EXPECT_EQ(r.method, Method::Isometric);
  EXPECT_EQ(r.usedMethod, Method::AbfPlusPlus);
  EXPECT_TRUE(r.fellBack);
  EXPECT_NE(r.fallbackReason.find("isometric skipped"), std::string::npos) << r.fallbackReason;
}

// Isometric from a start that fell back to LSCM: isometric ran (usedMethod), from LSCM (startMethod).
TEST(Flatten, IsometricStartedFromLscmSaysSo) {
  UNFURL_REQUIRE_SHARED_DATA(data);
  const segment::Mesh oblong = readOblong(data);
  // ABF++ does not converge here: LSCM starts it
  const FlattenResult r = unfurl::flatten::flatten(oblong, isometricFromAbfPlusPlus());
  EXPECT_EQ(r.startMethod, Method::Lscm);
  EXPECT_NE(r.startReason.find("did not converge"), std::string::npos) << r.startReason;
  if (r.fellBack) {  // LSCM's start folded too: skipped, and the map is LSCM's
    EXPECT_EQ(r.usedMethod, Method::Lscm);
    EXPECT_NE(r.fallbackReason.find("isometric skipped"), std::string::npos) << r.fallbackReason;
  } else {
    EXPECT_EQ(r.usedMethod, Method::Isometric);
    bool said = false;
    for (const auto& n : r.notes) said = said || n.find("isometric started from lscm") != std::string::npos;
    EXPECT_TRUE(said);
  }
}

TEST(Flatten, RefusesClosedNonManifoldAndHigherGenusMeshes) {
  EXPECT_THROW(run(test::makeTetrahedron(), Method::AbfPlusPlus), TopologyError);
  auto fan = test::makeGrid(1, 1);
  fan.positions.push_back({0.5, 0.5, 1.0});
  fan.faces.push_back({0, 3, 4});  // a third face on the diagonal edge (0, 3)
  EXPECT_THROW(run(fan, Method::Lscm), TopologyError);
  EXPECT_THROW(run(makeTorus(8, 6), Method::AbfPlusPlus), TopologyError);  // genus 1
  EXPECT_THROW(run(segment::Mesh{}, Method::Lscm), InvalidInputError);
}

TEST(Flatten, SeveralComponentsAreFlattenedEachAndPackedApart) {
  auto mesh = test::makeGrid(4, 4);
  const auto other = test::makeCylinderPatch(6, 3, 5.0, 1.0, 3.0);
  const auto offset = std::uint32_t(mesh.positions.size());
  for (auto p : other.positions) mesh.positions.push_back(p + Vec3d{100, 0, 0});
  for (auto t : other.faces) mesh.faces.push_back({t[0] + offset, t[1] + offset, t[2] + offset});
  const FlattenResult r = run(mesh, Method::AbfPlusPlus);
  EXPECT_EQ(r.components, 2u);
  expectIsometric(mesh, r.map.uv, 1e-6);
  double maxA = -INFINITY, minB = INFINITY;
  for (std::uint32_t v = 0; v < offset; ++v) maxA = std::max(maxA, r.map.uv[v].x);
  for (std::uint32_t v = offset; v < mesh.positions.size(); ++v) minB = std::min(minB, r.map.uv[v].x);
  EXPECT_GE(minB - maxA, 10.0 - 1e-9);  // componentGap
}

TEST(Flatten, ReorientsInconsistentFacesOnACopy) {
  auto grid = test::makeGrid(6, 6);
  std::swap(grid.faces[7][1], grid.faces[7][2]);
  const auto before = grid.faces;
  const FlattenResult r = run(grid, Method::AbfPlusPlus);
  EXPECT_EQ(r.reorientedFaces, 1u);
  EXPECT_EQ(grid.faces, before);                        // the input is untouched
  EXPECT_EQ(computeMetrics(grid, r.map.uv).flips, 1u);  // measured against the stored (flipped) face
  auto oriented = grid;
  oriented.faces = r.orientedFaces;
  EXPECT_EQ(computeMetrics(oriented, r.map.uv).flips, 0u);
}

TEST(Flatten, EverySharedDiskMeshFlattensWithAbfPlusPlusWithoutFlips) {
  UNFURL_REQUIRE_SHARED_DATA(data);
  for (const auto& e : fs::directory_iterator(data / "meshes" / "disk")) {
    SCOPED_TRACE(e.path().filename().string());
    const auto mesh = segment::readMesh(e.path()).mesh;
    FlattenOptions options;
    const FlattenResult r = unfurl::flatten::flatten(mesh, options);
    const DistortionMetrics m = computeMetrics(mesh, r.map.uv);
    EXPECT_EQ(m.flips, 0u);
    EXPECT_TRUE(std::isfinite(m.l2) && std::isfinite(m.linf) && std::isfinite(m.fDeg) && std::isfinite(m.e));
    EXPECT_TRUE(r.converged) << r.fallbackReason;
  }
}

TEST(Flatten, EverySharedNegativeMeshGivesItsPreciseOutcome) {
  UNFURL_REQUIRE_SHARED_DATA(data);
  struct Expect {
    const char* file;
    Status status;      // Ok: flattens
    const char* words;  // in the error message, or "" for Ok
  };
  const Expect expected[] = {
      {"cgal_ChineseDragon-10kv.off", Status::Topology, "nearly closed"},
      {"cgal_bear.off", Status::Topology, "closed"},
      {"cgal_elephant-with-holes.off", Status::Topology, "genus 3"},
      {"cgal_head.off", Status::Ok, ""},
      {"cgal_lion.off", Status::Ok, ""},
      {"cgal_mask_cone.off", Status::Ok, ""},
      {"cgal_oblong-shuffled.off", Status::Ok, ""},
      {"cgal_pig.stl", Status::Topology, "non-manifold"},
      {"cgal_polygon_mesh.off", Status::Topology, "non-manifold"},
      {"cgal_triangular_hole.off", Status::Ok, ""},
      {"gc_fan3.obj", Status::Topology, "non-manifold"},
      {"gc_moebius.obj", Status::Topology, "non-orientable"},
      {"gc_triple_vierbein.obj", Status::Topology, "non-manifold"},
      {"gmsh_aneurysm_data.stl", Status::Ok, ""},
      {"igl_beetle.off", Status::Ok, ""},
      {"igl_halftunnel.off", Status::Ok, ""},
  };
  for (const auto& x : expected) {
    SCOPED_TRACE(x.file);
    auto mesh = segment::readMesh(data / "meshes" / "negative" / x.file).mesh;
    try {
      const FlattenResult r = unfurl::flatten::flatten(mesh);
      EXPECT_EQ(x.status, Status::Ok) << "flattened, expected an error";
      if (!r.orientedFaces.empty()) mesh.faces = r.orientedFaces;
      // Holes are filled while flattening, so even these meshes come out without flips, except the
      // oblong: a closed surface slit open along 3 edges, which ABF++ cannot flatten (it falls
      // back to LSCM, and says so).
      if (std::string(x.file) == "cgal_oblong-shuffled.off") {
        EXPECT_TRUE(r.fellBack);
      } else {
        EXPECT_EQ(computeMetrics(mesh, r.map.uv).flips, 0u);
      }
    } catch (const Error& e) {
      EXPECT_EQ(e.status(), x.status) << e.what();
      EXPECT_NE(std::string(e.what()).find(x.words), std::string::npos) << e.what();
    }
  }
}

TEST(Flatten, IsometricBeatsAbfPlusPlusOnStretchOnEverySharedDiskMesh) {
  UNFURL_REQUIRE_SHARED_DATA(data);
  for (const auto& e : fs::directory_iterator(data / "meshes" / "disk")) {
    SCOPED_TRACE(e.path().filename().string());
    const auto mesh = segment::readMesh(e.path()).mesh;
    const DistortionMetrics abf = computeMetrics(mesh, run(mesh, Method::AbfPlusPlus).map.uv);
    const FlattenResult r = run(mesh, Method::Isometric);
    const DistortionMetrics iso = computeMetrics(mesh, r.map.uv);
    EXPECT_EQ(iso.flips, 0u);
    if (abf.l2 > 1.0 + 1e-9) {  // not already an isometry
      EXPECT_LT(iso.l2, abf.l2);
      // The symmetric Dirichlet optimum lowers the mean stretch, not the maximum: on nearly
      // developable meshes (ABF++'s L∞ ≤ 1.1) SLIM's L∞ may end a few percent above ABF++'s.
      if (abf.linf > 1.1) {
        EXPECT_LT(iso.linf, abf.linf);
      } else {
        EXPECT_LT(iso.linf, 1.03 * abf.linf);
      }
    } else {
      EXPECT_LE(iso.l2, abf.l2 + 1e-12);
    }
  }
}

TEST(Flatten, IsometricKeepsADevelopableSheetIsometric) {
  const phantom::SpiralSheet sheet(phantom::SpiralSheetParams{});
  const auto spiral = phantom::makeSheetMesh(sheet, 0.0, 400.0, 0.0, 60.0, 120, 16);
  expectIsometric(spiral, run(spiral, Method::Isometric).map.uv, 1e-6);
}

TEST(Flatten, MassSpringUnrollsACylinderPatchThroughTheDriver) {
  const auto cylinder = test::makeCylinderPatch(24, 8, 10.0, kPi / 2, 8.0);
  const FlattenResult r = run(cylinder, Method::Mm);
  EXPECT_EQ(r.usedMethod, Method::Mm);
  const DistortionMetrics m = computeMetrics(cylinder, r.map.uv);
  EXPECT_LT(m.l2, 1.01);
  EXPECT_EQ(m.flips, 0u);
  EXPECT_EQ(methodFromName("mm"), Method::Mm);
  EXPECT_EQ(methodFromName("isometric"), Method::Isometric);
}

// Cancelled at any of its progress reports (a few chosen at random over a full run's count), every
// method stops with CancelledError (ASan checks that nothing leaks on the way out).
TEST(Flatten, StopsWithCancelledAtAnyProgressReport) {
  const segment::Mesh mesh = test::makeCylinderPatch(24, 16, 20.0, 2.0, 30.0);
  std::mt19937 random(7);
  for (const Method method : {Method::Abf, Method::AbfPlusPlus, Method::Lscm, Method::Isometric, Method::Mm}) {
    SCOPED_TRACE(methodName(method));
    FlattenOptions options;
    options.method = method;
    test::expectCancelledAtAnyReport(
        [&](const Progress& progress) {
          options.progress = progress;
          unfurl::flatten::flatten(mesh, options);
        },
        random, 2);
  }
}

// Parallel assembly (ABF's per-face blocks, the isometric solver's chunked sums) must not change a
// single bit of the map between 1 and 2 threads.
TEST(Flatten, GivesBitIdenticalMapsOnOneAndTwoThreads) {
  const segment::Mesh mesh = test::makeSphericalCap(30, 40.0, 20.0);  // not developable: real work
  for (const Method method : {Method::Abf, Method::AbfPlusPlus, Method::Lscm, Method::Isometric, Method::Mm}) {
    SCOPED_TRACE(methodName(method));
    FlattenOptions options;
    options.method = method;
    expectBitIdenticalOnOneAndTwoThreads(mesh, options);
  }
}

namespace {

// Flattens with repair and measures the map on the repaired mesh, as the CLI writes it.
DistortionMetrics repairedMetrics(const FlattenResult& r) {
  EXPECT_TRUE(r.repaired);
  segment::Mesh measured = r.repair.mesh;
  if (!r.orientedFaces.empty()) measured.faces = r.orientedFaces;
  EXPECT_EQ(r.map.uv.size(), measured.positions.size());
  return computeMetrics(measured, r.map.uv);
}

bool hasNote(const FlattenResult& r, const std::string& words) {
  for (const auto& note : r.notes) {
    if (note.find(words) != std::string::npos) return true;
  }
  return false;
}

}  // namespace

TEST(Flatten, RepairFlattensWhatItWouldRefuseWithoutFlips) {
  FlattenOptions options;
  options.repair = true;
  {
    SCOPED_TRACE("tetrahedron");
    const FlattenResult r = unfurl::flatten::flatten(test::makeTetrahedron(), options);
    EXPECT_EQ(repairedMetrics(r).flips, 0u);
    ASSERT_EQ(r.repair.cuts.size(), 1u);
    EXPECT_EQ(r.repair.cuts[0].reason, segment::CutReason::Closed);
    EXPECT_TRUE(hasNote(r, "repair: cut a closed component open along 2 edges"));
  }
  {
    SCOPED_TRACE("fin");
    auto fan = test::makeGrid(1, 1);
    fan.positions.push_back({0.5, 0.5, 1.0});
    fan.faces.push_back({0, 3, 4});
    const FlattenResult r = unfurl::flatten::flatten(fan, options);
    EXPECT_EQ(repairedMetrics(r).flips, 0u);
    EXPECT_EQ(r.repair.droppedNonManifoldFaces.size(), 1u);
    EXPECT_TRUE(hasNote(r, "to make 1 non-manifold edge manifold"));
  }
  {
    SCOPED_TRACE("bow tie");
    segment::Mesh bowtie;
    bowtie.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {-1, 0, 0}, {0, -1, 0}};
    bowtie.faces = {{0, 1, 2}, {0, 3, 4}};
    const FlattenResult r = unfurl::flatten::flatten(bowtie, options);
    EXPECT_EQ(repairedMetrics(r).flips, 0u);
    EXPECT_EQ(r.components, 2u);
    EXPECT_EQ(r.repair.addedVertices, 1u);
  }
  {
    SCOPED_TRACE("torus");
    const segment::Mesh torus = makeTorus(16, 8);
    const FlattenResult r = unfurl::flatten::flatten(torus, options);
    EXPECT_EQ(repairedMetrics(r).flips, 0u);
    ASSERT_EQ(r.repair.cuts.size(), 1u);
    EXPECT_EQ(r.repair.cuts[0].reason, segment::CutReason::Handles);
    EXPECT_EQ(r.repair.cuts[0].genus, 1u);
  }
  {
    SCOPED_TRACE("disk: nothing to repair, same map as without repair");
    const auto grid = test::makeCylinderPatch(8, 4, 5.0, 1.0, 3.0);
    const FlattenResult r = unfurl::flatten::flatten(grid, options);
    EXPECT_FALSE(r.repair.changed());
    EXPECT_TRUE(hasNote(r, "repair: nothing to repair"));
    EXPECT_EQ(r.map.uv, unfurl::flatten::flatten(grid).map.uv);
  }
}

TEST(Flatten, RepairFlattensEverySharedNegativeMeshWithoutFlipsAndSaysWhatChanged) {
  UNFURL_REQUIRE_SHARED_DATA(data);
  const fs::path dir = data / "meshes" / "negative";
  if (!fs::exists(dir)) GTEST_SKIP() << dir << " not found";
  // What the repair must change (the meshes the plain flatten refuses); the others flatten as is.
  const std::map<std::string, const char*> expected = {
      {"cgal_ChineseDragon-10kv.off", "cut a nearly closed component"},
      {"cgal_bear.off", "cut a closed component"},
      {"cgal_elephant-with-holes.off", "cut a component with handles (genus 3)"},
      {"cgal_pig.stl", "non-manifold vertices into separate fans"},
      {"cgal_polygon_mesh.off", "cut a component with handles (genus 4)"},
      {"gc_fan3.obj", "to make 1 non-manifold edge manifold"},
      {"gc_moebius.obj", "cut a non-orientable patch"},
      {"gc_triple_vierbein.obj", "to make 20 non-manifold edges manifold"},
  };
  std::size_t count = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    SCOPED_TRACE(name);
    ++count;
    FlattenOptions options;
    options.repair = true;
    const FlattenResult r = unfurl::flatten::flatten(segment::readMesh(e.path()).mesh, options);
    const DistortionMetrics m = repairedMetrics(r);
    EXPECT_EQ(m.flips, 0u);
    if (const auto it = expected.find(name); it != expected.end()) {
      EXPECT_TRUE(r.repair.changed());
      EXPECT_TRUE(hasNote(r, it->second)) << "expected a note with: " << it->second;
    }
  }
  EXPECT_GE(count, expected.size());
}

TEST(Flatten, RepairGivesBitIdenticalMapsOnOneAndTwoThreads) {
  const segment::Mesh torus = makeTorus(40, 16);
  FlattenOptions options;
  options.repair = true;
  expectBitIdenticalOnOneAndTwoThreads(torus, options);
}
