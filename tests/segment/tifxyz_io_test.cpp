#include <gtest/gtest.h>
#include <tiffio.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "mesh_io_fixtures.hpp"
#include "test_support.hpp"
#include "tiff_writers.hpp"
#include "unfurl/core/error.hpp"
#include "unfurl/segment/tifxyz.hpp"

namespace unfurl::segment {
namespace {

namespace fs = std::filesystem;
using test::TempDir;
using test::writeFile;

using test::errorOf;

bool contains(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

// --- writing test TIFFs with libtiff ----------------------------------------------------------------

struct TiffLayout {
  bool tiled = false;
  std::uint32_t tileSize = 16;     ///< tiles are square (libtiff needs multiples of 16)
  std::uint32_t rowsPerStrip = 3;  ///< strips
  std::uint16_t compression = COMPRESSION_NONE;
  std::uint16_t predictor = PREDICTOR_NONE;
  std::uint16_t samples = 1;  ///< channels (values are repeated in every channel)
};

template <typename T>
void writeTestTiff(const fs::path& path, int width, int height, const std::vector<T>& values,
                   std::uint16_t sampleFormat, const TiffLayout& layout = {}) {
  ASSERT_EQ(values.size(), std::size_t(width) * std::size_t(height));
  TIFF* tiff = TIFFOpen(path.c_str(), "w");
  ASSERT_NE(tiff, nullptr);
  TIFFSetField(tiff, TIFFTAG_IMAGEWIDTH, std::uint32_t(width));
  TIFFSetField(tiff, TIFFTAG_IMAGELENGTH, std::uint32_t(height));
  TIFFSetField(tiff, TIFFTAG_BITSPERSAMPLE, std::uint16_t(8 * sizeof(T)));
  TIFFSetField(tiff, TIFFTAG_SAMPLESPERPIXEL, layout.samples);
  TIFFSetField(tiff, TIFFTAG_SAMPLEFORMAT, sampleFormat);
  TIFFSetField(tiff, TIFFTAG_PHOTOMETRIC, layout.samples == 3 ? PHOTOMETRIC_RGB : PHOTOMETRIC_MINISBLACK);
  TIFFSetField(tiff, TIFFTAG_PLANARCONFIG, PLANARCONFIG_CONTIG);
  TIFFSetField(tiff, TIFFTAG_COMPRESSION, layout.compression);
  if (layout.predictor != PREDICTOR_NONE) TIFFSetField(tiff, TIFFTAG_PREDICTOR, layout.predictor);
  const std::size_t s = layout.samples;
  if (layout.tiled) {
    const std::uint32_t t = layout.tileSize;
    TIFFSetField(tiff, TIFFTAG_TILEWIDTH, t);
    TIFFSetField(tiff, TIFFTAG_TILELENGTH, t);
    std::vector<T> tile(std::size_t(t) * t * s);
    for (std::uint32_t r0 = 0; r0 < std::uint32_t(height); r0 += t) {
      for (std::uint32_t c0 = 0; c0 < std::uint32_t(width); c0 += t) {
        std::fill(tile.begin(), tile.end(), T(0));
        for (std::uint32_t r = 0; r < t && r0 + r < std::uint32_t(height); ++r)
          for (std::uint32_t c = 0; c < t && c0 + c < std::uint32_t(width); ++c)
            for (std::size_t k = 0; k < s; ++k)
              tile[(std::size_t(r) * t + c) * s + k] = values[std::size_t(r0 + r) * std::size_t(width) + c0 + c];
        ASSERT_GE(TIFFWriteEncodedTile(tiff, TIFFComputeTile(tiff, c0, r0, 0, 0), tile.data(),
                                       tmsize_t(tile.size() * sizeof(T))),
                  0);
      }
    }
  } else {
    const std::uint32_t rps = layout.rowsPerStrip;
    TIFFSetField(tiff, TIFFTAG_ROWSPERSTRIP, rps);
    for (std::uint32_t r0 = 0; r0 < std::uint32_t(height); r0 += rps) {
      const std::uint32_t rows = std::min(rps, std::uint32_t(height) - r0);
      std::vector<T> strip;
      for (std::size_t i = std::size_t(r0) * std::size_t(width); i < std::size_t(r0 + rows) * std::size_t(width); ++i)
        for (std::size_t k = 0; k < s; ++k) strip.push_back(values[i]);
      ASSERT_GE(
          TIFFWriteEncodedStrip(tiff, TIFFComputeStrip(tiff, r0, 0), strip.data(), tmsize_t(strip.size() * sizeof(T))),
          0);
    }
  }
  TIFFClose(tiff);
}

/// Reads a single-channel TIFF written with strips back (for checking what writeTifxyz wrote).
template <typename T>
std::vector<T> readTestTiff(const fs::path& path, std::uint32_t& width, std::uint32_t& height, std::uint16_t& bits) {
  TIFF* tiff = TIFFOpen(path.c_str(), "r");
  EXPECT_NE(tiff, nullptr);
  if (!tiff) return {};
  TIFFGetField(tiff, TIFFTAG_IMAGEWIDTH, &width);
  TIFFGetField(tiff, TIFFTAG_IMAGELENGTH, &height);
  TIFFGetFieldDefaulted(tiff, TIFFTAG_BITSPERSAMPLE, &bits);
  std::vector<T> values(std::size_t(width) * height);
  std::vector<T> row(width);
  for (std::uint32_t r = 0; r < height; ++r) {
    EXPECT_EQ(TIFFReadScanline(tiff, row.data(), r), 1);
    std::copy(row.begin(), row.end(), values.begin() + std::ptrdiff_t(std::size_t(r) * width));
  }
  TIFFClose(tiff);
  return values;
}

/// Three coordinate planes of a grid.
struct Planes {
  int width = 0, height = 0;
  std::vector<float> x, y, z;
  float& at(std::vector<float>& plane, int col, int row) { return plane[std::size_t(row * width + col)]; }
  void invalidate(int col, int row) { at(x, col, row) = at(y, col, row) = at(z, col, row) = -1.0f; }
};

/// A flat grid with `step` voxels between neighbours: (100 + step·col, 200 + step·row, 50 + col/4).
/// The z term makes the column step sqrt(step² + 1/16).
Planes makePlanes(int width, int height, float step) {
  Planes p;
  p.width = width;
  p.height = height;
  for (int r = 0; r < height; ++r) {
    for (int c = 0; c < width; ++c) {
      p.x.push_back(100.0f + step * float(c));
      p.y.push_back(200.0f + step * float(r));
      p.z.push_back(50.0f + 0.25f * float(c));
    }
  }
  return p;
}

std::string metaJson(double sx, double sy, const std::string& uuid = "seg-1") {
  nlohmann::json j;
  j["format"] = "tifxyz";
  j["type"] = "seg";
  j["uuid"] = uuid;
  j["scale"] = {sx, sy};
  j["bbox"] = {{0, 0, 0}, {1, 1, 1}};
  return j.dump();
}

void writeFolder(const fs::path& folder, Planes& p, const std::string& meta, const TiffLayout& layout = {}) {
  fs::create_directories(folder);
  writeTestTiff(folder / "x.tif", p.width, p.height, p.x, SAMPLEFORMAT_IEEEFP, layout);
  writeTestTiff(folder / "y.tif", p.width, p.height, p.y, SAMPLEFORMAT_IEEEFP, layout);
  writeTestTiff(folder / "z.tif", p.width, p.height, p.z, SAMPLEFORMAT_IEEEFP, layout);
  writeFile(folder / "meta.json", meta);
}

/// A grid whose cells are `points(c, r)` with some invalid cells.
TifxyzGrid makeGrid(int width, int height, std::array<double, 2> scale) {
  TifxyzGrid grid;
  grid.width = width;
  grid.height = height;
  grid.scale = scale;
  grid.uuid = "grid-uuid";
  for (int r = 0; r < height; ++r) {
    for (int c = 0; c < width; ++c) {
      grid.points.push_back({100.0 + 20.0 * c + 0.5 * r, 300.0 + 0.25 * c, 1000.0 + 20.0 * r});
      grid.valid.push_back(1);
    }
  }
  return grid;
}

void invalidate(TifxyzGrid& grid, int col, int row) {
  const std::size_t i = std::size_t(row * grid.width + col);
  grid.valid[i] = 0;
  grid.points[i] = {-1, -1, -1};
}

// --- grid → folder → grid ---------------------------------------------------------------------------

TEST(TifxyzWriter, RoundTripsAGridThroughAFolder) {
  TempDir dir;
  TifxyzGrid grid = makeGrid(7, 5, {0.05, 0.05});
  invalidate(grid, 0, 0);
  invalidate(grid, 4, 2);
  writeTifxyz(dir / "seg", grid);
  std::vector<std::string> warnings;
  const TifxyzGrid back = readTifxyzGrid(dir / "seg", {}, &warnings);
  EXPECT_TRUE(warnings.empty());
  EXPECT_EQ(back.width, 7);
  EXPECT_EQ(back.height, 5);
  EXPECT_EQ(back.scale, grid.scale);
  EXPECT_EQ(back.uuid, "grid-uuid");
  EXPECT_EQ(back.valid, grid.valid);
  EXPECT_EQ(back.points, grid.points);  // every coordinate is exact in float32
  EXPECT_NEAR(back.measuredStep[0], std::sqrt(400.0 + 0.0625), 1e-9);
  EXPECT_NEAR(back.measuredStep[1], std::sqrt(400.0 + 0.25), 1e-9);
}

TEST(TifxyzWriter, WritesFloatPlanesAMaskAndMetaJson) {
  TempDir dir;
  TifxyzGrid grid = makeGrid(4, 3, {0.05, 0.1});
  grid.points[5] = {NAN, NAN, NAN};  // an invalid cell's contents do not matter
  grid.valid[5] = 0;
  writeTifxyz(dir / "s", grid);
  std::uint32_t w = 0, h = 0;
  std::uint16_t bits = 0;
  const std::vector<float> x = readTestTiff<float>(dir / "s" / "x.tif", w, h, bits);
  EXPECT_EQ(w, 4u);
  EXPECT_EQ(h, 3u);
  EXPECT_EQ(bits, 32);
  ASSERT_EQ(x.size(), 12u);
  EXPECT_EQ(x[5], -1.0f);
  EXPECT_EQ(x[6], float(grid.points[6].x));
  const std::vector<float> z = readTestTiff<float>(dir / "s" / "z.tif", w, h, bits);
  EXPECT_EQ(z[5], -1.0f);
  EXPECT_EQ(z[11], float(grid.points[11].z));
  const std::vector<std::uint8_t> mask = readTestTiff<std::uint8_t>(dir / "s" / "mask.tif", w, h, bits);
  EXPECT_EQ(bits, 8);
  ASSERT_EQ(mask.size(), 12u);
  for (std::size_t i = 0; i < 12; ++i) EXPECT_EQ(mask[i], i == 5 ? 0 : 255) << i;

  const nlohmann::json meta = nlohmann::json::parse(test::readFile(dir / "s" / "meta.json"));
  EXPECT_EQ(meta["format"], "tifxyz");
  EXPECT_EQ(meta["type"], "seg");
  EXPECT_EQ(meta["uuid"], "grid-uuid");
  EXPECT_EQ(meta["scale"][0].get<double>(), 0.05);
  EXPECT_EQ(meta["scale"][1].get<double>(), 0.1);
  // bbox over the valid cells: x from 100 (cell 0) to 100 + 60 + 1 (col 3, row 2); z 1000..1040.
  EXPECT_EQ(meta["bbox"][0][0].get<double>(), 100.0);
  EXPECT_EQ(meta["bbox"][1][0].get<double>(), 161.0);
  EXPECT_EQ(meta["bbox"][0][2].get<double>(), 1000.0);
  EXPECT_EQ(meta["bbox"][1][2].get<double>(), 1040.0);
}

TEST(TifxyzWriter, ReplacesAnExistingFolderAndLeavesNoTemporaries) {
  TempDir dir;
  fs::create_directories(dir / "out");
  writeFile(dir / "out" / "stale.txt", "old");
  writeTifxyz(dir / "out", makeGrid(3, 3, {0.05, 0.05}));
  TifxyzGrid second = makeGrid(5, 2, {0.05, 0.05});
  second.uuid = "";
  writeTifxyz(dir / "out", second);
  const TifxyzGrid back = readTifxyzGrid(dir / "out");
  EXPECT_EQ(back.width, 5);
  EXPECT_EQ(back.height, 2);
  EXPECT_EQ(back.uuid, "out");  // an empty uuid is written as the folder name
  EXPECT_FALSE(fs::exists(dir / "out" / "stale.txt"));
  std::vector<std::string> entries;
  for (const auto& e : fs::directory_iterator(dir.path())) entries.push_back(e.path().filename().string());
  EXPECT_EQ(entries, std::vector<std::string>{"out"});
}

TEST(TifxyzWriter, CreatesMissingParentFolders) {
  TempDir dir;
  writeTifxyz(dir / "a" / "b" / "seg", makeGrid(3, 3, {0.05, 0.05}));
  EXPECT_EQ(readTifxyzGrid(dir / "a" / "b" / "seg").width, 3);
}

TEST(TifxyzWriter, RejectsInvalidGridsAndWritesNothing) {
  TempDir dir;
  TifxyzGrid grid = makeGrid(3, 3, {0.05, 0.05});
  grid.points.pop_back();
  EXPECT_TRUE(contains(errorOf([&] { writeTifxyz(dir / "g", grid); }), "needs 9 points"));
  grid = makeGrid(3, 3, {0.0, 0.05});
  EXPECT_TRUE(contains(errorOf([&] { writeTifxyz(dir / "g", grid); }), "scale"));
  grid = makeGrid(3, 3, {0.05, 0.05});
  grid.points[4].y = INFINITY;
  EXPECT_TRUE(contains(errorOf([&] { writeTifxyz(dir / "g", grid); }), "(col 1, row 1)"));
  grid = makeGrid(2, 2, {0.05, 0.05});
  for (auto& v : grid.valid) v = 0;
  EXPECT_TRUE(contains(errorOf([&] { writeTifxyz(dir / "g", grid); }), "no valid cells"));
  EXPECT_TRUE(fs::is_empty(dir.path()));
}

// --- grid → mesh ------------------------------------------------------------------------------------

TEST(TifxyzMesh, MakesTwoTrianglesPerValidQuadWithRowMajorVertices) {
  // 4 x 3 grid; cells (col 3, row 1) and (col 2, row 2) invalid → quads (0,0), (1,0), (0,1) remain.
  TifxyzGrid grid;
  grid.width = 4;
  grid.height = 3;
  grid.scale = {0.5, 0.25};
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) {
      grid.points.push_back({double(c), double(r), 0.1 * c * r});
      grid.valid.push_back(1);
    }
  invalidate(grid, 3, 1);
  invalidate(grid, 2, 2);
  const Mesh mesh = tifxyzGridToMesh(grid);
  // Cells (3, 0) and (3, 2) are valid but in no valid quad: not vertices.
  ASSERT_EQ(mesh.vertexCount(), 8u);
  const int cells[8][2] = {{0, 0}, {1, 0}, {2, 0}, {0, 1}, {1, 1}, {2, 1}, {0, 2}, {1, 2}};
  ASSERT_TRUE(mesh.hasUvs());
  for (std::size_t v = 0; v < 8; ++v) {
    const int c = cells[v][0], r = cells[v][1];
    EXPECT_EQ(mesh.positions[v], grid.points[std::size_t(r * 4 + c)]) << v;
    EXPECT_EQ(mesh.uvs[v], (Vec2d{c / 0.5, r / 0.25})) << v;
  }
  const std::vector<Face> expected = {{0, 1, 4}, {0, 4, 3}, {1, 2, 5}, {1, 5, 4}, {3, 4, 7}, {3, 7, 6}};
  EXPECT_EQ(mesh.faces, expected);
  for (std::size_t f = 0; f < mesh.faceCount(); ++f) EXPECT_GT(faceNormalVector(mesh, f).z, 0.0) << f;
  EXPECT_FALSE(mesh.hasNormals());
  EXPECT_NO_THROW(mesh.validate());
}

TEST(TifxyzMesh, RejectsInconsistentGrids) {
  TifxyzGrid grid = makeGrid(3, 2, {0.05, 0.05});
  grid.valid.pop_back();
  EXPECT_TRUE(contains(errorOf([&] { tifxyzGridToMesh(grid); }), "tifxyz grid"));
}

/// A valid folder dir/seg of 5 × 4 planes 20 voxels apart (scale 0.05), for a test to change.
class TifxyzValidFolder : public testing::Test {
protected:
  TifxyzValidFolder() { writeFolder(dir / "seg", p, metaJson(0.05, 0.05)); }
  TempDir dir;
  Planes p = makePlanes(5, 4, 20.0f);
};

// --- reading folders --------------------------------------------------------------------------------

TEST(TifxyzReader, ReadsAFolderAsAMesh) {
  TempDir dir;
  Planes p = makePlanes(5, 4, 2.0f);
  writeFolder(dir / "seg", p, metaJson(0.5, 0.5));
  const ReadResult r = readTifxyz(dir / "seg");
  EXPECT_EQ(r.format, MeshFormat::Tifxyz);
  EXPECT_TRUE(r.warnings.empty());
  ASSERT_EQ(r.mesh.vertexCount(), 20u);
  EXPECT_EQ(r.mesh.faceCount(), 24u);
  EXPECT_EQ(r.mesh.positions[7], (Vec3d{104, 202, 50.5}));  // col 2, row 1
  EXPECT_EQ(r.mesh.uvs[7], (Vec2d{4, 2}));
  EXPECT_EQ(r.mesh.uvs[19], (Vec2d{8, 6}));
}

TEST(TifxyzReader, ReadsTiledAndCompressedTiffs) {
  TempDir dir;
  Planes p = makePlanes(37, 23, 20.0f);  // partial tiles at the right and bottom edges
  p.invalidate(36, 22);
  fs::create_directories(dir / "seg");
  writeTestTiff(dir / "seg" / "x.tif", 37, 23, p.x, SAMPLEFORMAT_IEEEFP,
                {.tiled = true, .tileSize = 16, .compression = COMPRESSION_LZW});
  writeTestTiff(dir / "seg" / "y.tif", 37, 23, p.y, SAMPLEFORMAT_IEEEFP,
                {.rowsPerStrip = 5, .compression = COMPRESSION_LZW});
  writeTestTiff(
      dir / "seg" / "z.tif", 37, 23, p.z, SAMPLEFORMAT_IEEEFP,
      {.tiled = true, .tileSize = 32, .compression = COMPRESSION_ADOBE_DEFLATE, .predictor = PREDICTOR_FLOATINGPOINT});
  writeFile(dir / "seg" / "meta.json", metaJson(0.05, 0.05));
  const TifxyzGrid grid = readTifxyzGrid(dir / "seg");
  ASSERT_EQ(grid.width, 37);
  ASSERT_EQ(grid.height, 23);
  for (std::size_t i = 0; i < grid.points.size(); ++i) {
    if (i + 1 == grid.points.size()) {
      EXPECT_EQ(grid.valid[i], 0);
      continue;
    }
    ASSERT_EQ(grid.points[i], (Vec3d{p.x[i], p.y[i], p.z[i]})) << i;
    EXPECT_EQ(grid.valid[i], 1);
  }
  EXPECT_NEAR(grid.measuredStep[0], std::sqrt(400.0 + 0.0625), 1e-6);
  EXPECT_NEAR(grid.measuredStep[1], 20.0, 1e-9);
}

TEST_F(TifxyzValidFolder, RejectsMismatchedSizesNamingBothFiles) {
  Planes small = makePlanes(5, 3, 20.0f);
  writeTestTiff(dir / "seg" / "y.tif", 5, 3, small.y, SAMPLEFORMAT_IEEEFP);
  const std::string m = errorOf([&] { readTifxyzGrid(dir / "seg"); });
  EXPECT_TRUE(contains(m, "y.tif")) << m;
  EXPECT_TRUE(contains(m, "x.tif")) << m;
  EXPECT_TRUE(contains(m, "5 x 3")) << m;
  EXPECT_TRUE(contains(m, "5 x 4")) << m;
}

TEST_F(TifxyzValidFolder, RejectsUint16Coordinates) {
  writeTestTiff(dir / "seg" / "x.tif", 5, 4, std::vector<std::uint16_t>(20, 7), SAMPLEFORMAT_UINT);
  const std::string m = errorOf([&] { readTifxyzGrid(dir / "seg"); });
  EXPECT_TRUE(contains(m, "x.tif")) << m;
  EXPECT_TRUE(contains(m, "uint16")) << m;
  EXPECT_TRUE(contains(m, "float32")) << m;
}

TEST_F(TifxyzValidFolder, RejectsMultiChannelCoordinates) {
  writeTestTiff(dir / "seg" / "z.tif", 5, 4, p.z, SAMPLEFORMAT_IEEEFP, {.samples = 3});
  const std::string m = errorOf([&] { readTifxyzGrid(dir / "seg"); });
  EXPECT_TRUE(contains(m, "z.tif")) << m;
  EXPECT_TRUE(contains(m, "3 channels")) << m;
}

TEST_F(TifxyzValidFolder, RejectsAFileThatIsNotATiff) {
  writeFile(dir / "seg" / "z.tif", "this is not a TIFF");
  const std::string m = errorOf([&] { readTifxyzGrid(dir / "seg"); });
  EXPECT_TRUE(contains(m, "z.tif: not a readable TIFF")) << m;
}

TEST_F(TifxyzValidFolder, MissingYTifIsAnIoError) {
  fs::remove(dir / "seg" / "y.tif");
  EXPECT_TRUE(contains(errorOf([&] { readTifxyzGrid(dir / "seg"); }, Status::Io), "y.tif: no such file"));
}

TEST(TifxyzReader, MissingFolderOrMetaJsonIsAnIoError) {
  TempDir dir;
  errorOf([&] { readTifxyzGrid(dir / "nothing"); }, Status::Io);
  writeFile(dir / "file", "x");
  errorOf([&] { readTifxyzGrid(dir / "file"); }, Status::Io);
  Planes p = makePlanes(5, 4, 20.0f);
  writeFolder(dir / "seg", p, metaJson(0.05, 0.05));
  fs::remove(dir / "seg" / "meta.json");
  EXPECT_TRUE(contains(errorOf([&] { readTifxyzGrid(dir / "seg"); }, Status::Io), "meta.json"));
}

TEST_F(TifxyzValidFolder, RejectsBadMetaJson) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"{\"format\": \"tifxyz\", ", "not valid JSON"},
      {"[1, 2]", "expected a JSON object"},
      {"{\"scale\": [0.05, 0.05]}", "no \"format\""},
      {"{\"format\": \"tifxyz\"}", "no \"scale\""},
      {"{\"format\": \"tifxyz\", \"scale\": [0.05]}", "[0.05]"},
      {"{\"format\": \"tifxyz\", \"scale\": 0.05}", "expected [sx, sy]"},
      {"{\"format\": \"tifxyz\", \"scale\": [\"0.05\", 0.05]}", "expected [sx, sy]"},
      {"{\"format\": \"tifxyz\", \"scale\": [0, 0.05]}", "positive finite"},
      {"{\"format\": \"tifxyz\", \"scale\": [0.05, -1]}", "positive finite"},
  };
  for (const auto& [json, expected] : cases) {
    SCOPED_TRACE(json);
    writeFile(dir / "seg" / "meta.json", json);
    const std::string m = errorOf([&] { readTifxyzGrid(dir / "seg"); });
    EXPECT_TRUE(contains(m, "meta.json")) << m;
    EXPECT_TRUE(contains(m, expected)) << m;
  }
}

TEST(TifxyzReader, RejectsAnotherFormatString) {
  TempDir dir;
  Planes p = makePlanes(5, 4, 20.0f);
  writeFolder(dir / "seg", p, "{\"format\": \"vcps\", \"scale\": [0.05, 0.05]}");
  const std::string m = errorOf([&] { readTifxyzGrid(dir / "seg"); });
  EXPECT_TRUE(contains(m, "meta.json")) << m;
  EXPECT_TRUE(contains(m, "\"vcps\"")) << m;
  EXPECT_TRUE(contains(m, "expected \"tifxyz\"")) << m;
}

TEST(TifxyzReader, StrictCheckRejectsAScaleTwentyTimesOffAndSuggestsTheRightOne) {
  TempDir dir;
  Planes p = makePlanes(6, 5, 20.0f);  // 20-voxel grid, but meta.json says 1 cell per voxel
  writeFolder(dir / "seg", p, metaJson(1.0, 1.0));
  ReadOptions strict;
  strict.tifxyzCheckScale = true;
  const std::string m = errorOf([&] { readTifxyzGrid(dir / "seg", strict); });
  EXPECT_TRUE(contains(m, "meta.json")) << m;
  EXPECT_TRUE(contains(m, "\"scale\" [1, 1]")) << m;
  EXPECT_TRUE(contains(m, "grid step of [1, 1] voxels")) << m;
  EXPECT_TRUE(contains(m, "20.0016 along columns, 20 along rows")) << m;
  EXPECT_TRUE(contains(m, "a scale of [0.0499961, 0.05] would fit")) << m;
}

TEST(TifxyzReader, AcceptsAWrongScaleWithAWarningByDefault) {
  TempDir dir;
  Planes p = makePlanes(6, 5, 20.0f);
  writeFolder(dir / "seg", p, metaJson(1.0, 1.0));
  const ReadOptions options;
  std::vector<std::string> warnings;
  const TifxyzGrid grid = readTifxyzGrid(dir / "seg", options, &warnings);
  EXPECT_EQ(grid.scale, (std::array<double, 2>{1.0, 1.0}));
  EXPECT_NEAR(grid.measuredStep[1], 20.0, 1e-12);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_TRUE(contains(warnings[0], "meta.json")) << warnings[0];
  EXPECT_TRUE(contains(warnings[0], "would fit")) << warnings[0];
  // readTifxyz passes the warning on and still builds the mesh.
  const ReadResult r = readTifxyz(dir / "seg", options);
  EXPECT_EQ(r.warnings, warnings);
  EXPECT_EQ(r.mesh.faceCount(), 2u * 5u * 4u);
}

TEST(TifxyzReader, ScaleToleranceIsConfigurable) {
  TempDir dir;
  Planes p = makePlanes(6, 5, 20.0f);
  writeFolder(dir / "seg", p, metaJson(0.04, 0.04));  // implied step 25, measured 20: ratio 0.8
  EXPECT_NO_THROW(readTifxyzGrid(dir / "seg"));
  ReadOptions strict;
  strict.tifxyzScaleTolerance = 1.1;
  strict.tifxyzCheckScale = true;
  EXPECT_TRUE(contains(errorOf([&] { readTifxyzGrid(dir / "seg", strict); }), "tolerance factor 1.1"));
  ReadOptions bad;
  bad.tifxyzScaleTolerance = 0.5;
  EXPECT_TRUE(contains(errorOf([&] { readTifxyzGrid(dir / "seg", bad); }), "tolerance"));
}

// VC3D's own fixtures declare [0.0078125, 0.0078125] (a 128-voxel step) while their grids step
// about 88 voxels along columns and 12 along rows: read with a warning naming both, never refused.
TEST(TifxyzReader, AnisotropicMismatchedScaleIsAWarningAndMeasuredUvsFollowTheGrid) {
  TempDir dir;
  Planes p;
  p.width = 7;
  p.height = 9;
  for (int r = 0; r < p.height; ++r) {
    for (int c = 0; c < p.width; ++c) {
      p.x.push_back(1000.0f + 88.0f * float(c));
      p.y.push_back(2000.0f);
      p.z.push_back(500.0f + 12.0f * float(r));
    }
  }
  writeFolder(dir / "seg", p, metaJson(0.0078125, 0.0078125));
  ReadResult r = readTifxyz(dir / "seg");
  ASSERT_EQ(r.warnings.size(), 1u);
  EXPECT_TRUE(contains(r.warnings[0], "\"scale\" [0.0078125, 0.0078125]")) << r.warnings[0];
  EXPECT_TRUE(contains(r.warnings[0], "grid step of [128, 128]")) << r.warnings[0];
  EXPECT_TRUE(contains(r.warnings[0], "88 along columns, 12 along rows")) << r.warnings[0];
  ASSERT_TRUE(r.tifxyzScale.has_value());
  EXPECT_EQ(r.tifxyzScale->used, TifxyzScale::Declared);
  EXPECT_NEAR(r.tifxyzScale->measured[0], 1.0 / 88.0, 1e-9);
  EXPECT_NEAR(r.tifxyzScale->measured[1], 1.0 / 12.0, 1e-9);
  EXPECT_NEAR(r.mesh.uvs.back().x, 6 * 128.0, 1e-9);  // declared: 128 voxels per cell
  EXPECT_NEAR(r.mesh.uvs.back().y, 8 * 128.0, 1e-9);
  ReadOptions measured;
  measured.tifxyzScale = TifxyzScale::Measured;
  r = readTifxyz(dir / "seg", measured);
  EXPECT_EQ(r.tifxyzScale->used, TifxyzScale::Measured);
  EXPECT_NEAR(r.mesh.uvs.back().x, 6 * 88.0, 1e-6);
  EXPECT_NEAR(r.mesh.uvs.back().y, 8 * 12.0, 1e-6);
  EXPECT_EQ(parseTifxyzScale("measured"), TifxyzScale::Measured);
  EXPECT_THROW(parseTifxyzScale("auto"), unfurl::InvalidInputError);
}

TEST(TifxyzReader, WarnsWhenNoNeighbouringCellsAreValid) {
  TempDir dir;
  Planes p = makePlanes(4, 4, 20.0f);
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c)
      if ((r + c) % 2) p.invalidate(c, r);
  writeFolder(dir / "seg", p, metaJson(0.05, 0.05));
  std::vector<std::string> warnings;
  const TifxyzGrid grid = readTifxyzGrid(dir / "seg", {}, &warnings);
  EXPECT_EQ(grid.measuredStep, (std::array<double, 2>{0.0, 0.0}));
  ASSERT_EQ(warnings.size(), 2u);
  EXPECT_TRUE(contains(warnings[0], "no neighbouring valid cells")) << warnings[0];
  const std::string m = errorOf([&] { readTifxyz(dir / "seg"); });
  EXPECT_TRUE(contains(m, "no valid quads")) << m;
  EXPECT_TRUE(contains(m, "8 of the 4 x 4 cells")) << m;
}

TEST(TifxyzReader, RejectsNanAndInfiniteCellsNamingFileAndCell) {
  TempDir dir;
  Planes p = makePlanes(5, 4, 20.0f);
  p.at(p.y, 3, 2) = NAN;
  writeFolder(dir / "seg", p, metaJson(0.05, 0.05));
  std::string m = errorOf([&] { readTifxyzGrid(dir / "seg"); });
  EXPECT_TRUE(contains(m, "y.tif: cell (col 3, row 2) is NaN")) << m;
  p = makePlanes(5, 4, 20.0f);
  p.at(p.z, 0, 3) = -INFINITY;
  writeFolder(dir / "seg", p, metaJson(0.05, 0.05));
  m = errorOf([&] { readTifxyzGrid(dir / "seg"); });
  EXPECT_TRUE(contains(m, "z.tif: cell (col 0, row 3) is infinite")) << m;
}

TEST(TifxyzReader, TreatsOnlyAllMinusOneCellsAsInvalid) {
  TempDir dir;
  Planes p = makePlanes(3, 3, 20.0f);
  p.invalidate(1, 1);
  p.at(p.x, 2, 2) = -1.0f;  // a real point that happens to have x = -1
  writeFolder(dir / "seg", p, metaJson(0.05, 0.05));
  const TifxyzGrid grid = readTifxyzGrid(dir / "seg");
  EXPECT_EQ(grid.valid, (std::vector<std::uint8_t>{1, 1, 1, 1, 0, 1, 1, 1, 1}));
  EXPECT_EQ(tifxyzGridToMesh(grid).faceCount(), 0u);  // every quad touches the centre cell
}

TEST_F(TifxyzValidFolder, AppliesAMaskOfTheSameSize) {
  std::vector<std::uint8_t> mask(20, 255);
  mask[7] = 0;  // col 2, row 1
  writeTestTiff(dir / "seg" / "mask.tif", 5, 4, mask, SAMPLEFORMAT_UINT);
  TifxyzGrid grid = readTifxyzGrid(dir / "seg");
  for (std::size_t i = 0; i < 20; ++i) EXPECT_EQ(grid.valid[i], i == 7 ? 0 : 1) << i;
  EXPECT_EQ(grid.points[7], (Vec3d{-1, -1, -1}));
  // uint16 masks work the same; any nonzero value is valid.
  std::vector<std::uint16_t> mask16(20, 1);
  mask16[0] = 0;
  writeTestTiff(dir / "seg" / "mask.tif", 5, 4, mask16, SAMPLEFORMAT_UINT);
  grid = readTifxyzGrid(dir / "seg");
  for (std::size_t i = 0; i < 20; ++i) EXPECT_EQ(grid.valid[i], i == 0 ? 0 : 1) << i;
  EXPECT_EQ(readTifxyz(dir / "seg").mesh.faceCount(), 2u * 4u * 3u - 2u);
}

TEST_F(TifxyzValidFolder, SamplesALargerMaskAtCellCentres) {
  for (const int k : {2, 3}) {
    SCOPED_TRACE(k);
    const int mw = 5 * k, mh = 4 * k;
    std::vector<std::uint8_t> mask(std::size_t(mw * mh), 255);
    const auto px = [&](int x, int y) -> std::uint8_t& { return mask[std::size_t(y * mw + x)]; };
    px(1 * k + k / 2, 1 * k + k / 2) = 0;  // centre of cell (1, 1): invalid
    px(2 * k, 2 * k) = 0;                  // corner of cell (2, 2): not sampled, stays valid
    px(4 * k + k / 2, 3 * k) = 0;          // centre column, first row of cell (4, 3): not sampled
    px(4 * k, k / 2) = 0;                  // centre row, first column of cell (4, 0): not sampled
    writeTestTiff(dir / "seg" / "mask.tif", mw, mh, mask, SAMPLEFORMAT_UINT, {.rowsPerStrip = 2});
    const TifxyzGrid grid = readTifxyzGrid(dir / "seg");
    for (std::size_t i = 0; i < 20; ++i) EXPECT_EQ(grid.valid[i], i == 6 ? 0 : 1) << i;
  }
}

TEST_F(TifxyzValidFolder, RejectsAMaskOfAnotherSizeOrType) {
  writeTestTiff(dir / "seg" / "mask.tif", 7, 4, std::vector<std::uint8_t>(28, 255), SAMPLEFORMAT_UINT);
  std::string m = errorOf([&] { readTifxyzGrid(dir / "seg"); });
  EXPECT_TRUE(contains(m, "mask.tif: is 7 x 4 pixels")) << m;
  EXPECT_TRUE(contains(m, "5 x 4 cells")) << m;
  writeTestTiff(dir / "seg" / "mask.tif", 10, 12, std::vector<std::uint8_t>(120, 255), SAMPLEFORMAT_UINT);
  EXPECT_TRUE(contains(errorOf([&] { readTifxyzGrid(dir / "seg"); }), "integer multiple"));
  writeTestTiff(dir / "seg" / "mask.tif", 5, 4, std::vector<float>(20, 1.0f), SAMPLEFORMAT_IEEEFP);
  m = errorOf([&] { readTifxyzGrid(dir / "seg"); });
  EXPECT_TRUE(contains(m, "mask.tif: sample type is float32")) << m;
}

/// A tifxyz folder whose x, y, z images declare width × height float32 cells in one Deflate strip
/// of `stripBytes` bytes (see test::writeOneStripTiff), with a valid meta.json.
void writeDeclaredGrid(const fs::path& folder, std::uint32_t width, std::uint32_t height, std::size_t stripBytes) {
  fs::create_directories(folder);
  for (const char* name : {"x.tif", "y.tif", "z.tif"}) {
    ASSERT_NO_FATAL_FAILURE(test::writeOneStripTiff(folder / name, width, height, 32, SAMPLEFORMAT_IEEEFP,
                                                    COMPRESSION_ADOBE_DEFLATE, stripBytes));
  }
  writeFile(folder / "meta.json", metaJson(0.05, 0.05));
}

// Below the cell limit but far beyond the data: 30000 x 30000 cells (21.6 GB as points) whose
// Deflate strips hold 16 bytes. Refused before the grid is allocated, naming the file.
TEST(TifxyzReader, RefusesGridsWhoseDataCannotHoldTheDeclaredSize) {
  TempDir dir;
  ASSERT_NO_FATAL_FAILURE(writeDeclaredGrid(dir / "lying", 30000, 30000, 16));
  const std::string m = errorOf([&] { readTifxyzGrid(dir / "lying"); }, Status::InvalidInput);
  EXPECT_TRUE(contains(m, (dir / "lying" / "x.tif").string())) << m;
  EXPECT_TRUE(contains(m, "30000 x 30000")) << m;
  EXPECT_TRUE(contains(m, "too few for 3600000000 bytes of Deflate data")) << m;
}

TEST(TifxyzReader, RefusesGridsOverTheCellLimitBeforeAllocating) {
  // 32769 x 32768 float images (2^30 + 2^15 cells) whose single Deflate strip is 4.2 MB, enough
  // for Deflate's largest ratio (a shorter strip is a corrupt file: InvalidInput): the reader must
  // stop at the cell limit before decoding or allocating anything.
  TempDir dir;
  ASSERT_NO_FATAL_FAILURE(writeDeclaredGrid(dir / "huge", 32769, 32768, 4200000));
  const std::string m = errorOf([&] { readTifxyzGrid(dir / "huge"); }, Status::OutOfMemory);
  EXPECT_TRUE(contains(m, "x.tif")) << m;
  EXPECT_TRUE(contains(m, "32769 x 32768")) << m;
}

TEST_F(TifxyzValidFolder, ReportsProgress) {
  const std::vector<double> fractions =
      test::fractionsThenCancel([&](const ReadOptions& o) { readTifxyz(dir / "seg", o); });
  ASSERT_FALSE(fractions.empty());
  EXPECT_EQ(fractions.back(), 1.0);
}

}  // namespace
}  // namespace unfurl::segment
