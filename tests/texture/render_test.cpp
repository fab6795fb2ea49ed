// The render pipeline: known answers on a linear field, determinism across thread counts, TIFF
// output, cancel, bad input, and the phantom's text coming out where its ground truth says.

#include "unfurl/texture/render.hpp"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "test_support.hpp"
#include "unfurl/segment/phantom.hpp"
#include "unfurl/volume/phantom_volume.hpp"

namespace unfurl::texture {
namespace {

double field(double x, double y, double z) { return x + 2.0 * y + 3.0 * z; }

volume::Volume linearVolume() {
  volume::VolumeBuilder builder(40, 40, {});
  std::vector<float> slice(40 * 40);
  for (int z = 0; z < 40; ++z) {
    for (int y = 0; y < 40; ++y) {
      for (int x = 0; x < 40; ++x) slice[std::size_t(y) * 40 + std::size_t(x)] = float(field(x, y, z));
    }
    builder.addSlice(z, slice.data());
  }
  return builder.finish();
}

// A plane z = 20 over [2, 30]² with uv = (x, y).
struct Plane {
  segment::Mesh mesh;
  flatten::UvMap map;
};
Plane plane() {
  Plane p;
  p.mesh = test::makeGrid(14, 14, 2.0);
  for (Vec3d& v : p.mesh.positions) v = {v.x + 2.0, v.y + 2.0, 20.0};
  for (const Vec3d& v : p.mesh.positions) p.map.uv.push_back({v.x, v.y});
  p.map.min = {2.0, 2.0};
  p.map.max = {30.0, 30.0};
  return p;
}

std::vector<float> renderAll(const volume::Volume& v, const Plane& p, const RenderOptions& o,
                             RasterGrid* grid = nullptr) {
  std::vector<float> image;
  const RenderResult r = renderTiles(v, p.mesh, p.map, o, [&](const RenderedTile& t) {
    if (image.empty()) image.assign(std::size_t(28 * 28), -1.0f);
    for (int y = 0; y < t.rect.height; ++y) {
      for (int x = 0; x < t.rect.width; ++x) {
        image[std::size_t(t.rect.y0 + y) * 28 + std::size_t(t.rect.x0 + x)] =
            t.values[std::size_t(y) * t.rect.width + x];
      }
    }
  });
  if (grid) *grid = r.grid;
  return image;
}

TEST(Render, SamplesTheVolumeAtEachPixelsPointAndAlongTheNormal) {
  const volume::Volume v = linearVolume();
  const Plane p = plane();
  RenderOptions o;
  o.tileSize = 16;  // several tiles, clipped at the edges
  o.method = RenderMethod::Intersection;
  RasterGrid grid;
  const std::vector<float> surface = renderAll(v, p, o, &grid);
  ASSERT_EQ(grid.width, 28);
  ASSERT_EQ(grid.height, 28);
  o.method = RenderMethod::Composite;
  o.radius = 4.0;
  o.filter = Filter::Max;
  const std::vector<float> maxAlong = renderAll(v, p, o);
  o.filter = Filter::Mean;
  const std::vector<float> mean = renderAll(v, p, o);
  o.direction = 1;
  const std::vector<float> meanFront = renderAll(v, p, o);
  o.offset = -3.0;  // the window [−3, 1] along the normal
  const std::vector<float> meanShifted = renderAll(v, p, o);
  o.method = RenderMethod::Intersection;
  const std::vector<float> surfaceShifted = renderAll(v, p, o);
  for (int y = 0; y < 28; ++y) {
    for (int x = 0; x < 28; ++x) {
      const Vec2d uv = grid.pixelCentre(x, y);
      const std::size_t i = std::size_t(y) * 28 + std::size_t(x);
      ASSERT_NEAR(surface[i], field(uv.x, uv.y, 20.0), 2e-3) << x << " " << y;
      ASSERT_NEAR(maxAlong[i], field(uv.x, uv.y, 24.0), 2e-3);  // the normal is +z
      ASSERT_NEAR(mean[i], field(uv.x, uv.y, 20.0), 2e-3);
      ASSERT_NEAR(meanFront[i], field(uv.x, uv.y, 22.0), 2e-3);
      ASSERT_NEAR(meanShifted[i], field(uv.x, uv.y, 19.0), 2e-3);
      ASSERT_NEAR(surfaceShifted[i], field(uv.x, uv.y, 17.0), 2e-3);
    }
  }
}

TEST(Render, GivesTheSameValuesOnOneAndTwoThreads) {
  const volume::Volume v = linearVolume();
  const Plane p = plane();
  RenderOptions o;
  o.tileSize = 16;
  o.filter = Filter::TrimmedMean;
  o.interpolation = volume::Interpolation::Tricubic;
  std::vector<float> one, two;
  {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
    one = renderAll(v, p, o);
  }
  {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, 2);
    two = renderAll(v, p, o);
  }
  EXPECT_EQ(one, two);
}

// A source wrapping the rasterizer that records the serial stage's tile order and moves every
// point one voxel along +z in the parallel stage.
struct ShiftedSource : TileGeometrySource {
  const UvRasterizer& inner;
  std::vector<std::pair<int, int>> loaded;
  bool breakSizes = false;

  explicit ShiftedSource(const UvRasterizer& r) : inner(r) {}
  const RasterGrid& grid() const noexcept override { return inner.grid(); }
  std::shared_ptr<const void> loadTile(int tx, int ty) override {
    loaded.emplace_back(tx, ty);
    return std::make_shared<int>(ty);
  }
  void fillTile(int tx, int ty, const void* token, TileGeometry& out) const override {
    if (token == nullptr || *static_cast<const int*>(token) != ty) throw InternalError("not my token");
    inner.rasterizeTile(tx, ty, out);
    for (Vec3d& p : out.point) p.z += 1.0;
    if (breakSizes) out.normal.pop_back();
  }
};

TEST(Render, TakesItsGeometryFromAnyTileSource) {
  const volume::Volume v = linearVolume();
  const Plane p = plane();
  RenderOptions o;
  o.tileSize = 16;
  o.method = RenderMethod::Intersection;
  const UvRasterizer rasterizer(p.mesh, p.map, makeRasterGrid(p.map, 1.0, 16));
  ShiftedSource source(rasterizer);
  std::vector<float> image(28 * 28, -1.0f);
  const RenderResult r = renderTiles(v, source, o, [&](const RenderedTile& t) {
    for (int y = 0; y < t.rect.height; ++y) {
      for (int x = 0; x < t.rect.width; ++x) {
        image[std::size_t(t.rect.y0 + y) * 28 + std::size_t(t.rect.x0 + x)] =
            t.values[std::size_t(y) * t.rect.width + x];
      }
    }
  });
  EXPECT_EQ(r.coveredPixels, 28u * 28u);
  EXPECT_EQ(source.loaded, (std::vector<std::pair<int, int>>{{0, 0}, {1, 0}, {0, 1}, {1, 1}}));  // row-major
  for (int y = 0; y < 28; ++y) {
    for (int x = 0; x < 28; ++x) {
      const Vec2d uv = r.grid.pixelCentre(x, y);
      ASSERT_NEAR(image[std::size_t(y) * 28 + std::size_t(x)], field(uv.x, uv.y, 21.0), 2e-3);
    }
  }
  // The rasterizer itself is a source: the same values as the mesh overload.
  UvRasterizer plain(p.mesh, p.map, makeRasterGrid(p.map, 1.0, 16));
  std::vector<float> direct;
  renderTiles(v, plain, o, [&](const RenderedTile& t) {
    direct.insert(direct.end(), t.values, t.values + t.rect.width * t.rect.height);
  });
  std::vector<float> viaMesh;
  renderTiles(v, p.mesh, p.map, o, [&](const RenderedTile& t) {
    viaMesh.insert(viaMesh.end(), t.values, t.values + t.rect.width * t.rect.height);
  });
  EXPECT_EQ(direct, viaMesh);
  // A source that fills the wrong sizes is caught; clamping needs a mesh.
  source.breakSizes = true;
  test::expectError([&] { renderTiles(v, source, o, [](const RenderedTile&) {}); }, Status::Internal,
                    {"tile (0, 0)", "do not match"});
  o.clampToNeighbours = true;
  test::expectError([&] { renderTiles(v, plain, o, [](const RenderedTile&) {}); }, Status::InvalidInput, {"mesh"});
  o.clampToNeighbours = false;
  o.tileSize = 32;
  test::expectError([&] { renderToTiff(v, plain, o, "unused.tif"); }, Status::InvalidInput, {"16 px", "32 px"});
}

TEST(Render, WritesATiledTiffAndLeavesNothingWhenCancelled) {
  const volume::Volume v = linearVolume();
  const Plane p = plane();
  test::TempDir dir;
  RenderOptions o;
  o.tileSize = 16;
  o.method = RenderMethod::Intersection;
  TiffOutput out;
  out.sampleType = TileSampleType::Float32;
  out.maskPath = dir / "mask.tif";
  const RenderResult r = renderToTiff(v, p.mesh, p.map, o, dir / "plane.tif", out);
  EXPECT_EQ(r.coveredPixels, 28u * 28u);
  const ImageF mask = readTiffAsFloat(dir / "mask.tif");
  for (int y = 0; y < 28; ++y) {
    for (int x = 0; x < 28; ++x) ASSERT_EQ(mask.at(x, y), 255.0f);
  }
  out.maskPath.clear();
  std::filesystem::remove(dir / "mask.tif");
  TiffInfo info;
  const ImageF image = readTiffAsFloat(dir / "plane.tif", &info);
  ASSERT_EQ(image.width(), 28);
  EXPECT_EQ(info.metadata.values.at("unfurl:method"), "intersection");
  const std::vector<float> expected = renderAll(v, p, o);
  for (int y = 0; y < 28; ++y) {
    for (int x = 0; x < 28; ++x) ASSERT_EQ(image.at(x, y), expected[std::size_t(y) * 28 + std::size_t(x)]);
  }
  o.progress = Progress([](double f, std::string_view) { return f < 0.3; });
  test::expectError([&] { renderToTiff(v, p.mesh, p.map, o, dir / "cancelled.tif", out); }, Status::Cancelled, {});
  EXPECT_FALSE(std::filesystem::exists(dir / "cancelled.tif"));
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir.path()), {}), 1);
}

TEST(Render, WritesALayerStackOnePlanePerOffset) {
  const volume::Volume v = linearVolume();
  const Plane p = plane();
  test::TempDir dir;
  RenderOptions o;
  o.tileSize = 16;
  o.layers = 5;
  o.interval = 2.0;  // offsets −4, −2, 0, 2, 4 along +z
  TiffOutput out;
  out.sampleType = TileSampleType::Float32;
  const RenderResult r = renderLayersToTiff(v, p.mesh, p.map, o, dir / "layers", out);
  EXPECT_EQ(r.samples, 5u * 28u * 28u);
  for (int k = 0; k < 5; ++k) {
    char name[16];
    std::snprintf(name, sizeof name, "%02d.tif", k);
    TiffInfo info;
    const ImageF layer = readTiffAsFloat(dir / "layers" / name, &info);
    EXPECT_EQ(info.metadata.values.at("unfurl:method"), "layers");
    for (int y = 0; y < 28; y += 3) {
      for (int x = 0; x < 28; x += 3) {
        const Vec2d uv = r.grid.pixelCentre(x, y);
        ASSERT_NEAR(layer.at(x, y), field(uv.x, uv.y, 20.0 + 2.0 * (k - 2)), 2e-3) << k;
      }
    }
  }
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir / "layers"), {}), 5);
}

TEST(Render, RejectsMeshesOutsideTheVolumeAndBadOptions) {
  const volume::Volume v = linearVolume();
  Plane p = plane();
  RenderOptions o;
  for (Vec3d& x : p.mesh.positions) x = x * 100.0;  // a mesh in another unit
  test::expectError([&] { renderTiles(v, p.mesh, p.map, o, [](const RenderedTile&) {}); }, Status::InvalidInput,
                    {"outside the volume", "another space or scale"});
  p = plane();
  o.interval = 0.0;
  test::expectError([&] { renderTiles(v, p.mesh, p.map, o, [](const RenderedTile&) {}); }, Status::InvalidInput,
                    {"interval"});
  test::expectError([] { parseRenderMethod("splat"); }, Status::InvalidInput, {"splat", "composite"});
}

TEST(Render, ThePhantomsTextAppearsWhereItsGroundTruthSays) {
  volume::PhantomVolumeParams params;
  params.sheet.turns = 1.5;
  params.sheet.innerRadius = 30.0;
  params.sheet.outerRadius = 90.0;
  params.sheet.height = 64.0;
  params.sheet.center = {100.0, 100.0, 6.0};
  params.text.columnWidth = 120.0;
  params.text.columnGap = 24.0;
  params.text.marginStart = 16.0;
  params.text.marginEnd = 16.0;
  params.text.marginTop = 6.0;
  params.text.marginBottom = 6.0;
  const volume::PhantomVolume phantom = volume::makePhantomVolume(params);
  const segment::SpiralSheet sheet(params.sheet);
  segment::PhantomSegmentOptions segOptions;
  segOptions.segmentWidth = 200.0;
  segOptions.marginTop = segOptions.marginBottom = 2.0;
  const auto segments = segment::makePhantomSegments(sheet, segOptions);
  ASSERT_FALSE(segments.empty());
  const auto& seg = segments[1];
  // The sheet is developable: its ground-truth coordinates are an exact flattening.
  flatten::UvMap map;
  map.uv = seg.sheetCoords;
  map.min = {seg.s0, seg.h0};
  map.max = {seg.s1, seg.h1};
  // The ink band: the segment follows the mid-surface, the ink lies in [thickness/2, thickness/2 + ink].
  RenderOptions o;
  o.filter = Filter::Mean;
  o.offset = params.thickness / 2.0 + params.inkThickness / 2.0;
  o.radius = 1.0;
  o.interval = 0.5;
  Correlation correlation;
  const RasterGrid grid = makeRasterGrid(map, 1.0, 256);
  renderTiles(phantom.volume, seg.mesh, map, o, [&](const RenderedTile& t) {
    for (int y = 0; y < t.rect.height; ++y) {
      for (int x = 0; x < t.rect.width; ++x) {
        const std::size_t i = std::size_t(y) * t.rect.width + x;
        if (!t.mask[i]) continue;
        const Vec2d sh = grid.pixelCentre(t.rect.x0 + x, t.rect.y0 + y);
        const int gx = int(std::floor(sh.x)), gy = int(params.sheet.height - std::floor(sh.y) - 1);
        correlation.add(t.values[i], phantom.inkImage.at(gx, gy) > 0 ? 1.0 : 0.0);
      }
    }
  });
  ASSERT_GT(correlation.n, 5000u);
  const double ncc = correlation.value();
  // 0.96 here: the text is aligned and upright; noise and the ink's 1-voxel edges keep it below 1.
  EXPECT_GT(ncc, 0.95) << "normalized cross-correlation of the render with the ground-truth ink";
}

}  // namespace
}  // namespace unfurl::texture
