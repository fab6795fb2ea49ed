// The merge's composite: two sources of one plane agree with the field everywhere, the feather and
// stretch rules pick the right source, the same bytes for 1 and 2 threads, cancel leaves nothing.

#include "unfurl/merge/composite.hpp"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <functional>
#include <vector>

#include "render_fixtures.hpp"
#include "test_support.hpp"

namespace unfurl::merge {
namespace {
using namespace texture;  // the renderer the merge drives

using test::linearField;
volume::Volume linearVolume() { return test::linearVolume(110, 50, 30); }

// The faces of a 50 x 20 grid (spacing 2) whose centroid passes `keep`, moved to z = 20 and by
// (2, 2), with canvas uv = (x, y).
CompositeSource piece(segment::Mesh& out, const std::function<bool(const Vec3d&)>& keep) {
  out = test::submesh(test::makeGrid(50, 20, 2.0), keep);
  for (Vec3d& p : out.positions) p = p + Vec3d{2.0, 2.0, 20.0};
  CompositeSource s{&out, {}};
  for (const Vec3d& p : out.positions) s.canvasUv.push_back({p.x, p.y});
  return s;
}

struct Pair {
  segment::Mesh a, b;
  std::vector<CompositeSource> sources;
};
// [2, 62] and [42, 102] along x: the seam (equal distances to the two cut edges) at x = 52.
Pair pair() {
  Pair p;
  p.sources = {piece(p.a, [](Vec3d c) { return c.x < 60.0; }), piece(p.b, [](Vec3d c) { return c.x > 40.0; })};
  return p;
}

RenderOptions intersection() {
  RenderOptions o;
  o.method = RenderMethod::Intersection;
  o.tileSize = 32;
  return o;
}

TEST(Composite, TwoSourcesOfOnePlaneGiveTheFieldAndSplitAtTheSeam) {
  const volume::Volume v = linearVolume();
  const Pair p = pair();
  test::TempDir dir;
  RenderOutput out;
  out.sampleType = TileSampleType::Float32;
  CompositeOptions c;
  c.featherWidth = 0.0;
  c.sourceImagePath = dir / "from.tif";
  const CompositeResult r =
      renderComposite(v, p.sources, {2.0, 2.0}, {102.0, 42.0}, intersection(), c, dir / "merged.tif", out);
  ASSERT_EQ(r.render.grid.width, 100);
  ASSERT_EQ(r.render.grid.height, 40);
  EXPECT_EQ(r.render.coveredPixels, 4000u);
  const ImageF image = readTiffAsFloat(dir / "merged.tif");
  const ImageF from = readTiffAsFloat(dir / "from.tif");
  for (int y = 0; y < 40; ++y) {
    for (int x = 0; x < 100; ++x) {
      const Vec2d uv = r.render.grid.pixelCentre(x, y);
      ASSERT_NEAR(image.at(x, y), linearField(uv.x, uv.y, 20.0), 2e-3) << x << " " << y;
      // Away from the top and bottom edges (where both distances are the edge's), the deeper
      // source: A left of x = 52, B right of it.
      if (y >= 12 && y < 28 && std::abs(uv.x - 52.0) > 1.0) {
        ASSERT_EQ(from.at(x, y), uv.x < 52.0 ? 1.0f : 2.0f) << x << " " << y;
      }
    }
  }
  EXPECT_EQ(r.pixelsFrom[0] + r.pixelsFrom[1], 4000u);
  // A feathered seam blends two equal values: the same image.
  c.featherWidth = 6.0;
  c.sourceImagePath.clear();
  renderComposite(v, p.sources, {2.0, 2.0}, {102.0, 42.0}, intersection(), c, dir / "feathered.tif", out);
  const ImageF feathered = readTiffAsFloat(dir / "feathered.tif");
  for (int y = 0; y < 40; y += 3) {
    for (int x = 0; x < 100; x += 3) ASSERT_NEAR(feathered.at(x, y), image.at(x, y), 2e-3);
  }
}

TEST(Composite, LowerStretchPicksTheUndistortedSource) {
  const volume::Volume v = linearVolume();
  Pair p = pair();
  // B's canvas map stretched 30 % along x about x = 52: its L2 stretch exceeds A's (1) everywhere.
  for (Vec2d& uv : p.sources[1].canvasUv) uv.x = 52.0 + 1.3 * (uv.x - 52.0);
  test::TempDir dir;
  CompositeOptions c;
  c.mode = CompositeMode::LowerStretch;
  const CompositeResult r = renderComposite(v, p.sources, {2.0, 2.0}, {117.0, 42.0}, intersection(), c, dir / "m.tif");
  // Every pixel A covers comes from A: x < 62 (60 px of 115), and B only beyond.
  EXPECT_EQ(r.pixelsFrom[0], 60u * 40u);
  EXPECT_GT(r.pixelsFrom[1], 0u);
}

TEST(Composite, SameBytesOnOneAndTwoThreadsAndNothingLeftWhenCancelled) {
  const volume::Volume v = linearVolume();
  const Pair p = pair();
  test::TempDir dir;
  RenderOptions o;
  o.tileSize = 16;
  o.radius = 3.0;
  CompositeOptions c;
  for (const int threads : {1, 2}) {
    tbb::global_control g(tbb::global_control::max_allowed_parallelism, std::size_t(threads));
    std::string suffix = std::to_string(threads);
    suffix += ".tif";
    c.sourceImagePath = dir / ("from" + suffix);
    renderComposite(v, p.sources, {2.0, 2.0}, {102.0, 42.0}, o, c, dir / ("m" + suffix));
  }
  EXPECT_TRUE(test::readFile(dir / "m1.tif") == test::readFile(dir / "m2.tif"));
  EXPECT_TRUE(test::readFile(dir / "from1.tif") == test::readFile(dir / "from2.tif"));
  int calls = 0;
  o.progress = Progress([&](double, std::string_view) { return ++calls < 3; });
  c.sourceImagePath = dir / "cancelled_from.tif";
  test::expectError(
      [&] {
        renderComposite(v, p.sources, {2.0, 2.0}, {102.0, 42.0}, o, c, dir / "cancelled.tif");
      },
      Status::Cancelled, {});
  std::size_t files = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir.path())) files += e.path().filename() != "" ? 1 : 0;
  EXPECT_EQ(files, 4u);  // m1, m2, from1, from2: no cancelled output, no temporary
  o.method = RenderMethod::Layers;
  test::expectError(
      [&] {
        renderComposite(v, p.sources, {2.0, 2.0}, {102.0, 42.0}, o, {}, dir / "x.tif");
      },
      Status::InvalidInput, {"layers"});
}

}  // namespace
}  // namespace unfurl::merge
