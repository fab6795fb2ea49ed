// The OME-Zarr writer, checked by the reference client: zarr-python (Debian's python3-zarr 2.13)
// reads each store and compares every level with values computed here independently (the
// level-0 values as stored and a plain 2×2×2 mean of the previous level for the others).

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <thread>

#include "test_support.hpp"
#include "unfurl/core/error.hpp"
#include "unfurl/volume/ingest.hpp"
#include "unfurl/volume/zarr_write.hpp"

namespace unfurl::volume {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;

// A level as stored: z, y, x dims and values (as floats) x fastest.
struct Level {
  int w, h, d;
  std::vector<float> v;
  float at(int x, int y, int z) const { return v[(std::size_t(z) * h + y) * w + x]; }
};

float quantizeRef(double v, ZarrDtype t) {
  if (t == ZarrDtype::Float32) return float(v);
  const double hi = t == ZarrDtype::UInt8 ? 255.0 : 65535.0;
  return float(std::min(hi, std::max(0.0, std::floor(v + 0.5))));
}

Level downsampleRef(const Level& a, ZarrDtype t) {
  Level b{(a.w + 1) / 2, (a.h + 1) / 2, (a.d + 1) / 2, {}};
  b.v.resize(std::size_t(b.w) * b.h * b.d);
  for (int z = 0; z < b.d; ++z)
    for (int y = 0; y < b.h; ++y)
      for (int x = 0; x < b.w; ++x) {
        double sum = 0;
        int n = 0;
        for (int dz = 0; dz < 2; ++dz)
          for (int dy = 0; dy < 2; ++dy)
            for (int dx = 0; dx < 2; ++dx) {
              const int X = 2 * x + dx, Y = 2 * y + dy, Z = 2 * z + dz;
              if (X < a.w && Y < a.h && Z < a.d) sum += a.at(X, Y, Z), ++n;
            }
        b.v[(std::size_t(z) * b.h + y) * b.w + x] = quantizeRef(sum / n, t);
      }
  return b;
}

void writeRaw(const fs::path& path, const Level& l, ZarrDtype t) {
  std::ofstream f(path, std::ios::binary);
  for (float q : l.v) {
    if (t == ZarrDtype::UInt8) {
      const std::uint8_t b = std::uint8_t(q);
      f.write(reinterpret_cast<const char*>(&b), 1);
    } else if (t == ZarrDtype::UInt16) {
      const std::uint16_t b = std::uint16_t(q);  // little-endian host (x86-64, aarch64)
      f.write(reinterpret_cast<const char*>(&b), 2);
    } else {
      f.write(reinterpret_cast<const char*>(&q), 4);
    }
  }
}

float inputValue(int x, int y, int z, ZarrDtype t) {
  switch (t) {
    case ZarrDtype::UInt8: return float((x * 7 + y * 13 + z * 31) % 256) + ((x + y) % 3 == 0 ? 0.5f : 0.0f);
    case ZarrDtype::UInt16: return float((x * 7 + y * 13 + z * 31) * 97 % 65536) - (x == 0 ? 100000.0f : 0.0f);
    case ZarrDtype::Float32: return 0.001f * float(x * 7 + y * 13) - 250.5f * float(z) + 1e-3f * float(x * y);
  }
  return 0;
}

// Runs the zarr-python check; returns false (and skips) when zarr is not installed.
bool checkWithZarrPython(const fs::path& spec) {
  if (!fs::exists("/usr/bin/python3")) return false;
  const std::string cmd =
      "/usr/bin/python3 '" + std::string(UNFURL_ZARR_CHECK_STORE) + "' '" + spec.string() + "' 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  std::string out;
  char buf[512];
  while (p && fgets(buf, sizeof buf, p)) out += buf;
  const int status = p ? pclose(p) : -1;
  const int code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  if (code == 77) return false;
  EXPECT_EQ(code, 0) << out;
  return true;
}

struct Layout {
  ZarrDtype dtype;
  const char* compressor;  // parseZarrCompression text
  std::array<int, 3> chunks;
  int levels;
};

class ZarrWriterLayout : public ::testing::TestWithParam<Layout> {};

TEST_P(ZarrWriterLayout, ZarrPythonReadsEveryLevelValueForValue) {
  const Layout L = GetParam();
  test::TempDir dir;
  const int W = 45, H = 38, D = 29;  // not multiples of the chunks: partial edge chunks and blocks
  ZarrVolumeOptions o;
  o.levels = L.levels;
  o.chunks = L.chunks;
  o.compression = parseZarrCompression(L.compressor);
  o.dtype = L.dtype;
  o.voxelSizeUm = 7.91;
  const fs::path out = dir / "scan.zarr";
  std::vector<Level> expected;
  expected.push_back({W, H, D, {}});
  {
    ZarrVolumeWriter writer(out, {W, H, D}, o);
    std::vector<float> slice(std::size_t(W) * H);
    for (int z = 0; z < D; ++z) {
      for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
          slice[std::size_t(y) * W + x] = inputValue(x, y, z, L.dtype);
          expected[0].v.push_back(quantizeRef(inputValue(x, y, z, L.dtype), L.dtype));
        }
      writer.addSlice(slice.data());
      EXPECT_FALSE(fs::exists(out));  // nothing that looks complete before finish()
    }
    const ZarrWriteResult r = writer.finish();
    ASSERT_EQ(int(r.levelDims.size()), L.levels);
    EXPECT_GT(r.chunksWritten, 0u);
  }
  for (int k = 1; k < L.levels; ++k) expected.push_back(downsampleRef(expected.back(), L.dtype));
  Json spec = {{"store", out.string()}, {"dtype", zarrDtypeName(L.dtype)}, {"chunks", L.chunks}, {"voxel_size", 7.91}};
  const ZarrCompression c = o.compression;
  spec["compressor"] = c.codec == "none" ? Json(nullptr)
                                         : Json{{"id", "blosc"},
                                                {"cname", c.codec},
                                                {"clevel", c.level},
                                                {"shuffle", c.shuffle == "none"   ? 0
                                                            : c.shuffle == "byte" ? 1
                                                                                  : 2}};
  for (int k = 0; k < L.levels; ++k) {
    const fs::path raw = dir / ("level" + std::to_string(k) + ".raw");
    writeRaw(raw, expected[std::size_t(k)], L.dtype);
    spec["levels"].push_back(
        {{"path", std::to_string(k)}, {"shape", {expected[k].d, expected[k].h, expected[k].w}}, {"raw", raw.string()}});
  }
  const fs::path specPath = dir / "spec.json";
  std::ofstream(specPath) << spec.dump();
  for (const auto& e : fs::directory_iterator(dir.path()))
    EXPECT_EQ(e.path().filename().string().find(".partial-"), std::string::npos) << e.path();
  if (!checkWithZarrPython(specPath)) GTEST_SKIP() << "zarr-python (/usr/bin/python3 -c 'import zarr') not available";
}

INSTANTIATE_TEST_SUITE_P(Layouts, ZarrWriterLayout,
                         ::testing::Values(Layout{ZarrDtype::UInt8, "zstd", {16, 16, 16}, 3},
                                           Layout{ZarrDtype::UInt16, "zstd:3:bit", {8, 16, 32}, 4},
                                           Layout{ZarrDtype::UInt16, "lz4:5:byte", {16, 16, 16}, 2},
                                           Layout{ZarrDtype::Float32, "zlib:1:none", {16, 8, 16}, 3},
                                           Layout{ZarrDtype::UInt8, "none", {32, 32, 32}, 1},
                                           Layout{ZarrDtype::Float32, "none", {7, 9, 11}, 2}),
                         [](const auto& info) {
                           return "L" + std::to_string(info.index) + "_" + zarrDtypeName(info.param.dtype);
                         });

TEST(ZarrWriter, AbandonedWriteLeavesNoStore) {
  test::TempDir dir;
  const fs::path out = dir / "a.zarr";
  {
    ZarrVolumeWriter writer(out, {10, 10, 10}, {});
    std::vector<float> slice(100, 1.0f);
    writer.addSlice(slice.data());
  }  // no finish(): e.g. the source failed or the user cancelled
  EXPECT_TRUE(fs::is_empty(dir.path()));
  {
    ZarrVolumeWriter writer(out, {10, 10, 10}, {});
    std::vector<float> slice(100, 1.0f);
    writer.addSlice(slice.data());
    test::expectError([&] { writer.finish(); }, Status::InvalidInput, {"1 slices given", "10"});
  }
  EXPECT_TRUE(fs::is_empty(dir.path()));
}

TEST(ZarrWriter, AnExistingOutputIsReplacedOnlyWhenAsked) {
  test::TempDir dir;
  const fs::path out = dir / "a.zarr";
  fs::create_directories(out);
  test::expectError([&] { ZarrVolumeWriter(out, {4, 4, 4}, {}); }, Status::Io, {"a.zarr", "already exists"});
  ZarrVolumeOptions o;
  o.overwrite = true;
  ZarrVolumeWriter writer(out, {4, 4, 4}, o);
  std::vector<float> slice(16, 3.0f);
  for (int z = 0; z < 4; ++z) writer.addSlice(slice.data());
  writer.finish();
  EXPECT_TRUE(fs::exists(out / ".zattrs"));
  EXPECT_TRUE(fs::exists(out / "0" / ".zarray"));
  EXPECT_TRUE(fs::exists(out / "0" / "0" / "0" / "0"));
}

TEST(ZarrWriter, CompressorTextIsParsedAndBadPartsAreNamed) {
  const ZarrCompression c = parseZarrCompression("lz4:7:byte");
  EXPECT_EQ(c.codec, "lz4");
  EXPECT_EQ(c.level, 7);
  EXPECT_EQ(c.shuffle, "byte");
  EXPECT_EQ(parseZarrCompression("zstd").shuffle, "bit");
  test::expectError([] { parseZarrCompression("brotli"); }, Status::InvalidInput, {"brotli"});
  test::expectError([] { parseZarrCompression("zstd:12"); }, Status::InvalidInput, {"level", "12"});
  test::expectError([] { parseZarrCompression("zstd:3:nibble"); }, Status::InvalidInput, {"nibble"});
}

// ingest SRC -o OUT.zarr from a NRRD: the zarr holds the source's uint16 values exactly.
TEST(ZarrWriter, IngestFromNrrdStoresTheSourceValuesAndCrop) {
  test::TempDir dir;
  const int W = 21, H = 17, D = 13;
  std::string text =
      "NRRD0004\ntype: uint16\ndimension: 3\nsizes: 21 17 13\nendian: little\nencoding: raw\n"
      "spacings: 7.91 7.91 7.91\n\n";
  Level level0{W - 3, H - 2, D - 1, {}};
  for (int z = 0; z < D; ++z)
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        const std::uint16_t v = std::uint16_t((x * 7 + y * 13 + z * 31) * 97 % 65536);
        text.push_back(char(v & 0xff));
        text.push_back(char(v >> 8));
        if (x >= 3 && y >= 2 && z >= 1) level0.v.push_back(float(v));
      }
  test::writeFile(dir / "scan.nrrd", text);
  IngestOptions ingest;
  ingest.crop = std::array<int, 6>{3, 2, 1, W, H, D};
  ZarrVolumeOptions o;
  o.levels = 2;
  o.chunks = {8, 8, 8};
  const ZarrIngestResult r = ingestToZarr(dir / "scan.nrrd", dir / "scan.zarr", ingest, o);
  EXPECT_EQ(r.slicesRead, D - 1);
  EXPECT_TRUE(r.warnings.empty()) << r.warnings[0];
  ASSERT_EQ(r.zarr.levelDims.size(), 2u);
  EXPECT_EQ(r.zarr.levelDims[0], (std::array<int, 3>{W - 3, H - 2, D - 1}));
  const Level level1 = downsampleRef(level0, ZarrDtype::UInt16);
  Json spec = {{"store", (dir / "scan.zarr").string()},
               {"dtype", "uint16"},
               {"chunks", {8, 8, 8}},
               {"voxel_size", 7.91},
               {"compressor", {{"id", "blosc"}, {"cname", "zstd"}, {"clevel", 3}, {"shuffle", 2}}}};
  writeRaw(dir / "l0.raw", level0, ZarrDtype::UInt16);
  writeRaw(dir / "l1.raw", level1, ZarrDtype::UInt16);
  // The crop's first voxel keeps its place: the level-0 translation (z, y, x) is (1, 2, 3) voxels,
  // level 1's adds half a level-0 voxel (its voxels are 2³ means).
  const double v = 7.91;
  spec["levels"] = {{{"path", "0"},
                     {"shape", {level0.d, level0.h, level0.w}},
                     {"raw", (dir / "l0.raw").string()},
                     {"translation", {1 * v, 2 * v, 3 * v}}},
                    {{"path", "1"},
                     {"shape", {level1.d, level1.h, level1.w}},
                     {"raw", (dir / "l1.raw").string()},
                     {"translation", {1.5 * v, 2.5 * v, 3.5 * v}}}};
  std::ofstream(dir / "spec.json") << spec.dump();
  test::expectError([&] { ingestToZarr(dir / "scan.nrrd", dir / "scan.zarr", ingest, o); }, Status::Io,
                    {"already exists"});
  // Read back, the crop sits where it was in the scan: the scan's voxel (x, y, z) is the store's
  // voxel (x, y, z); level 1's voxel i is sampled at the centre of its 2³ block; with
  // useTranslation off, index 0 is the store's first voxel.
  const Volume cropped = openZarrVolume((dir / "scan.zarr").string());
  EXPECT_EQ(cropped.info().indexMin, (std::array<int, 3>{3, 2, 1}));
  EXPECT_EQ(cropped.info().dims, (std::array<int, 3>{W - 3, H - 2, D - 1}));
  EXPECT_TRUE(cropped.info().warnings.empty());
  const auto scan = [&](int x, int y, int z) { return level0.at(x - 3, y - 2, z - 1); };
  for (const std::array<int, 3> p : {std::array<int, 3>{3, 2, 1}, {10, 9, 5}, {W - 1, H - 1, D - 1}})
    EXPECT_EQ(cropped.voxel(p[0], p[1], p[2]), scan(p[0], p[1], p[2])) << p[0] << " " << p[1] << " " << p[2];
  ZarrOpenOptions l1;
  l1.level = 1;
  const Volume coarse = openZarrVolume((dir / "scan.zarr").string(), l1);
  Sampler sc = coarse.sampler(Interpolation::Nearest);
  for (const std::array<int, 3> i : {std::array<int, 3>{0, 0, 0}, {4, 3, 2}}) {
    const Vec3d p{3 + 2 * i[0] + 0.5, 2 + 2 * i[1] + 0.5, 1 + 2 * i[2] + 0.5};
    EXPECT_EQ(sc.sampleIndex(p), level1.at(i[0], i[1], i[2]));
  }
  ZarrOpenOptions arrayOrigin;
  arrayOrigin.useTranslation = false;
  const Volume fromZero = openZarrVolume((dir / "scan.zarr").string(), arrayOrigin);
  EXPECT_EQ(fromZero.info().indexMin, (std::array<int, 3>{0, 0, 0}));
  EXPECT_EQ(fromZero.voxel(7, 7, 4), scan(10, 9, 5));
  IngestOptions downsample;
  downsample.downsample = 2;
  test::expectError([&] { ingestToZarr(dir / "scan.nrrd", dir / "d.zarr", downsample, o); }, Status::InvalidInput,
                    {"--levels"});
  if (!checkWithZarrPython(dir / "spec.json")) GTEST_SKIP() << "zarr-python not available";
}

// Writes a W × H × D .vdb whose voxel (x, y, z) of its extent holds value(x, y, z).
template <typename Value>
void writeVdbOf(const fs::path& path, int W, int H, int D, const Value& value, const BuildOptions& options) {
  VolumeBuilder builder(W, H, options);
  std::vector<float> slice(std::size_t(W) * H);
  for (int z = 0; z < D; ++z) {
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) slice[std::size_t(y) * W + x] = value(x, y, z);
    builder.addSlice(z, slice.data());
  }
  writeVolume(path, builder.finish());
}

// A .vdb as the source: its stored values (uint8 source dtype → uint8 store) in its own index
// space — the store's array indices are the .vdb's voxel indices (zeros before its extent), but for
// an axis whose extent starts below 0, which starts there (the level-0 translation says where).
TEST(ZarrWriter, IngestFromVdbStoresItsVoxelsAtTheirIndices) {
  test::TempDir dir;
  const int W = 19, H = 11, D = 9;
  BuildOptions b;
  b.sourceDtype = "uint8";
  b.voxelSizeUm = 3.5;
  b.indexMin = {4, -2, 7};
  const auto value = [](int x, int y, int z) { return float((x * 5 + y * 11 + z * 23) % 256); };
  writeVdbOf(dir / "v.vdb", W, H, D, value, b);
  // The store: x from index 0 (4 columns of air), y from −2, z from 0 (7 slices of air).
  const int SW = 4 + W, SH = H, SD = 7 + D;
  Level level0{SW, SH, SD, {}};
  for (int z = 0; z < SD; ++z)
    for (int y = 0; y < SH; ++y)
      for (int x = 0; x < SW; ++x) level0.v.push_back(x >= 4 && z >= 7 ? value(x - 4, y, z - 7) : 0.0f);
  ZarrVolumeOptions o;
  o.chunks = {4, 8, 16};
  const ZarrIngestResult r = ingestToZarr(dir / "v.vdb", dir / "v.zarr", {}, o);
  EXPECT_EQ(r.source.format, "vdb");
  EXPECT_EQ(r.zarr.levelDims[0], (std::array<int, 3>{SW, SH, SD}));
  EXPECT_TRUE(r.warnings.empty()) << r.warnings[0];
  // Sampled through the reader at the same indices: the same values, also between voxels; with
  // useTranslation off the .vdb's voxel (x, y, z) is the store's (x, y + 2, z).
  const Volume vdb = openVolume(dir / "v.vdb"), zarr = openZarrVolume((dir / "v.zarr").string());
  EXPECT_EQ(zarr.info().indexMin, (std::array<int, 3>{0, -2, 0}));
  Sampler sv = vdb.sampler(Interpolation::Trilinear), sz = zarr.sampler(Interpolation::Trilinear);
  for (const Vec3d p : {Vec3d{4, -2, 7}, Vec3d{10, 3, 12}, Vec3d{22, 8, 15}, Vec3d{9.25, 0.5, 11.75}})
    EXPECT_EQ(sz.sampleIndex(p), sv.sampleIndex(p)) << p.x << " " << p.y << " " << p.z;
  ZarrOpenOptions arrayOrigin;
  arrayOrigin.useTranslation = false;
  Sampler s0 = openZarrVolume((dir / "v.zarr").string(), arrayOrigin).sampler(Interpolation::Nearest);
  EXPECT_EQ(s0.sampleIndex(Vec3d{10, 5, 12}), vdb.voxel(10, 3, 12));
  // Into a .vdb again: the grid keeps the indices too (y from −2).
  const IngestResult again = ingest(dir / "v.vdb", dir / "again.vdb", {});
  EXPECT_EQ(again.volume.indexMin[1], -2);
  const Volume copy = openVolume(dir / "again.vdb");
  for (const std::array<int, 3> p : {std::array<int, 3>{4, -2, 7}, {10, 3, 12}, {22, 8, 15}})
    EXPECT_EQ(copy.voxel(p[0], p[1], p[2]), vdb.voxel(p[0], p[1], p[2])) << p[0] << " " << p[1] << " " << p[2];
  writeRaw(dir / "l0.raw", level0, ZarrDtype::UInt8);
  const Json spec = {{"store", (dir / "v.zarr").string()},
                     {"dtype", "uint8"},
                     {"chunks", {4, 8, 16}},
                     {"voxel_size", 3.5},
                     {"compressor", {{"id", "blosc"}, {"cname", "zstd"}}},
                     {"levels", {{{"path", "0"}, {"shape", {SD, SH, SW}}, {"raw", (dir / "l0.raw").string()}}}}};
  std::ofstream(dir / "spec.json") << spec.dump();
  if (!checkWithZarrPython(dir / "spec.json")) GTEST_SKIP() << "zarr-python not available";
}

// A zarr store as an ingest source: cropped into a .vdb (index space kept: the crop's voxels at their
// own indices) and into another store, value for value.
TEST(ZarrWriter, AZarrStoreIngestsCroppedIntoAVdbAndAnotherStore) {
  test::TempDir dir;
  const int W = 40, H = 30, D = 20;
  const auto value = [](int x, int y, int z) { return float((x * 7 + y * 13 + z * 29) % 1000); };
  writeVdbOf(dir / "v.vdb", W, H, D, value, {});
  ZarrVolumeOptions o;
  o.chunks = {8, 8, 8};
  ingestToZarr(dir / "v.vdb", dir / "v.zarr", {}, o);
  IngestOptions crop;
  crop.crop = std::array<int, 6>{5, 6, 7, 25, 21, 19};
  const IngestResult r = ingest(dir / "v.zarr", dir / "sub.vdb", crop);
  EXPECT_EQ(r.source.format, "zarr");
  EXPECT_EQ(r.volume.indexMin, (std::array<int, 3>{5, 6, 7}));
  EXPECT_EQ(r.volume.dims, (std::array<int, 3>{20, 15, 12}));
  const Volume sub = openVolume(dir / "sub.vdb");
  Sampler s = sub.sampler(Interpolation::Nearest);
  for (const Vec3d p : {Vec3d{5, 6, 7}, Vec3d{12, 13, 14}, Vec3d{24, 20, 18}})
    EXPECT_EQ(s.sampleIndex(p), value(int(p.x), int(p.y), int(p.z))) << p.x << " " << p.y << " " << p.z;
  ingestToZarr(dir / "v.zarr", dir / "copy.zarr", {}, o);
  const Volume copy = openZarrVolume((dir / "copy.zarr").string());
  Sampler c = copy.sampler(Interpolation::Nearest);
  for (const Vec3d p : {Vec3d{0, 0, 0}, Vec3d{39, 29, 19}, Vec3d{17, 3, 11}})
    EXPECT_EQ(c.sampleIndex(p), value(int(p.x), int(p.y), int(p.z)));
}

TEST(ZarrWriter, CancelledIngestLeavesNoStore) {
  test::TempDir dir;
  std::string text = "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 8 8 8\nencoding: raw\n\n" + std::string(512, 'x');
  test::writeFile(dir / "s.nrrd", text);
  int calls = 0;
  const Progress cancelAfterTwo([&](double, std::string_view) { return ++calls < 3; });
  test::expectError([&] { ingestToZarr(dir / "s.nrrd", dir / "s.zarr", {}, {}, cancelAfterTwo); }, Status::Cancelled,
                    {});
  EXPECT_FALSE(fs::exists(dir / "s.zarr"));
  for (const auto& e : fs::directory_iterator(dir.path())) EXPECT_EQ(e.path().filename(), "s.nrrd");
}

// Render outputs: a 2-D float image fed as tiles in scrambled order from two threads, and a layer
// stack (layers × H × W, chunks n × 128 × 128) with the render's options in .zattrs.
TEST(ZarrImageWriter, ZarrPythonReadsTileFedImagesAndLayerStacks) {
  test::TempDir dir;
  const int W = 300, H = 200;
  auto value = [](int x, int y, int l) { return float(x) * 0.25f - float(y) * 3.0f + float(l * 17) + 0.5f; };
  {  // 2-D float32, 64 × 64 tiles (not aligned with the 128 × 128 chunks)
    ZarrImageOptions o;
    o.compression = parseZarrCompression("zstd:3:bit");
    o.pixelSizeUm = 7.91;
    ZarrImageWriter writer(dir / "image.zarr", W, H, 0, o);
    std::vector<std::array<int, 2>> tiles;
    for (int y = 0; y < H; y += 64)
      for (int x = 0; x < W; x += 64) tiles.push_back({x, y});
    std::reverse(tiles.begin(), tiles.end());
    std::vector<std::thread> threads;
    for (int t = 0; t < 2; ++t)
      threads.emplace_back([&, t] {
        for (std::size_t i = std::size_t(t); i < tiles.size(); i += 2) {
          const auto [x0, y0] = tiles[i];
          const int w = std::min(64, W - x0), h = std::min(64, H - y0);
          std::vector<float> block(std::size_t(w) * h);
          for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) block[std::size_t(y) * w + x] = value(x0 + x, y0 + y, 0);
          writer.writeBlock(x0, y0, w, h, 0, 1, block.data());
        }
      });
    for (auto& th : threads) th.join();
    EXPECT_FALSE(fs::exists(dir / "image.zarr"));
    const ZarrWriteResult r = writer.finish();
    EXPECT_EQ(r.chunksWritten, 3u * 2u);
  }
  const int L = 5, LW = 150, LH = 130;
  {  // layer stack, uint16, chunks 5 × 128 × 128; whole layers at a time
    ZarrImageOptions o;
    o.dtype = ZarrDtype::UInt16;
    o.attributesJson = R"({"render": {"interpolation": "trilinear", "layers": 5}})";
    ZarrImageWriter writer(dir / "layers.zarr", LW, LH, L, o);
    for (int l = 0; l < L; ++l) {
      std::vector<float> layer(std::size_t(LW) * LH);
      for (int y = 0; y < LH; ++y)
        for (int x = 0; x < LW; ++x) layer[std::size_t(y) * LW + x] = value(x, y, l) + 1000.0f;
      writer.writeBlock(0, 0, LW, LH, l, 1, layer.data());
    }
    EXPECT_EQ(writer.finish().chunksWritten, 4u);
  }
  Level image{W, H, 1, {}}, layers{LW, LH, L, {}};
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) image.v.push_back(value(x, y, 0));
  for (int l = 0; l < L; ++l)
    for (int y = 0; y < LH; ++y)
      for (int x = 0; x < LW; ++x) layers.v.push_back(quantizeRef(value(x, y, l) + 1000.0, ZarrDtype::UInt16));
  writeRaw(dir / "image.raw", image, ZarrDtype::Float32);
  writeRaw(dir / "layers.raw", layers, ZarrDtype::UInt16);
  const Json imageSpec = {
      {"store", (dir / "image.zarr").string()},
      {"axes", {"y", "x"}},
      {"dtype", "float32"},
      {"chunks", {128, 128}},
      {"compressor", {{"id", "blosc"}, {"cname", "zstd"}, {"clevel", 3}, {"shuffle", 2}}},
      {"levels", {{{"path", "0"}, {"shape", {H, W}}, {"scale", {7.91, 7.91}}, {"raw", (dir / "image.raw").string()}}}}};
  const Json layerSpec = {
      {"store", (dir / "layers.zarr").string()},
      {"dtype", "uint16"},
      {"chunks", {5, 128, 128}},
      {"compressor", {{"id", "blosc"}, {"cname", "zstd"}}},
      {"attributes", {{"unfurl", {{"render", {{"interpolation", "trilinear"}, {"layers", 5}}}}}}},
      {"levels",
       {{{"path", "0"}, {"shape", {L, LH, LW}}, {"scale", {1, 1, 1}}, {"raw", (dir / "layers.raw").string()}}}}};
  std::ofstream(dir / "image.json") << imageSpec.dump();
  std::ofstream(dir / "layers.json") << layerSpec.dump();
  if (!checkWithZarrPython(dir / "image.json")) GTEST_SKIP() << "zarr-python not available";
  checkWithZarrPython(dir / "layers.json");
}

TEST(ZarrImageWriter, MissingOrTwiceWrittenPixelsAreErrorsAndLeaveNoStore) {
  test::TempDir dir;
  std::vector<float> block(100 * 100, 1.0f);
  {
    ZarrImageWriter writer(dir / "a.zarr", 200, 100, 0, {});
    writer.writeBlock(0, 0, 100, 100, 0, 1, block.data());
    test::expectError([&] { writer.writeBlock(50, 50, 10, 10, 0, 1, block.data()); }, Status::InvalidInput,
                      {"written twice"});
    test::expectError([&] { writer.writeBlock(150, 0, 100, 100, 0, 1, block.data()); }, Status::InvalidInput,
                      {"outside the image"});
    test::expectError([&] { writer.finish(); }, Status::InvalidInput, {"a.zarr", "never completely written"});
  }
  EXPECT_TRUE(fs::is_empty(dir.path()));
  test::expectError(
      [&] {
        ZarrImageOptions o;
        o.attributesJson = "[1, 2]";
        ZarrImageWriter(dir / "b.zarr", 10, 10, 0, o);
      },
      Status::InvalidInput, {"not a JSON object"});
  EXPECT_TRUE(fs::is_empty(dir.path()));
}

}  // namespace
}  // namespace unfurl::volume
