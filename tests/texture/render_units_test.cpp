// A render cut into work units (render_units.hpp): units rendered in any order, each by its own
// writer, publish into the bytes of a one-process render; records let a resumed run keep the
// complete units and redo a unit whose chunk changed; publishing with units missing names them.

#include "unfurl/texture/render_units.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>

#include "render_fixtures.hpp"
#include "test_support.hpp"
#include "unfurl/core/error.hpp"
#include "unfurl/texture/render.hpp"

namespace unfurl::texture {
namespace {

namespace fs = std::filesystem;

struct Fixture {
  volume::Volume volume = test::linearVolume();
  test::FlatSegment plane = test::linearPlane();
  RenderOptions options;
  RenderOutput output;
  Fixture() {
    options.scale = 10.0;   // 280 x 280 px: three rows of 128-px chunks
    options.tileSize = 64;  // two tile rows per chunk row
    options.filter = Filter::Mean;
    options.radius = 2.0;
    output.sampleType = TileSampleType::UInt16;
    output.lo = 0.0;
    output.hi = 100.0;
  }
  RasterGrid grid() const { return makeRasterGrid(plane.map, options.scale, options.tileSize); }
  BandRenderer band() const { return meshBandRenderer(volume, plane.mesh, plane.map); }
};

TEST(RenderUnits, AUnitHoldsTheFewestTileRowsThatAreWholeChunkRows) {
  RasterGrid g;
  g.width = 1000;
  g.height = 1000;
  for (const auto& [tile, rows] : std::map<int, int>{{64, 2}, {128, 1}, {256, 1}, {96, 4}, {48, 8}}) {
    g.tileSize = tile;
    const UnitPlan p = planUnits(g);
    EXPECT_EQ(p.rowsPerUnit, rows) << "tile " << tile;
    EXPECT_EQ(p.units, (g.tilesY() + rows - 1) / rows);
    EXPECT_EQ(p.row1(p.units - 1), g.tilesY());
    EXPECT_EQ(p.row0(1) * tile % kUnitChunkSide, 0);
  }
}

void expectUnitsInAnyOrderGiveTheWholeRender(Fixture f, bool layers, int units = 3) {
  const test::TempDir dir;
  fs::create_directories(dir / "whole");
  fs::create_directories(dir / "units");
  const fs::path want = dir / "whole" / "r.zarr", got = dir / "units" / "r.zarr";
  const RenderResult whole = layers ? renderLayers(f.volume, f.plane.mesh, f.plane.map, f.options, want, f.output)
                                    : renderToImage(f.volume, f.plane.mesh, f.plane.map, f.options, want, f.output);
  if (layers) f.options.method = RenderMethod::Layers;
  const UnitRender u = makeUnitRender(f.grid(), f.options, f.output, got);
  ASSERT_EQ(u.plan.units, units);
  EXPECT_TRUE(startUnits(f.volume, u, false).empty());
  RenderResult sum;
  for (int unit = units - 1; unit >= 0; --unit) addUnitCounts(sum, renderUnitInto(f.volume, f.band(), u, unit));
  EXPECT_FALSE(fs::exists(got)) << "published before publishUnits";
  const RenderResult r = publishUnits(u);
  EXPECT_FALSE(fs::exists(u.partial));
  EXPECT_EQ(test::storeFiles(got), test::storeFiles(want));
  EXPECT_EQ(r.coveredPixels, whole.coveredPixels);
  EXPECT_EQ(r.samples, whole.samples);
  EXPECT_EQ(sum.coveredPixels, whole.coveredPixels);
  EXPECT_FLOAT_EQ(r.minValue, whole.minValue);
  EXPECT_FLOAT_EQ(r.maxValue, whole.maxValue);
}

TEST(RenderUnits, UnitsRenderedInAnyOrderPublishTheWholeRendersBytes) {
  expectUnitsInAnyOrderGiveTheWholeRender(Fixture(), false);
}

TEST(RenderUnits, LayerStackUnitsRenderedInAnyOrderPublishTheWholeRendersBytes) {
  Fixture f;
  f.options.layers = 3;
  expectUnitsInAnyOrderGiveTheWholeRender(f, true);
}

// With a pyramid, a unit holds whole chunk rows of every level (4 tile rows of 64 px for 2 levels).
TEST(RenderUnits, UnitsOfAStoreWithPyramidLevelsPublishTheWholeRendersBytes) {
  Fixture f;
  f.output.zarrLevels = 2;
  RasterGrid g = f.grid();
  EXPECT_EQ(planUnits(g, 2).rowsPerUnit, 4);
  EXPECT_EQ(planUnits(g, 3).rowsPerUnit, 8);
  expectUnitsInAnyOrderGiveTheWholeRender(f, false, 2);
  Fixture layers;
  layers.options.layers = 3;
  layers.output.zarrLevels = 2;
  expectUnitsInAnyOrderGiveTheWholeRender(layers, true, 2);
  // The unit's record lists the chunks of both levels.
  const test::TempDir dir;
  const UnitRender u = makeUnitRender(f.grid(), f.options, f.output, dir / "r.zarr");
  const std::vector<std::string> keys = u.chunkKeys(1);  // rows 256-279: level 0 chunk row 2, level 1 row 1
  EXPECT_EQ(keys, (std::vector<std::string>{"0/2/0", "0/2/1", "0/2/2", "1/1/0", "1/1/1"}));
}

TEST(RenderUnits, ResumeKeepsTheCompleteUnitsAndRedoesOneWhoseChunkChanged) {
  Fixture f;
  const test::TempDir dir;
  fs::create_directories(dir / "want");
  fs::create_directories(dir / "got");
  const fs::path want = dir / "want" / "r.zarr", got = dir / "got" / "r.zarr";  // the name is in the metadata
  renderToImage(f.volume, f.plane.mesh, f.plane.map, f.options, want, f.output);
  const UnitRender u = makeUnitRender(f.grid(), f.options, f.output, got);
  startUnits(f.volume, u, false);
  renderUnitInto(f.volume, f.band(), u, 0);
  renderUnitInto(f.volume, f.band(), u, 2);
  // Unit 2's first chunk is damaged after its record was written.
  const fs::path chunk = u.partial / u.chunkKeys(2).front();
  std::ofstream(chunk, std::ios::binary | std::ios::app) << 'x';

  const std::vector<UnitCounts> kept = startUnits(f.volume, u, true);
  ASSERT_EQ(kept.size(), 1u);
  EXPECT_EQ(kept[0].unit, 0);
  try {
    publishUnits(u);
    FAIL() << "published with units missing";
  } catch (const InvalidInputError& e) {
    EXPECT_NE(std::string(e.what()).find("2 of 3 units are not complete"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(": 1, 2"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(got));
  // A complete unit is not rendered again when asked to skip it: its chunks keep their times.
  const fs::path first = u.partial / u.chunkKeys(0).front();
  const auto before = fs::last_write_time(first);
  EXPECT_EQ(renderUnitInto(f.volume, f.band(), u, 0, true).coveredPixels, kept[0].coveredPixels);
  EXPECT_EQ(fs::last_write_time(first), before);
  for (int unit : {1, 2}) renderUnitInto(f.volume, f.band(), u, unit, true);
  publishUnits(u);
  EXPECT_EQ(test::storeFiles(got), test::storeFiles(want));
}

TEST(RenderUnits, OnlyAZarrStoreWithoutSideOutputsCanBeCutIntoUnits) {
  Fixture f;
  const test::TempDir dir;
  EXPECT_THROW(makeUnitRender(f.grid(), f.options, f.output, dir / "r.tif"), InvalidInputError);
  for (fs::path RenderOutput::*side : {&RenderOutput::maskPath, &RenderOutput::previewPath, &RenderOutput::spacingPath,
                                       &RenderOutput::spacingBackPath}) {
    RenderOutput out = f.output;
    out.*side = dir / "side.tif";
    EXPECT_THROW(makeUnitRender(f.grid(), f.options, out, dir / "r.zarr"), InvalidInputError);
  }
  const UnitRender u = makeUnitRender(f.grid(), f.options, f.output, dir / "r.zarr");
  EXPECT_THROW(renderUnitInto(f.volume, f.band(), u, 0), IoError) << "rendered before the store was started";
  startUnits(f.volume, u, false);
  EXPECT_THROW(renderUnitInto(f.volume, f.band(), u, 3), InvalidInputError);
  EXPECT_THROW(renderUnitInto(f.volume, f.band(), u, -1), InvalidInputError);
}

}  // namespace
}  // namespace unfurl::texture
