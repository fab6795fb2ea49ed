// Rendering a band of tile rows (RenderOptions::tileRow0 / tileRow1): the band's tiles are the same
// bits as the same tiles of a whole render, for every split of the rows, and bad bands are refused.

#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <map>
#include <utility>
#include <vector>

#include "render_fixtures.hpp"
#include "test_support.hpp"
#include "unfurl/core/error.hpp"
#include "unfurl/texture/render.hpp"
#include "unfurl/texture/render_output.hpp"
#include "unfurl/volume/zarr_write.hpp"

namespace unfurl::texture {
namespace {

// Everything a tile carries, as bytes, keyed by (tileY, tileX).
using TileBytes = std::map<std::pair<int, int>, std::vector<unsigned char>>;

TileBytes renderBand(const volume::Volume& v, const test::FlatSegment& p, RenderOptions o, int row0, int row1,
                     RenderResult* result = nullptr) {
  o.tileRow0 = row0;
  o.tileRow1 = row1;
  TileBytes tiles;
  std::pair<int, int> last{-1, -1};
  const RenderResult r = renderTiles(v, p.mesh, p.map, o, [&](const RenderedTile& t) {
    const std::pair<int, int> key{t.tileY, t.tileX};
    EXPECT_LT(last, key) << "tiles out of row-major order";
    last = key;
    const std::size_t n = std::size_t(t.rect.width) * std::size_t(t.rect.height);
    std::vector<unsigned char>& b = tiles[key];
    const auto add = [&](const void* data, std::size_t bytes) {
      const auto* c = static_cast<const unsigned char*>(data);
      b.insert(b.end(), c, c + bytes);
    };
    add(&t.rect, sizeof t.rect);
    add(t.values, n * std::size_t(t.layerCount) * sizeof(float));
    add(t.mask, n);
    if (t.spacing) add(t.spacing, n * sizeof(float));
    if (t.spacingBack) add(t.spacingBack, n * sizeof(float));
  });
  if (result) *result = r;
  return tiles;
}

void expectBandsEqualWhole(const RenderOptions& o) {
  const volume::Volume v = test::linearVolume();
  const test::FlatSegment p = test::linearPlane();
  RenderResult whole;
  const TileBytes all = renderBand(v, p, o, 0, -1, &whole);
  const int rows = whole.grid.tilesY();
  ASSERT_GE(rows, 3);
  ASSERT_EQ(all.size(), std::size_t(rows * whole.grid.tilesX()));
  for (int split = 1; split < rows; ++split) {
    RenderResult a, b;
    TileBytes bands = renderBand(v, p, o, 0, split, &a);
    const TileBytes rest = renderBand(v, p, o, split, rows, &b);
    for (const auto& [key, bytes] : bands) ASSERT_LT(key.first, split);
    for (const auto& [key, bytes] : rest) ASSERT_GE(key.first, split);
    bands.insert(rest.begin(), rest.end());
    ASSERT_EQ(bands, all) << "split at tile row " << split;
    EXPECT_EQ(a.coveredPixels + b.coveredPixels, whole.coveredPixels);
    EXPECT_EQ(a.samples + b.samples, whole.samples);
  }
  // One row at a time.
  TileBytes rowByRow;
  for (int row = 0; row < rows; ++row) {
    const TileBytes one = renderBand(v, p, o, row, row + 1);
    rowByRow.insert(one.begin(), one.end());
  }
  EXPECT_EQ(rowByRow, all);
}

TEST(RenderBand, ABandsTilesAreTheWholeRendersTilesForComposite) {
  RenderOptions o;
  o.tileSize = 8;
  o.filter = Filter::Mean;
  o.radius = 3.0;
  o.interpolation = volume::Interpolation::Tricubic;
  expectBandsEqualWhole(o);
}

TEST(RenderBand, ABandsTilesAreTheWholeRendersTilesForLayersWithSpacing) {
  RenderOptions o;
  o.tileSize = 8;
  o.method = RenderMethod::Layers;
  o.layers = 5;
  o.traceSpacing = true;
  expectBandsEqualWhole(o);
}

TEST(RenderBand, AnEmptyBandRendersNothing) {
  const volume::Volume v = test::linearVolume();
  const test::FlatSegment p = test::linearPlane();
  RenderOptions o;
  o.tileSize = 8;
  RenderResult r;
  EXPECT_TRUE(renderBand(v, p, o, 2, 2, &r).empty());
  EXPECT_EQ(r.coveredPixels, 0u);
}

TEST(RenderBand, RefusesBandsOutsideTheGridAndBandsForImageOutputs) {
  const volume::Volume v = test::linearVolume();
  const test::FlatSegment p = test::linearPlane();
  RenderOptions o;
  o.tileSize = 8;  // 28 px: 4 tile rows
  EXPECT_THROW(renderBand(v, p, o, 0, 5), InvalidInputError);
  EXPECT_THROW(renderBand(v, p, o, 3, 2), InvalidInputError);
  EXPECT_THROW(renderBand(v, p, o, -1, 2), InvalidInputError);
  o.tileRow0 = 1;
  o.tileRow1 = 2;
  const test::TempDir dir;
  EXPECT_THROW(renderToImage(v, p.mesh, p.map, o, dir.path() / "band.tif"), InvalidInputError);
  EXPECT_THROW(renderLayers(v, p.mesh, p.map, o, dir.path() / "band.exr"), InvalidInputError);
}

// Two writers sharing one partial store, each taking every other band of 128-px chunk rows, give
// the bytes of renderToImage / renderLayers once published.
void expectSharedStoreEqualsWholeRender(RenderOptions o, bool layers) {
  const volume::Volume v = test::linearVolume();
  const test::FlatSegment p = test::linearPlane();
  o.scale = 10.0;   // 280 x 280 px: three rows of 128-px chunks
  o.tileSize = 64;  // two tile rows per chunk row
  const test::TempDir dir;
  std::filesystem::create_directories(dir / "whole");
  std::filesystem::create_directories(dir / "bands");
  RenderOutput out;
  out.sampleType = TileSampleType::UInt16;
  out.lo = 0.0;
  out.hi = 100.0;
  const std::filesystem::path want = dir.path() / "whole" / "r.zarr", got = dir.path() / "bands" / "r.zarr";
  const RenderResult whole =
      layers ? renderLayers(v, p.mesh, p.map, o, want, out) : renderToImage(v, p.mesh, p.map, o, want, out);
  ASSERT_EQ(whole.grid.tilesY(), 5);
  if (layers) o.method = RenderMethod::Layers;
  const std::filesystem::path partial = dir.path() / "bands" / "r.zarr.partial-shared";
  ZarrBandWriter first(v, whole.grid, o, got, out, partial, true);
  ZarrBandWriter second(v, whole.grid, o, got, out, partial, false);
  for (int band = 0; band < 3; ++band) {
    ZarrBandWriter& w = band % 2 ? second : first;
    RenderOptions b = o;
    b.tileRow0 = 2 * band;
    b.tileRow1 = std::min(5, 2 * band + 2);
    renderTiles(v, p.mesh, p.map, b, [&](const RenderedTile& t) { w.add(t); });
    w.finishBand();
  }
  EXPECT_FALSE(std::filesystem::exists(got));
  volume::publishZarrStore(partial, got, false);
  EXPECT_FALSE(std::filesystem::exists(partial));
  EXPECT_EQ(test::storeFiles(got), test::storeFiles(want));
}

TEST(RenderBand, BandsWrittenIntoASharedZarrStoreGiveTheWholeRendersBytes) {
  RenderOptions o;
  o.filter = Filter::Mean;
  o.radius = 2.0;
  expectSharedStoreEqualsWholeRender(o, false);
}

TEST(RenderBand, LayerBandsWrittenIntoASharedZarrStoreGiveTheWholeRendersBytes) {
  RenderOptions o;
  o.layers = 3;
  expectSharedStoreEqualsWholeRender(o, true);
}

TEST(RenderBand, ABandNotAlignedToTheChunkRowsIsAnError) {
  const volume::Volume v = test::linearVolume();
  const test::FlatSegment p = test::linearPlane();
  RenderOptions o;
  o.scale = 10.0;
  o.tileSize = 64;
  const test::TempDir dir;
  const RasterGrid grid = makeRasterGrid(p.map, o.scale, o.tileSize);
  ZarrBandWriter w(v, grid, o, dir.path() / "r.zarr", {}, dir.path() / "r.zarr.partial", true);
  o.tileRow0 = 0;
  o.tileRow1 = 1;  // half of the first chunk row
  renderTiles(v, p.mesh, p.map, o, [&](const RenderedTile& t) { w.add(t); });
  EXPECT_THROW(w.finishBand(), InvalidInputError);
}

}  // namespace
}  // namespace unfurl::texture
