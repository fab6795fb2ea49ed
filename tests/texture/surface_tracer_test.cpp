// SurfaceTracer: distances to the next surface on known geometry, misses, threads, errors, cancel.

#include "unfurl/texture/surface_tracer.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <thread>
#include <vector>

#include "test_support.hpp"
#include "unfurl/phantom/sheet.hpp"

namespace unfurl::texture {
namespace {

segment::Mesh planeAt(double z) {
  segment::Mesh m = test::makeGrid(20, 20, 1.0);
  for (Vec3d& p : m.positions) p.z = z;
  return m;
}

TEST(SurfaceTracer, FindsTheParallelSheetAndIgnoresTheOneItStartsOn) {
  const segment::Mesh a = planeAt(0.0), b = planeAt(10.0);
  const SurfaceTracer tracer({&a, &b});
  EXPECT_EQ(tracer.surfaceCount(), 2u);
  const RayHit up = tracer.trace({5.3, 7.1, 0.0}, {0, 0, 1}, 100.0);
  EXPECT_FLOAT_EQ(up.distance, 10.0f);
  EXPECT_EQ(up.surface, 1);
  EXPECT_GE(up.face, 0);
  const RayHit down = tracer.trace({5.3, 7.1, 0.0}, {0, 0, -1}, 100.0);
  EXPECT_TRUE(std::isinf(down.distance));
  EXPECT_EQ(down.surface, -1);
  EXPECT_TRUE(std::isinf(tracer.trace({5.3, 7.1, 0.0}, {0, 0, 1}, 5.0).distance));  // beyond the range
  // From between the sheets, each way; a non-unit direction is normalized.
  EXPECT_FLOAT_EQ(tracer.trace({2.5, 2.5, 4.0}, {0, 0, 3}, 100.0).distance, 6.0f);
  EXPECT_FLOAT_EQ(tracer.trace({2.5, 2.5, 4.0}, {0, 0, -1}, 100.0).distance, 4.0f);
  // Outside the sheets' extent, and degenerate rays: misses.
  EXPECT_EQ(tracer.trace({50, 50, 0}, {0, 0, 1}, 100.0).surface, -1);
  EXPECT_EQ(tracer.trace({5, 5, 0}, {0, 0, 0}, 100.0).surface, -1);
  EXPECT_EQ(tracer.trace({NAN, 5, 0}, {0, 0, 1}, 100.0).surface, -1);
}

TEST(SurfaceTracer, MeasuresTheWrapSpacingOfThePhantomRoll) {
  phantom::SpiralSheetParams params;
  params.waviness = 0.0;  // a pure Archimedean spiral: wraps exactly wrapSpacing apart
  const phantom::SpiralSheet sheet(params);
  const segment::Mesh roll = phantom::makeSheetMesh(sheet, 0.0, sheet.length(), 0.0, params.height, 800, 11);
  const SurfaceTracer tracer({&roll});
  int inner = 0;
  // Points with another wrap outside them: more than one outer turn before the end.
  for (double s = 300.0; s < sheet.length() - 2.0 * kPi * params.outerRadius - 20.0; s += 37.0) {
    // Outward from a point of the sheet: the next wrap, about one spacing away (the spiral's
    // normal is not exactly radial, and the chords of the mesh shorten it a little).
    const Vec3d p = sheet.point(s, 100.0), n = sheet.normal(s);
    const RayHit hit = tracer.trace(p, n, 200.0);
    ASSERT_EQ(hit.surface, 0) << s;
    EXPECT_NEAR(hit.distance, sheet.wrapSpacing(), 0.03 * sheet.wrapSpacing()) << s;
    ++inner;
  }
  EXPECT_GT(inner, 10);
  // From the outermost wrap outwards: nothing.
  const double sOuter = sheet.length() - 50.0;
  EXPECT_EQ(tracer.trace(sheet.point(sOuter, 100.0), sheet.normal(sOuter), 200.0).surface, -1);
}

TEST(SurfaceTracer, TracesIdenticallyFromSeveralThreads) {
  const segment::Mesh cyl = test::makeCylinderPatch(60, 20, 30.0, 3.0, 40.0);
  const segment::Mesh plane = planeAt(-5.0);
  const SurfaceTracer tracer({&cyl, &plane});
  std::vector<Vec3d> origins, directions;
  for (int i = 0; i < 2000; ++i) {
    origins.push_back({std::sin(i * 0.37) * 20.0, 5.0 + (i % 30), 15.0 + std::cos(i * 0.11) * 10.0});
    directions.push_back({std::cos(i * 0.7), 0.1 * std::sin(i * 0.3), std::sin(i * 0.7)});
  }
  auto run = [&](std::vector<RayHit>& out) {
    out.resize(origins.size());
    tracer.trace(origins.data(), directions.data(), origins.size(), 500.0, out.data());
  };
  std::vector<RayHit> a, b, c;
  run(a);
  std::thread t1(run, std::ref(b)), t2(run, std::ref(c));
  t1.join();
  t2.join();
  int hits = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a[i].distance, b[i].distance);
    ASSERT_EQ(a[i].face, c[i].face);
    hits += a[i].surface >= 0 ? 1 : 0;
  }
  EXPECT_GT(hits, 100);
}

TEST(SurfaceTracer, RejectsBadMeshesAndCanBeCancelled) {
  segment::Mesh bad = planeAt(0.0);
  bad.positions[7].y = NAN;
  test::expectError([&] { SurfaceTracer t({&bad}); }, Status::InvalidInput, {"surface 0", "vertex 7", "non-finite"});
  const segment::Mesh empty;
  test::expectError([&] { SurfaceTracer t({&empty}); }, Status::InvalidInput, {"no faces"});
  const segment::Mesh big = test::makeGrid(300, 300, 1.0);
  SurfaceTracerOptions options;
  options.progress = Progress([](double, std::string_view) { return false; });
  test::expectError([&] { SurfaceTracer t({&big}, options); }, Status::Cancelled, {});
  options.progress = Progress();
  options.selfOffset = -1.0;
  test::expectError([&] { SurfaceTracer t({&big}, options); }, Status::InvalidInput, {"selfOffset"});
}

}  // namespace
}  // namespace unfurl::texture
