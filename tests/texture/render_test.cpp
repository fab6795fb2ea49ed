// The render pipeline: known answers on a linear field, determinism across thread counts (values
// and file bytes), TIFF and EXR output, multi-part EXR layer stacks, sheet-spacing maps, cancel,
// bad input, and the phantom's text and wrap spacing coming out where its ground truth says.

#include "unfurl/texture/render.hpp"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "phantom_fixtures.hpp"
#include "render_fixtures.hpp"
#include "test_support.hpp"
#include "tiled_image_fixtures.hpp"
#include "unfurl/phantom/phantom_volume.hpp"
#include "unfurl/phantom/sheet.hpp"

namespace unfurl::texture {
namespace {

using test::linearField;
volume::Volume linearVolume() { return test::linearVolume(); }

using Plane = test::FlatSegment;
Plane plane() { return test::linearPlane(); }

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

/// The linear volume and the plane in it, a temporary folder, 16-pixel tiles and default outputs.
class RenderPlane : public testing::Test {
protected:
  RenderPlane() { o.tileSize = 16; }

  /// Renders the plane by intersection to dir / file with `out` and expects every pixel covered.
  RenderResult renderIntersection(const std::string& file) {
    o.method = RenderMethod::Intersection;
    const RenderResult r = renderToImage(v, p.mesh, p.map, o, dir / file, out);
    EXPECT_EQ(r.coveredPixels, 28u * 28u);
    return r;
  }

  const volume::Volume v = linearVolume();
  const Plane p = plane();
  test::TempDir dir;
  RenderOptions o;
  RenderOutput out;
};

TEST_F(RenderPlane, SamplesTheVolumeAtEachPixelsPointAndAlongTheNormal) {
  // 16-pixel tiles: several tiles, clipped at the edges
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
      ASSERT_NEAR(surface[i], linearField(uv.x, uv.y, 20.0), 2e-3) << x << " " << y;
      ASSERT_NEAR(maxAlong[i], linearField(uv.x, uv.y, 24.0), 2e-3);  // the normal is +z
      ASSERT_NEAR(mean[i], linearField(uv.x, uv.y, 20.0), 2e-3);
      ASSERT_NEAR(meanFront[i], linearField(uv.x, uv.y, 22.0), 2e-3);
      ASSERT_NEAR(meanShifted[i], linearField(uv.x, uv.y, 19.0), 2e-3);
      ASSERT_NEAR(surfaceShifted[i], linearField(uv.x, uv.y, 17.0), 2e-3);
    }
  }
}

TEST(Render, APointRendererGivesThePixelsValues) {
  const volume::Volume v = linearVolume();
  const Plane p = plane();
  RenderOptions o;
  o.radius = 3.0;
  o.filter = Filter::Mean;
  o.direction = 1;
  o.offset = -1.0;
  RasterGrid grid;
  const std::vector<float> image = renderAll(v, p, o, &grid);
  PointRenderer point(v, o);
  EXPECT_EQ(point.samplesPerPoint(), 4u);
  for (int y = 0; y < 28; y += 5) {
    for (int x = 0; x < 28; x += 5) {
      const Vec2d uv = grid.pixelCentre(x, y);
      EXPECT_FLOAT_EQ(point({uv.x, uv.y, 20.0}, {0.0, 0.0, 1.0}), image[std::size_t(y) * 28 + std::size_t(x)]);
    }
  }
  o.method = RenderMethod::Layers;
  test::expectError([&] { PointRenderer(v, o); }, Status::InvalidInput, {"point renderer"});
}

TEST_F(RenderPlane, ReportsTilesDoneAndTheirRate) {
  // 16-pixel tiles: 2 x 2 tiles
  std::vector<std::string> stages;
  o.progress = Progress([&](double, std::string_view stage) {
    stages.emplace_back(stage);
    return true;
  });
  renderAll(v, p, o);
  ASSERT_FALSE(stages.empty());
  EXPECT_EQ(stages.back().rfind("render 4/4 tiles, ", 0), 0u) << stages.back();
  EXPECT_NE(stages.back().find(" tiles/s"), std::string::npos) << stages.back();
}

TEST(Render, AConstantVolumeRendersConstantWithEveryFilterAndInterpolation) {
  volume::VolumeBuilder builder(40, 40, {});
  const std::vector<float> slice(40 * 40, 7.5f);
  for (int z = 0; z < 40; ++z) builder.addSlice(z, slice.data());
  const volume::Volume v = builder.finish();
  const Plane p = plane();
  for (const Filter filter : {Filter::Max, Filter::Min, Filter::Mean, Filter::Median, Filter::TrimmedMean}) {
    for (const auto interpolation :
         {volume::Interpolation::Nearest, volume::Interpolation::Trilinear, volume::Interpolation::Tricubic}) {
      RenderOptions o;
      o.tileSize = 16;
      o.radius = 4.0;
      o.filter = filter;
      o.interpolation = interpolation;
      for (const float value : renderAll(v, p, o)) ASSERT_FLOAT_EQ(value, 7.5f) << filterName(filter);
    }
  }
}

TEST_F(RenderPlane, GivesTheSameValuesOnOneAndTwoThreads) {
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

TEST_F(RenderPlane, TakesItsGeometryFromAnyTileSource) {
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
      ASSERT_NEAR(image[std::size_t(y) * 28 + std::size_t(x)], linearField(uv.x, uv.y, 21.0), 2e-3);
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
                    {"filled tile (", "do not match"});  // whichever tile a thread reaches first
  o.clampToNeighbours = true;
  test::expectError([&] { renderTiles(v, plain, o, [](const RenderedTile&) {}); }, Status::InvalidInput, {"mesh"});
  o.clampToNeighbours = false;
  o.tileSize = 32;
  test::expectError([&] { renderToImage(v, plain, o, "unused.tif"); }, Status::InvalidInput, {"16 px", "32 px"});
}

TEST_F(RenderPlane, WritesATiledTiffAndLeavesNothingWhenCancelled) {
  out.sampleType = TileSampleType::Float32;
  out.maskPath = dir / "mask.tif";
  renderIntersection("plane.tif");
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
  test::expectError([&] { renderToImage(v, p.mesh, p.map, o, dir / "cancelled.tif", out); }, Status::Cancelled, {});
  EXPECT_FALSE(std::filesystem::exists(dir / "cancelled.tif"));
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir.path()), {}), 1);
}

TEST_F(RenderPlane, WritesALayerStackOnePlanePerOffset) {
  o.layers = 5;
  o.interval = 2.0;  // offsets −4, −2, 0, 2, 4 along +z
  out.sampleType = TileSampleType::Float32;
  const RenderResult r = renderLayers(v, p.mesh, p.map, o, dir / "layers", out);
  EXPECT_EQ(r.samples, 5u * 28u * 28u);
  for (int k = 0; k < 5; ++k) {
    char name[16];
    std::snprintf(name, sizeof name, "%02d.tif", k);
    TiffInfo info;
    const ImageF layer = readTiffAsFloat(dir / "layers" / name, &info);
    EXPECT_EQ(info.metadata.values.at("unfurl:method"), "layers");
    EXPECT_EQ(std::stod(info.metadata.values.at("unfurl:layer_offset")), 2.0 * (k - 2));
    for (int y = 0; y < 28; y += 3) {
      for (int x = 0; x < 28; x += 3) {
        const Vec2d uv = r.grid.pixelCentre(x, y);
        ASSERT_NEAR(layer.at(x, y), linearField(uv.x, uv.y, 20.0 + 2.0 * (k - 2)), 2e-3) << k;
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
  for (Vec3d& x : p.mesh.positions) x = x * 1e-4 + Vec3d{5.0, 5.0, 5.0};  // in mm, say: inside but tiny
  test::expectError([&] { renderTiles(v, p.mesh, p.map, o, [](const RenderedTile&) {}); }, Status::InvalidInput,
                    {"faces average", "another unit"});
  p = plane();
  o.interval = 0.0;
  test::expectError([&] { renderTiles(v, p.mesh, p.map, o, [](const RenderedTile&) {}); }, Status::InvalidInput,
                    {"interval"});
  test::expectError([] { parseRenderMethod("splat"); }, Status::InvalidInput, {"splat", "composite"});
}

// A plane z = height over [x0, x1] × [2, 30] (2-voxel grid): a neighbouring surface.
segment::Mesh planeAt(double height, double x0, double x1) {
  segment::Mesh m = test::makeGrid(int(std::lround((x1 - x0) / 2.0)), 14, 2.0);
  for (Vec3d& v : m.positions) v = {v.x + x0, v.y + 2.0, height};
  return m;
}

bool sameBits(const ImageF& a, const ImageF& b) {
  return a.width() == b.width() && a.height() == b.height() &&
         std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0;
}

TEST_F(RenderPlane, WritesATiledExrHoldingTheRawValuesAsHalfOrFloat) {
  // out: the default, EXR half
  out.exrCompression = ExrCompression::Piz;
  out.previewPath = dir / "plane.png";
  const RenderResult r = renderIntersection("plane.exr");
  EXPECT_TRUE(std::filesystem::exists(dir / "plane.png"));
  ExrInfo info;
  const ImageF half = readExr(dir / "plane.exr", &info);
  EXPECT_EQ(info.sampleType, TileSampleType::Float16);
  EXPECT_EQ(info.compression, ExrCompression::Piz);
  EXPECT_EQ(info.tileWidth, 16);
  EXPECT_EQ(info.metadata.values.at("unfurl:method"), "intersection");
  EXPECT_EQ(info.metadata.values.count("unfurl:value_range"), 0u);  // raw values, no mapping
  ASSERT_EQ(half.width(), 28);
  ASSERT_EQ(half.height(), 28);
  out.sampleType = TileSampleType::Float32;
  out.exrCompression = ExrCompression::Zip;
  out.previewPath.clear();
  renderToImage(v, p.mesh, p.map, o, dir / "plane_f.EXR", out);  // the extension in any case
  const ImageF full = readExr(dir / "plane_f.EXR", &info);
  EXPECT_EQ(info.sampleType, TileSampleType::Float32);
  const std::vector<float> expected = renderAll(v, p, o);
  for (int y = 0; y < 28; ++y) {
    for (int x = 0; x < 28; ++x) {
      const Vec2d uv = r.grid.pixelCentre(x, y);
      const double f = linearField(uv.x, uv.y, 20.0);  // 66 to 150: half keeps 11 significant bits
      ASSERT_NEAR(half.at(x, y), f, std::ldexp(f, -11) + 2e-3) << x << " " << y;
      ASSERT_NEAR(full.at(x, y), f, 2e-3);
      ASSERT_EQ(full.at(x, y), expected[std::size_t(y) * 28 + std::size_t(x)]);
    }
  }
}

TEST_F(RenderPlane, RejectsUnknownExtensionsSampleTypesTheFormatCannotHoldAndSharedPaths) {
  o.method = RenderMethod::Intersection;
  test::expectError([&] { renderToImage(v, p.mesh, p.map, o, dir / "plane.png", out); }, Status::InvalidInput,
                    {"plane.png", "unknown image extension '.png'", ".tif, .tiff, .exr or .zarr"});
  test::expectError([&] { renderToImage(v, p.mesh, p.map, o, dir / "plane", out); }, Status::InvalidInput,
                    {"plane", "unknown image extension"});
  out.sampleType = TileSampleType::UInt16;
  test::expectError([&] { renderToImage(v, p.mesh, p.map, o, dir / "plane.exr", out); }, Status::InvalidInput,
                    {"plane.exr", "uint16", "EXR"});
  test::expectError([&] { renderLayers(v, p.mesh, p.map, o, dir / "stack.exr", out); }, Status::InvalidInput,
                    {"stack.exr", "uint16"});
  out.sampleType = TileSampleType::Float16;
  test::expectError([&] { renderToImage(v, p.mesh, p.map, o, dir / "plane.tif", out); }, Status::InvalidInput,
                    {"plane.tif", "half", "TIFF"});
  out.sampleType.reset();
  out.maskPath = dir / "mask.exr";
  test::expectError([&] { renderToImage(v, p.mesh, p.map, o, dir / "plane.tif", out); }, Status::InvalidInput,
                    {"mask.exr", "8-bit TIFF"});
  out.maskPath.clear();
  out.spacingPath = dir / "spacing.png";
  test::expectError([&] { renderToImage(v, p.mesh, p.map, o, dir / "plane.tif", out); }, Status::InvalidInput,
                    {"spacing.png", "unknown image extension"});
  out.spacingPath = dir / "." / "plane.tif";
  test::expectError([&] { renderToImage(v, p.mesh, p.map, o, dir / "plane.tif", out); }, Status::InvalidInput,
                    {"plane.tif", "spacing map and the output name the same file"});
  out.spacingPath = dir / "stack" / "01.tif";
  test::expectError([&] { renderLayers(v, p.mesh, p.map, o, dir / "stack", out); }, Status::InvalidInput,
                    {"01.tif", "same file"});
  out.spacingPath.clear();
  test::expectError([&] { renderLayers(v, p.mesh, p.map, o, dir / "stack.tif", out); }, Status::InvalidInput,
                    {"stack.tif", "folder", ".exr"});
  o.spacingMaxDistance = 0.0;
  out.spacingPath = dir / "spacing.tif";
  test::expectError([&] { renderToImage(v, p.mesh, p.map, o, dir / "plane.tif", out); }, Status::InvalidInput,
                    {"spacingMaxDistance"});
  o.spacingMaxDistance = 10.0;
  o.neighbours = {nullptr};
  test::expectError([&] { renderToImage(v, p.mesh, p.map, o, dir / "plane.tif", out); }, Status::InvalidInput,
                    {"neighbour", "null"});
  EXPECT_TRUE(std::filesystem::is_empty(dir.path()));
}

TEST_F(RenderPlane, CancelledExrRendersLeaveNoFileAndNoTemporary) {
  const segment::Mesh above = planeAt(26.5, 2.0, 18.0);
  o.layers = 3;
  o.neighbours = {&above};
  o.progress = Progress([](double f, std::string_view) { return f < 0.3; });
  out.maskPath = dir / "mask.tif";
  out.spacingPath = dir / "spacing.exr";
  out.spacingBackPath = dir / "back.tif";
  out.previewPath = dir / "preview.png";
  test::expectError([&] { renderToImage(v, p.mesh, p.map, o, dir / "cancelled.exr", out); }, Status::Cancelled, {});
  test::expectError([&] { renderLayers(v, p.mesh, p.map, o, dir / "cancelled_stack.exr", out); }, Status::Cancelled,
                    {});
  EXPECT_TRUE(std::filesystem::is_empty(dir.path()));
}

TEST_F(RenderPlane, WritesALayerStackAsOneMultiPartExrInLayerOrder) {
  o.layers = 5;
  o.interval = 2.0;  // offsets −4, −2, 0, 2, 4 along +z
  out.sampleType = TileSampleType::Float32;
  out.maskPath = dir / "mask.tif";
  const RenderResult r = renderLayers(v, p.mesh, p.map, o, dir / "stack.exr", out);
  EXPECT_EQ(r.samples, 5u * 28u * 28u);
  for (int k = 0; k < 5; ++k) {
    SCOPED_TRACE(k);
    ExrInfo info;
    const ImageF layer = test::readLayerPart(dir / "stack.exr", k, 5, info);
    EXPECT_EQ(info.sampleType, TileSampleType::Float32);
    EXPECT_EQ(info.metadata.values.at("unfurl:method"), "layers");
    EXPECT_EQ(std::stod(info.metadata.values.at("unfurl:layer_offset")), 2.0 * (k - 2));
    for (int y = 0; y < 28; ++y) {
      for (int x = 0; x < 28; ++x) {
        const Vec2d uv = r.grid.pixelCentre(x, y);
        ASSERT_NEAR(layer.at(x, y), linearField(uv.x, uv.y, 20.0 + 2.0 * (k - 2)), 2e-3) << x << " " << y;
      }
    }
  }
  EXPECT_EQ(readTiffAsFloat(dir / "mask.tif").at(5, 5), 255.0f);
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir.path()), {}), 2);
}

TEST_F(RenderPlane, SpacingMapsOfParallelPlanesAreTheirDistanceAndNanWhereTheRaysMiss) {
  // 6.5 voxels above over x < 18, 7.25 below over x > 10 (pixel centres are at half voxels).
  const segment::Mesh above = planeAt(26.5, 2.0, 18.0), below = planeAt(12.75, 10.0, 30.0);
  o.method = RenderMethod::Intersection;
  o.neighbours = {&above, &below};
  out.spacingPath = dir / "spacing.tif";
  out.spacingBackPath = dir / "back.exr";
  int observed = 0;
  out.observer = [&](const RenderedTile& t) { observed += t.spacing != nullptr && t.spacingBack != nullptr; };
  const RenderResult r = renderToImage(v, p.mesh, p.map, o, dir / "plane.tif", out);
  EXPECT_EQ(observed, 4);
  EXPECT_EQ(r.spacingHits, 16u * 28u);      // centres x = 2.5 … 17.5
  EXPECT_EQ(r.spacingBackHits, 20u * 28u);  // centres x = 10.5 … 29.5
  TiffInfo tiffInfo;
  const ImageF up = readTiffAsFloat(dir / "spacing.tif", &tiffInfo);
  EXPECT_EQ(tiffInfo.sampleType, TileSampleType::Float32);
  EXPECT_NE(tiffInfo.metadata.values.at("unfurl:quantity").find("+normal"), std::string::npos);
  ExrInfo exrInfo;
  const ImageF down = readExr(dir / "back.exr", &exrInfo);
  EXPECT_EQ(exrInfo.sampleType, TileSampleType::Float32);
  for (int y = 0; y < 28; ++y) {
    for (int x = 0; x < 28; ++x) {
      const double u = r.grid.pixelCentre(x, y).x;
      if (u < 18.0) {
        ASSERT_NEAR(up.at(x, y), 6.5, 1e-4) << x << " " << y;
      } else {
        ASSERT_TRUE(std::isnan(up.at(x, y))) << x << " " << y;
      }
      if (u > 10.0) {
        ASSERT_NEAR(down.at(x, y), 7.25, 1e-4) << x << " " << y;
      } else {
        ASSERT_TRUE(std::isnan(down.at(x, y))) << x << " " << y;
      }
    }
  }
  // The rays' reach: the plane 7.25 below is out of reach of 7 voxels.
  o.spacingMaxDistance = 7.0;
  o.traceSpacing = true;
  std::uint64_t hits = 0, backHits = 0, nans = 0;
  const RenderResult near = renderTiles(v, p.mesh, p.map, o, [&](const RenderedTile& t) {
    for (int i = 0; i < t.rect.width * t.rect.height; ++i) {
      hits += std::abs(t.spacing[i] - 6.5f) < 1e-4f;
      backHits += !std::isnan(t.spacingBack[i]);
      nans += std::isnan(t.spacing[i]);
    }
  });
  EXPECT_EQ(near.spacingHits, 16u * 28u);
  EXPECT_EQ(near.spacingBackHits, 0u);
  EXPECT_EQ(backHits, 0u);
  EXPECT_EQ(hits + nans, 28u * 28u);
  // No spacing asked: no planes.
  o.traceSpacing = false;
  renderTiles(v, p.mesh, p.map, o, [&](const RenderedTile& t) { EXPECT_EQ(t.spacing, nullptr); });
}

TEST_F(RenderPlane, ClampsTheSamplesBeforeANeighbourSurface) {
  const segment::Mesh above = planeAt(26.5, 2.0, 18.0);
  o.radius = 8.0;
  o.direction = 1;
  o.filter = Filter::Max;
  o.clampToNeighbours = true;
  o.neighbourMargin = 1.0;
  o.neighbours = {&above};
  RasterGrid grid;
  const std::vector<float> clamped = renderAll(v, p, o, &grid);
  for (int y = 0; y < 28; ++y) {
    for (int x = 0; x < 28; ++x) {
      const Vec2d uv = grid.pixelCentre(x, y);
      // Under the neighbour: offsets up to 6.5 − 1 (5 at step 1); elsewhere the whole radius.
      const double top = uv.x < 18.0 ? 25.0 : 28.0;
      ASSERT_NEAR(clamped[std::size_t(y) * 28 + std::size_t(x)], linearField(uv.x, uv.y, top), 2e-3) << x << " " << y;
    }
  }
}

TEST_F(RenderPlane, WritesIdenticalBytesOnOneAndTwoThreads) {
  const segment::Mesh above = planeAt(26.5, 2.0, 18.0);
  o.filter = Filter::Median;
  o.radius = 3.0;
  o.layers = 4;
  o.neighbours = {&above};
  for (int threads : {1, 2}) {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, std::size_t(threads));
    const std::string n = std::to_string(threads);
    out.maskPath = dir / ("mask" + n + ".tif");
    out.spacingPath = dir / ("spacing" + n + ".exr");
    out.spacingBackPath = dir / ("back" + n + ".tif");
    out.previewPath = dir / ("preview" + n + ".png");
    renderToImage(v, p.mesh, p.map, o, dir / ("image" + n + ".tif"), out);
    out.maskPath.clear();
    out.spacingPath.clear();
    out.spacingBackPath.clear();
    out.previewPath.clear();
    renderToImage(v, p.mesh, p.map, o, dir / ("image" + n + ".exr"), out);
    renderLayers(v, p.mesh, p.map, o, dir / ("stack" + n + ".exr"), out);
  }
  for (const char* name : {"image", "mask", "spacing", "back", "preview", "stack"}) {
    for (const char* ext : {".tif", ".exr", ".png"}) {
      const std::filesystem::path one = dir / (std::string(name) + "1" + ext),
                                  two = dir / (std::string(name) + "2" + ext);
      if (!std::filesystem::exists(one)) continue;
      EXPECT_EQ(test::readFile(one), test::readFile(two)) << name << ext;
    }
  }
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir.path()), {}), 2 * 7);
  EXPECT_TRUE(sameBits(readExr(dir / "spacing1.exr"), readExr(dir / "spacing2.exr")));
}

// The spacing along the normal of a phantom segment to the neighbouring wraps' segments is the
// spiral's wrap spacing.
TEST(Render, SpacingOfThePhantomsWrapsIsItsWrapSpacing) {
  phantom::PhantomVolumeParams params;
  params.sheet.turns = 2.5;
  params.sheet.innerRadius = 30.0;
  params.sheet.outerRadius = 90.0;
  params.sheet.height = 40.0;
  params.sheet.waviness = 0.0;  // a pure Archimedean spiral: one spacing everywhere
  params.sheet.center = {100.0, 100.0, 6.0};
  params.text.marginTop = params.text.marginBottom = 4.0;
  const phantom::PhantomVolume phantom = phantom::makePhantomVolume(params);
  const phantom::SpiralSheet sheet(params.sheet);
  phantom::PhantomSegmentOptions segOptions;
  segOptions.segmentWidth = 150.0;
  segOptions.overlap = 30.0;
  segOptions.marginTop = segOptions.marginBottom = 2.0;
  const auto segments = phantom::makePhantomSegments(sheet, segOptions);
  ASSERT_GT(segments.size(), 4u);
  // Segment 2 (s in [240, 390]) has a wrap inside (s ≥ ~264) and outside it everywhere.
  const auto& seg = segments[2];
  RenderOptions o;
  o.method = RenderMethod::Intersection;
  for (const auto& other : segments) {  // the segments it does not overlap: the other wraps
    if (other.s1 <= seg.s0 || other.s0 >= seg.s1) o.neighbours.push_back(&other.mesh);
  }
  ASSERT_GE(o.neighbours.size(), 3u);
  // Farther than 1.5 wraps lies only the far side of the scroll, across its axis.
  const double spacing = sheet.wrapSpacing();
  ASSERT_NEAR(spacing, 24.0, 1e-9);
  o.spacingMaxDistance = 1.5 * spacing;
  o.traceSpacing = true;
  flatten::UvMap map;
  map.uv = seg.sheetCoords;
  map.min = {seg.s0, seg.h0};
  map.max = {seg.s1, seg.h1};
  std::uint64_t upWrong = 0, downWrong = 0;
  double upMax = 0.0, downMax = 0.0;
  const RenderResult r = renderTiles(phantom.volume, seg.mesh, map, o, [&](const RenderedTile& t) {
    for (int i = 0; i < t.rect.width * t.rect.height; ++i) {
      if (!t.mask[i]) continue;
      if (!std::isnan(t.spacing[i])) {
        upMax = std::max(upMax, std::abs(t.spacing[i] - spacing));
        upWrong += std::abs(t.spacing[i] - spacing) > 1.0;
      }
      if (!std::isnan(t.spacingBack[i])) {
        downMax = std::max(downMax, std::abs(t.spacingBack[i] - spacing));
        downWrong += std::abs(t.spacingBack[i] - spacing) > 1.0;
      }
    }
  });
  ASSERT_GT(r.coveredPixels, 4000u);
  EXPECT_EQ(upWrong, 0u) << "largest deviation " << upMax;
  EXPECT_EQ(downWrong, 0u) << "largest deviation " << downMax;
  EXPECT_GT(double(r.spacingHits), 0.95 * double(r.coveredPixels));      // the outer wrap covers it all
  EXPECT_GT(double(r.spacingBackHits), 0.75 * double(r.coveredPixels));  // the inner one from s ≈ 264 on
  EXPECT_LT(r.spacingBackHits, r.coveredPixels);                         // and misses before
}

TEST(Render, ThePhantomsTextAppearsWhereItsGroundTruthSays) {
  const phantom::PhantomVolumeParams params = test::smallPhantomParams(1.5, 30.0, 90.0, 100.0);
  const phantom::PhantomVolume phantom = phantom::makePhantomVolume(params);
  const phantom::SpiralSheet sheet(params.sheet);
  phantom::PhantomSegmentOptions segOptions;
  segOptions.segmentWidth = 200.0;
  segOptions.marginTop = segOptions.marginBottom = 2.0;
  const auto segments = phantom::makePhantomSegments(sheet, segOptions);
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
        const int gx = int(std::floor(sh.x)), gy = int(std::floor(sh.y));  // phantom::inkSheetPoint's inverse
        correlation.add(t.values[i], phantom.inkImage.at(gx, gy) > 0 ? 1.0 : 0.0);
      }
    }
  });
  ASSERT_GT(correlation.n, 5000u);
  const double ncc = correlation.value();
  // 0.96 here: the text is aligned and upright; noise and the ink's 1-voxel edges keep it below 1.
  EXPECT_GT(ncc, 0.95) << "normalized cross-correlation of the render with the ground-truth ink";
}

// Cancelled at any progress report (a few chosen at random over a full run's count), on 1 or 2
// threads, a render to TIFF (with its mask) or to a multi-part EXR stack stops with CancelledError
// and leaves no file, not even a temporary.
TEST_F(RenderPlane, CancelledAtAnyProgressReportLeavesNothing) {
  o.layers = 3;
  out.maskPath = dir / "mask.tif";
  // The number of reports of a full run of each (image with mask, layer stack).
  int totals[2] = {0, 0};
  for (int kind = 0; kind < 2; ++kind) {
    o.progress = Progress([&](double, std::string_view) { return ++totals[kind] > 0; });
    if (kind == 0) {
      renderToImage(v, p.mesh, p.map, o, dir / "image.tif", out);
    } else {
      renderLayers(v, p.mesh, p.map, o, dir / "stack.exr", out);
    }
    ASSERT_GE(totals[kind], 4);
  }
  for (const auto& e : std::filesystem::directory_iterator(dir.path())) std::filesystem::remove(e.path());
  std::mt19937 random(11);
  for (int trial = 0; trial < 8; ++trial) {
    const int kind = trial % 2, threads = 1 + (trial / 2) % 2;
    const int stopAt = std::uniform_int_distribution<int>(1, totals[kind])(random);
    SCOPED_TRACE(std::string(kind == 0 ? "image" : "stack") + ": cancel at report " + std::to_string(stopAt) + " of " +
                 std::to_string(totals[kind]) + ", " + std::to_string(threads) + " threads");
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, std::size_t(threads));
    std::atomic<int> seen{0};
    o.progress = Progress([&](double, std::string_view) { return ++seen < stopAt; });
    if (kind == 0) {
      test::expectError([&] { renderToImage(v, p.mesh, p.map, o, dir / "image.tif", out); }, Status::Cancelled, {});
    } else {
      test::expectError([&] { renderLayers(v, p.mesh, p.map, o, dir / "stack.exr", out); }, Status::Cancelled, {});
    }
    EXPECT_EQ(seen.load(), stopAt) << "reported after the cancel";
    EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir.path()), {}), 0);
  }
}

}  // namespace
}  // namespace unfurl::texture
