// Rendering from a per-pixel map: the round trip mesh → exportPpm → render equals rendering the mesh
// (plane and curved patch, every method), the band-wise source, and the failures: a point outside
// the volume names its pixel, a truncated map names the file, a cancelled render leaves nothing.

#include "unfurl/texture/ppm_render.hpp"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <vector>

#include "render_fixtures.hpp"
#include "test_support.hpp"

namespace unfurl::texture {
namespace {

namespace fs = std::filesystem;

using test::linearField;
volume::Volume linearVolume() { return test::linearVolume(); }

using Segment = test::FlatSegment;

// render_test.cpp's plane with one face removed, so that some pixels are uncovered.
Segment plane() {
  Segment s = test::linearPlane();
  s.mesh.faces.erase(s.mesh.faces.begin() + 100);
  return s;
}

// A cylinder patch (radius 15, 1.2 rad, 24 high, axis along y) with its exact vertex normals, so the
// rasterizer interpolates them; uv = (arc length, y), developable. One face removed.
Segment cylinder() {
  const int nu = 12, nv = 12;
  const double radius = 15.0, angle = 1.2, height = 24.0;
  Segment s;
  s.mesh = test::makeCylinderPatch(nu, nv, radius, angle, height);
  for (std::size_t v = 0; v < s.mesh.positions.size(); ++v) {
    const int i = int(v % std::size_t(nu + 1)), j = int(v / std::size_t(nu + 1));
    const double theta = angle * i / nu;
    s.mesh.positions[v] += Vec3d{8.0, 4.0, 10.0};
    s.mesh.normals.push_back({-std::sin(theta), 0.0, std::cos(theta)});  // the faces' side (+z at θ = 0)
    s.map.uv.push_back({radius * theta, height * j / nv});
  }
  s.map.min = {0.0, 0.0};
  s.map.max = {radius * angle, height};
  s.mesh.faces.erase(s.mesh.faces.begin() + 37);
  return s;
}

// A whole render assembled from its tiles.
struct Picture {
  int width = 0, height = 0, layers = 1;
  std::vector<float> values;       // layers planes of width × height
  std::vector<std::uint8_t> mask;  // width × height
  std::vector<Vec3d> normals;      // the geometry's normal per pixel
  RenderResult result;
};

template <class Render>
Picture collect(Render&& render) {
  struct Tile {
    PixelRect rect;
    int layers;
    std::vector<float> values;
    std::vector<std::uint8_t> mask;
    std::vector<Vec3d> normals;
  };
  std::vector<Tile> tiles;
  Picture p;
  p.result = render([&](const RenderedTile& t) {
    const std::size_t n = std::size_t(t.rect.width) * std::size_t(t.rect.height);
    tiles.push_back({t.rect, t.layerCount, std::vector<float>(t.values, t.values + n * std::size_t(t.layerCount)),
                     std::vector<std::uint8_t>(t.mask, t.mask + n), t.geometry->normal});
  });
  p.width = p.result.grid.width;
  p.height = p.result.grid.height;
  p.layers = tiles.empty() ? 1 : tiles.front().layers;
  const std::size_t plane = std::size_t(p.width) * std::size_t(p.height);
  p.values.assign(plane * std::size_t(p.layers), -1.0f);
  p.mask.assign(plane, 2);
  p.normals.assign(plane, Vec3d{});
  for (const Tile& t : tiles) {
    const std::size_t n = std::size_t(t.rect.width) * std::size_t(t.rect.height);
    for (int y = 0; y < t.rect.height; ++y) {
      for (int x = 0; x < t.rect.width; ++x) {
        const std::size_t i = std::size_t(y) * std::size_t(t.rect.width) + std::size_t(x);
        const std::size_t j = std::size_t(t.rect.y0 + y) * std::size_t(p.width) + std::size_t(t.rect.x0 + x);
        for (int k = 0; k < t.layers; ++k) p.values[std::size_t(k) * plane + j] = t.values[std::size_t(k) * n + i];
        p.mask[j] = t.mask[i];
        p.normals[j] = t.normals[i];
      }
    }
  }
  return p;
}

Picture renderMesh(const volume::Volume& v, const Segment& s, const RenderOptions& o) {
  return collect([&](const auto& sink) { return renderTiles(v, s.mesh, s.map, o, sink); });
}
Picture renderMap(const volume::Volume& v, const fs::path& ppm, const RenderOptions& o) {
  return collect([&](const auto& sink) { return renderPpmTiles(v, ppm, o, sink); });
}

// Same size, same mask, values equal within float rounding.
void expectSameRender(const Picture& a, const Picture& b) {
  ASSERT_EQ(a.width, b.width);
  ASSERT_EQ(a.height, b.height);
  ASSERT_EQ(a.layers, b.layers);
  EXPECT_EQ(a.mask, b.mask);
  EXPECT_EQ(a.result.coveredPixels, b.result.coveredPixels);
  EXPECT_EQ(a.result.samples, b.result.samples);
  for (std::size_t i = 0; i < a.values.size(); ++i) {
    ASSERT_NEAR(a.values[i], b.values[i], 1e-5 * std::max(1.0f, std::abs(a.values[i]))) << "value " << i;
  }
  EXPECT_NEAR(a.result.minValue, b.result.minValue, 1e-3);
  EXPECT_NEAR(a.result.maxValue, b.result.maxValue, 1e-3);
}

std::size_t filesIn(const fs::path& dir) {
  std::size_t n = 0;
  for ([[maybe_unused]] const auto& entry : fs::directory_iterator(dir)) ++n;
  return n;
}

/// The linear volume, a temporary folder for the maps and default render options.
class PpmRenderOfLinearVolume : public testing::Test {
protected:
  const volume::Volume v = linearVolume();
  test::TempDir dir;
  RenderOptions o;
};

TEST_F(PpmRenderOfLinearVolume, AnExportedPlaneRendersLikeTheMeshWithEveryMethod) {
  const Segment s = plane();
  exportPpm(dir / "plane.ppm", s.mesh, s.map);
  o.tileSize = 16;  // 2 × 2 tiles, bands of 16 and 12 rows
  o.method = RenderMethod::Intersection;
  const Picture surface = renderMap(v, dir / "plane.ppm", o);
  expectSameRender(renderMesh(v, s, o), surface);
  // Known answers: the map's pixel grid is the render's, pixel (x, y) at (2 + x + 0.5, 30 − y − 0.5, 20).
  ASSERT_EQ(surface.width, 28);
  ASSERT_EQ(surface.height, 28);
  EXPECT_EQ(surface.result.grid.scale, 1.0);
  std::size_t uncovered = 0;
  for (int y = 0; y < 28; ++y) {
    for (int x = 0; x < 28; ++x) {
      const std::size_t i = std::size_t(y) * 28 + std::size_t(x);
      if (!surface.mask[i]) {
        ++uncovered;
        ASSERT_EQ(surface.values[i], 0.0f);
        continue;
      }
      ASSERT_NEAR(surface.values[i], linearField(2.0 + x + 0.5, 30.0 - y - 0.5, 20.0), 2e-3) << x << " " << y;
    }
  }
  EXPECT_GT(uncovered, 0u);  // the removed face
  EXPECT_LT(uncovered, 10u);
  EXPECT_EQ(surface.result.normalizedNormals, 0u);
  EXPECT_TRUE(surface.result.warnings.empty());

  o.method = RenderMethod::Composite;
  o.radius = 4.0;
  for (const Filter filter : {Filter::Max, Filter::Mean, Filter::Median, Filter::TrimmedMean}) {
    SCOPED_TRACE(filterName(filter));
    o.filter = filter;
    expectSameRender(renderMesh(v, s, o), renderMap(v, dir / "plane.ppm", o));
  }
  o.direction = 1;
  o.offset = -1.5;
  o.interpolation = volume::Interpolation::Tricubic;
  expectSameRender(renderMesh(v, s, o), renderMap(v, dir / "plane.ppm", o));
  o = RenderOptions{};
  o.tileSize = 16;
  o.method = RenderMethod::Layers;
  o.layers = 3;
  o.interval = 2.0;
  const Picture layers = renderMap(v, dir / "plane.ppm", o);
  EXPECT_EQ(layers.layers, 3);
  expectSameRender(renderMesh(v, s, o), layers);
}

TEST_F(PpmRenderOfLinearVolume, AnExportedCylinderPatchWithInterpolatedNormalsRendersLikeTheMesh) {
  const Segment s = cylinder();
  exportPpm(dir / "cylinder.ppm", s.mesh, s.map);
  o.tileSize = 16;
  o.method = RenderMethod::Intersection;
  const Picture mesh = renderMesh(v, s, o);
  const Picture map = renderMap(v, dir / "cylinder.ppm", o);
  expectSameRender(mesh, map);
  EXPECT_EQ(map.width, 18);
  EXPECT_EQ(map.height, 24);
  // The normals are the interpolated ones (not flat per face): the map carries them through.
  std::size_t compared = 0;
  for (std::size_t i = 0; i < map.normals.size(); ++i) {
    if (!map.mask[i]) continue;
    ASSERT_NEAR(map.normals[i].x, mesh.normals[i].x, 1e-12);
    ASSERT_NEAR(map.normals[i].z, mesh.normals[i].z, 1e-12);
    ++compared;
  }
  EXPECT_GT(compared, 18u * 24u - 10u);
  RenderOptions flat = o;
  flat.flatNormals = true;
  flat.method = RenderMethod::Composite;
  flat.radius = 3.0;
  flat.filter = Filter::Max;
  o.method = RenderMethod::Composite;
  o.radius = 3.0;
  o.filter = Filter::Max;
  const Picture composite = renderMap(v, dir / "cylinder.ppm", o);
  expectSameRender(renderMesh(v, s, o), composite);
  EXPECT_NE(renderMesh(v, s, flat).values, composite.values);  // the curved normals matter
  o.filter = Filter::Mean;
  o.direction = -1;
  o.tileSize = 32;  // other tiles, other bands: the same pixels
  expectSameRender(renderMesh(v, s, o), renderMap(v, dir / "cylinder.ppm", o));
}

TEST_F(PpmRenderOfLinearVolume, GivesTheSameValuesOnOneAndTwoThreads) {
  const Segment s = cylinder();
  exportPpm(dir / "c.ppm", s.mesh, s.map);
  o.tileSize = 8;
  o.filter = Filter::TrimmedMean;
  std::vector<float> one, two;
  {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
    one = renderMap(v, dir / "c.ppm", o).values;
  }
  {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, 2);
    two = renderMap(v, dir / "c.ppm", o).values;
  }
  EXPECT_EQ(one, two);
}

TEST(PpmRender, TheSourceReadsEachBandOnceAndServesAllItsTiles) {
  test::TempDir dir;
  const Segment s = plane();
  exportPpm(dir / "p.ppm", s.mesh, s.map);
  const PerPixelMap whole = readPpm(dir / "p.ppm");
  const volume::Volume v = linearVolume();
  PpmTileSourceOptions options;
  options.tileSize = 12;  // 3 × 3 tiles, the last row and column 4 px
  PpmTileSource source(dir / "p.ppm", v.indexBounds(), options);
  EXPECT_EQ(source.grid().width, 28);
  EXPECT_EQ(source.grid().height, 28);
  EXPECT_EQ(source.grid().tilesX(), 3);
  const auto band0 = source.loadTile(0, 0);
  EXPECT_EQ(source.loadTile(1, 0), band0);
  EXPECT_EQ(source.loadTile(2, 0), band0);
  const auto band1 = source.loadTile(0, 1);
  EXPECT_NE(band1, band0);
  TileGeometry g;
  source.fillTile(1, 0, band0.get(), g);
  EXPECT_EQ(g.rect.x0, 12);
  EXPECT_EQ(g.rect.width, 12);
  std::size_t covered = 0;
  for (int y = 0; y < g.rect.height; ++y) {
    for (int x = 0; x < g.rect.width; ++x) {
      const std::size_t i = g.index(x, y);
      const double* p = whole.pixel(g.rect.x0 + x, g.rect.y0 + y);
      ASSERT_EQ(g.covered[i], whole.isEmpty(g.rect.x0 + x, g.rect.y0 + y) ? 0 : 1);
      ASSERT_EQ(g.face[i], -1);
      if (!g.covered[i]) continue;
      ++covered;
      ASSERT_EQ(g.point[i], (Vec3d{p[0], p[1], p[2]}));
      ASSERT_EQ(g.normal[i], (Vec3d{0, 0, 1}));
    }
  }
  EXPECT_EQ(g.coveredCount, covered);
  // A tile of row 1 from the band of row 0 is a bug in the caller, not a silent wrong tile.
  test::expectError([&] { source.fillTile(0, 1, band0.get(), g); }, Status::Internal, {"p.ppm", "band"});
  test::expectError([&] { source.loadTile(3, 0); }, Status::InvalidInput, {});
  // Band memory is checked before it is allocated.
  options.maxBandBytes = 28 * 12 * 48 - 1;
  PpmTileSource small(dir / "p.ppm", v.indexBounds(), options);
  test::expectError([&] { small.loadTile(0, 0); }, Status::OutOfMemory, {"p.ppm", "16128 bytes", "smaller tiles"});
}

TEST_F(PpmRenderOfLinearVolume, APointOutsideTheVolumeNamesTheFileThePixelAndThePoint) {
  // v: index bounds [0, 39]³, 2 voxels of slack
  PerPixelMap map;
  map.width = 5;
  map.height = 4;
  map.values.assign(5 * 4 * 6, 0.0);
  for (int y = 0; y < 4; ++y) {
    for (int x = 0; x < 5; ++x) {
      double* p = map.pixel(x, y);
      p[0] = 10.0 + x;
      p[1] = 10.0 + y;
      p[2] = 20.0;
      p[5] = 1.0;
    }
  }
  map.pixel(0, 0)[0] = -1.5;  // within the slack
  map.pixel(4, 3)[2] = 41.0;
  map.pixel(1, 1)[5] = 0.0;  // empty: its point is not looked at
  map.pixel(1, 1)[0] = 1e6;
  writePpm(dir / "ok.ppm", map);
  o.method = RenderMethod::Intersection;
  o.tileSize = 16;
  const Picture ok = renderMap(v, dir / "ok.ppm", o);
  EXPECT_EQ(ok.result.coveredPixels, 19u);
  EXPECT_EQ(ok.mask[0 * 5 + 0], 1);  // x = −1.5 and z = 41 are within the slack
  EXPECT_EQ(ok.mask[3 * 5 + 4], 1);
  EXPECT_EQ(ok.mask[1 * 5 + 1], 0);
  EXPECT_NEAR(ok.values[2 * 5 + 3], linearField(13.0, 12.0, 20.0), 2e-3);

  map.pixel(2, 3)[1] = 100.0;  // 60 voxels beyond y = 39
  writePpm(dir / "far.ppm", map);
  PerPixelMap blank = map;
  std::fill(blank.values.begin(), blank.values.end(), 0.0);
  writePpm(dir / "blank.ppm", blank);
  const Picture nothing = renderMap(v, dir / "blank.ppm", o);
  EXPECT_EQ(nothing.result.coveredPixels, 0u);
  ASSERT_EQ(nothing.result.warnings.size(), 1u);
  EXPECT_NE(nothing.result.warnings[0].find("blank.ppm: every pixel is empty"), std::string::npos);
  fs::remove(dir / "blank.ppm");
  test::expectError([&] { renderMap(v, dir / "far.ppm", o); }, Status::InvalidInput,
                    {"far.ppm", "pixel (2, 3)", "(12, 100, 20)", "outside the volume's index bounds"});
  RenderOutput out;
  test::expectError([&] { renderPpmToImage(v, dir / "far.ppm", o, dir / "far.tif", out); }, Status::InvalidInput,
                    {"far.ppm", "pixel (2, 3)"});
  EXPECT_FALSE(fs::exists(dir / "far.tif"));
  EXPECT_EQ(filesIn(dir.path()), 2u);  // the two maps: no black image, no temporary
}

TEST_F(PpmRenderOfLinearVolume, NormalsThatAreNotUnitLengthAreNormalizedAndCounted) {
  const Segment s = plane();
  exportPpm(dir / "unit.ppm", s.mesh, s.map);
  PerPixelMap map = readPpm(dir / "unit.ppm");
  std::uint64_t scaled = 0;
  for (int y = 0; y < map.height; y += 3) {
    for (int x = 0; x < map.width; x += 2) {
      if (map.isEmpty(x, y)) continue;
      map.pixel(x, y)[5] = (x % 4 == 0) ? 2.5 : 0.25;
      ++scaled;
    }
  }
  writePpm(dir / "scaled.ppm", map);
  o.tileSize = 16;
  o.radius = 3.0;
  o.filter = Filter::Max;
  const Picture unit = renderMap(v, dir / "unit.ppm", o);
  const Picture fixed = renderMap(v, dir / "scaled.ppm", o);
  expectSameRender(unit, fixed);  // the samples 3 voxels along the unit normal, not 7.5 or 0.75
  EXPECT_EQ(fixed.result.normalizedNormals, scaled);
  ASSERT_EQ(fixed.result.warnings.size(), 1u);
  EXPECT_NE(fixed.result.warnings[0].find("scaled.ppm"), std::string::npos) << fixed.result.warnings[0];
  EXPECT_NE(fixed.result.warnings[0].find(std::to_string(scaled) + " non-empty pixels"), std::string::npos)
      << fixed.result.warnings[0];
}

TEST_F(PpmRenderOfLinearVolume, WritesTheTiffMaskAndMetadataAndLeavesNothingWhenCancelled) {
  const Segment s = plane();
  exportPpm(dir / "p.ppm", s.mesh, s.map);
  o.tileSize = 16;
  o.method = RenderMethod::Intersection;
  RenderOutput out;
  out.sampleType = TileSampleType::Float32;
  out.maskPath = dir / "mask.tif";
  out.previewPath = dir / "preview.png";
  const RenderResult r = renderPpmToImage(v, dir / "p.ppm", o, dir / "p.tif", out);
  TiffInfo info;
  const ImageF image = readTiffAsFloat(dir / "p.tif", &info);
  const ImageF mask = readTiffAsFloat(dir / "mask.tif");
  EXPECT_EQ(info.metadata.values.at("unfurl:ppm"), (dir / "p.ppm").string());
  EXPECT_EQ(info.metadata.values.at("unfurl:method"), "intersection");
  EXPECT_TRUE(fs::exists(dir / "preview.png"));
  const Picture expected = renderMesh(v, s, o);
  ASSERT_EQ(image.width(), 28);
  ASSERT_EQ(image.height(), 28);
  EXPECT_EQ(r.coveredPixels, expected.result.coveredPixels);
  for (int y = 0; y < 28; ++y) {
    for (int x = 0; x < 28; ++x) {
      const std::size_t i = std::size_t(y) * 28 + std::size_t(x);
      ASSERT_NEAR(image.at(x, y), expected.values[i], 1e-4);
      ASSERT_EQ(mask.at(x, y), expected.mask[i] ? 255.0f : 0.0f);
    }
  }
  const std::size_t before = filesIn(dir.path());
  o.progress = Progress([](double f, std::string_view) { return f < 0.3; });
  out.maskPath = dir / "cancelled_mask.tif";
  out.previewPath.clear();
  test::expectError([&] { renderPpmToImage(v, dir / "p.ppm", o, dir / "cancelled.tif", out); }, Status::Cancelled, {});
  EXPECT_FALSE(fs::exists(dir / "cancelled.tif"));
  EXPECT_EQ(filesIn(dir.path()), before);
}

TEST_F(PpmRenderOfLinearVolume, ATruncatedMapIsAnIoErrorNamingTheFileAndNothingIsWritten) {
  const Segment s = plane();
  exportPpm(dir / "t.ppm", s.mesh, s.map);
  fs::resize_file(dir / "t.ppm", fs::file_size(dir / "t.ppm") - 100);
  o.tileSize = 16;
  test::expectError([&] { renderPpmToImage(v, dir / "t.ppm", o, dir / "t.tif"); }, Status::Io, {"t.ppm", "truncated"});
  EXPECT_FALSE(fs::exists(dir / "t.tif"));
  test::expectError([&] { renderPpmToImage(v, dir / "missing.ppm", o, dir / "t.tif"); }, Status::Io, {"missing.ppm"});
}

TEST_F(PpmRenderOfLinearVolume, RejectsOptionsThatNeedAMeshOrAnotherGrid) {
  const Segment s = plane();
  exportPpm(dir / "p.ppm", s.mesh, s.map);
  const auto none = [](const RenderedTile&) {};
  o.scale = 2.0;
  test::expectError([&] { renderPpmTiles(v, dir / "p.ppm", o, none); }, Status::InvalidInput,
                    {"p.ppm", "scale must be 1"});
  o = RenderOptions{};
  o.clampToNeighbours = true;
  test::expectError([&] { renderPpmTiles(v, dir / "p.ppm", o, none); }, Status::InvalidInput, {"p.ppm", "mesh"});
  o = RenderOptions{};
  o.flatNormals = true;
  test::expectError([&] { renderPpmTiles(v, dir / "p.ppm", o, none); }, Status::InvalidInput, {"p.ppm", "faces"});
  o = RenderOptions{};
  o.interval = 0.0;
  test::expectError([&] { renderPpmTiles(v, dir / "p.ppm", o, none); }, Status::InvalidInput, {"interval"});
  o = RenderOptions{};
  o.tileSize = 0;
  test::expectError([&] { renderPpmTiles(v, dir / "p.ppm", o, none); }, Status::InvalidInput, {"p.ppm", "tile size"});
}

}  // namespace
}  // namespace unfurl::texture
