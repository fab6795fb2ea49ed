#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "slice_source.hpp"
#include "source_test_helpers.hpp"
#include "test_support.hpp"
#include "tiff_writers.hpp"

namespace {

using namespace unfurl::test;

constexpr int kW = 64, kH = 48, kD = 6;

TEST(TiffSource, ReadsUint16FolderWithLzwStripsVoxelForVoxel) {
  TempDir dir;
  const auto volume = makeVolume<std::uint16_t>(kW, kH, kD, pattern16);
  TiffLayout layout;
  layout.compression = COMPRESSION_LZW;
  layout.predictor = PREDICTOR_HORIZONTAL;
  layout.rowsPerStrip = 5;  // the last strip is short
  writeTiffFolder(dir / "vol", volume, kW, kH, kD, sliceName, layout);
  writeFile(dir / "vol" / "notes.txt", "not a slice");
  writeFile(dir / "vol" / "preview.png", "not a slice either");

  const auto source = openTiffSource(dir / "vol");
  const auto& info = source->info();
  EXPECT_EQ(info.format, "tiff-stack");
  EXPECT_EQ(info.dtype, "uint16");
  EXPECT_EQ(info.width, kW);
  EXPECT_EQ(info.height, kH);
  EXPECT_EQ(info.depth, kD);
  EXPECT_FALSE(info.voxelSizeUm.has_value());
  EXPECT_TRUE(info.warnings.empty());
  EXPECT_EQ(*std::max_element(volume.begin(), volume.end()), 65535);
  EXPECT_GT(std::count_if(volume.begin(), volume.end(), [](std::uint16_t v) { return v >= 32768; }), 1000);
  expectVoxelForVoxel(*source, volume);
}

TEST(TiffSource, ReadsUint8FolderUncompressedAndPackBits) {
  TempDir dir;
  const auto volume = makeVolume<std::uint8_t>(kW, kH, kD, pattern8);
  writeTiffFolder(dir / "plain", volume, kW, kH, kD, sliceName);
  TiffLayout packBits;
  packBits.compression = COMPRESSION_PACKBITS;
  packBits.rowsPerStrip = 16;
  writeTiffFolder(dir / "packbits", volume, kW, kH, kD, sliceName, packBits);
  for (const char* name : {"plain", "packbits"}) {
    SCOPED_TRACE(name);
    const auto source = openTiffSource(dir / name);
    EXPECT_EQ(source->info().dtype, "uint8");
    expectVoxelForVoxel(*source, volume);
  }
}

TEST(TiffSource, ReadsFloat32TilesWithDeflateCroppedAtTheImageEdge) {
  TempDir dir;
  constexpr int w = 50, h = 37, d = 3;  // 16 x 16 tiles do not divide 50 x 37
  const auto volume = makeVolume<float>(w, h, d, patternF);
  TiffLayout layout;
  layout.compression = COMPRESSION_ADOBE_DEFLATE;
  layout.tileWidth = 16;
  layout.tileHeight = 16;
  writeTiffFolder(
      dir / "vol", volume, w, h, d, [](int z) { return "slice_" + std::to_string(z) + ".tiff"; }, layout);
  const auto source = openTiffSource(dir / "vol");
  EXPECT_EQ(source->info().dtype, "float32");
  EXPECT_EQ(source->info().width, w);
  EXPECT_EQ(source->info().height, h);
  expectVoxelForVoxel(*source, volume);
}

TEST(TiffSource, ReadsTiledUint16WithLzw) {
  TempDir dir;
  constexpr int w = 40, h = 33, d = 2;
  const auto volume = makeVolume<std::uint16_t>(w, h, d, pattern16);
  TiffLayout layout;
  layout.compression = COMPRESSION_LZW;
  layout.tileWidth = 32;
  layout.tileHeight = 16;
  writeTiffFolder(dir / "vol", volume, w, h, d, sliceName, layout);
  expectVoxelForVoxel(*openTiffSource(dir / "vol"), volume);
}

TEST(TiffSource, ReadsSignedInt8AndInt16) {
  TempDir dir;
  const auto v8 = makeVolume<std::int8_t>(kW, kH, 2, patternS8);
  const auto v16 = makeVolume<std::int16_t>(kW, kH, 2, patternS16);
  writeTiffFolder(dir / "s8", v8, kW, kH, 2, sliceName);
  writeTiffFolder(dir / "s16", v16, kW, kH, 2, sliceName);
  const auto s8 = openTiffSource(dir / "s8");
  const auto s16 = openTiffSource(dir / "s16");
  EXPECT_EQ(s8->info().dtype, "int8");
  EXPECT_EQ(s16->info().dtype, "int16");
  EXPECT_EQ(*std::max_element(v16.begin(), v16.end()), 32767);
  EXPECT_LT(*std::min_element(v16.begin(), v16.end()), -32000);
  EXPECT_LT(*std::min_element(v8.begin(), v8.end()), -100);
  expectVoxelForVoxel(*s8, v8);
  expectVoxelForVoxel(*s16, v16);
}

TEST(TiffSource, WarnsThat32BitIntegersLosePrecision) {
  TempDir dir;
  const auto volume = makeVolume<std::uint32_t>(8, 4, 2, [](int x, int y, int z) { return x + 10 * y + 100 * z; });
  writeTiffFolder(dir / "vol", volume, 8, 4, 2, sliceName);
  const auto source = openTiffSource(dir / "vol");
  EXPECT_EQ(source->info().dtype, "uint32");
  ASSERT_EQ(source->info().warnings.size(), 1u);
  EXPECT_TRUE(contains(source->info().warnings[0], "uint32")) << source->info().warnings[0];
  EXPECT_TRUE(contains(source->info().warnings[0], "precision")) << source->info().warnings[0];
  expectVoxelForVoxel(*source, volume);
}

TEST(TiffSource, OrdersSlicesByTheLastNumberInTheirNames) {
  TempDir dir;
  constexpr int w = 8, h = 5;
  const auto volume = makeVolume<std::uint16_t>(w, h, 4, pattern16);
  fs::create_directories(dir / "vol");
  // Slices 8, 9, 10, 11: "9" < "10" numerically though not as text; the scan number 2 is ignored.
  const char* names[4] = {"scan2_slice_8.tif", "scan2_slice_9.TIF", "scan2_slice_10.tiff", "scan2_slice_11.tif"};
  for (int z = 0; z < 4; ++z) {
    writeTiff(dir / "vol" / names[z], volume.data() + std::size_t(z) * w * h, w, h);
  }
  writeFile(dir / "vol" / "._scan2_slice_12.tif", "macOS resource fork, hidden");
  const auto source = openTiffSource(dir / "vol");
  EXPECT_EQ(source->info().depth, 4);
  expectVoxelForVoxel(*source, volume);
}

TEST(TiffSource, ReadsAMultiPageTiff) {
  TempDir dir;
  const auto volume = makeVolume<std::uint16_t>(kW, kH, kD, pattern16);
  TiffLayout layout;
  layout.compression = COMPRESSION_ADOBE_DEFLATE;
  layout.rowsPerStrip = 7;
  writeTiff(dir / "stack.tif", volume.data(), kW, kH, layout, kD);
  const auto source = openTiffSource(dir / "stack.tif");
  EXPECT_EQ(source->info().format, "tiff-multipage");
  EXPECT_EQ(source->info().depth, kD);
  expectVoxelForVoxel(*source, volume);
}

TEST(TiffSource, MultiPageTiffSkipsPages) {
  TempDir dir;
  const auto volume = makeVolume<std::uint8_t>(16, 8, 5, pattern8);
  writeTiff(dir / "stack.tif", volume.data(), 16, 8, {}, 5);
  const auto source = openTiffSource(dir / "stack.tif");
  std::vector<float> out(16 * 8);
  for (int z : {1, 3, 4}) {
    source->readSlice(z, out.data());
    for (int i = 0; i < 16 * 8; ++i) ASSERT_EQ(out[std::size_t(i)], float(volume[std::size_t(z * 128 + i)])) << z;
  }
}

TEST(TiffSource, ReadsAVolumeCartographerFolderWithMetaJson) {
  TempDir dir;
  const auto volume = makeVolume<std::uint16_t>(kW, kH, kD, pattern16);
  writeTiffFolder(dir / "20230205180739", volume, kW, kH, kD, sliceName);
  writeFile(dir / "20230205180739" / "meta.json",
            R"({"height": 48, "max": 65535.0, "min": 0.0, "name": "20230205180739", "slices": 6,)"
            R"( "type": "vol", "uuid": "20230205180739", "voxelsize": 7.91, "width": 64})");
  const auto source = openTiffSource(dir / "20230205180739");
  ASSERT_TRUE(source->info().voxelSizeUm.has_value());
  EXPECT_DOUBLE_EQ(*source->info().voxelSizeUm, 7.91);
  EXPECT_EQ(source->info().format, "tiff-stack");
  expectVoxelForVoxel(*source, volume);
}

TEST(TiffSource, RejectsMetaJsonWhoseSizesDifferFromTheSlices) {
  TempDir dir;
  const auto volume = makeVolume<std::uint16_t>(kW, kH, kD, pattern16);
  writeTiffFolder(dir / "vol", volume, kW, kH, kD, sliceName);
  writeFile(dir / "vol" / "meta.json", R"({"width": 100, "height": 48, "slices": 6, "voxelsize": 7.91})");
  expectError([&] { openTiffSource(dir / "vol"); }, Status::InvalidInput,
              {"meta.json", "width 100", "00000.tif", "64 x 48"});
  writeFile(dir / "vol" / "meta.json", R"({"width": 64, "height": 48, "slices": 9, "voxelsize": 7.91})");
  expectError([&] { openTiffSource(dir / "vol"); }, Status::InvalidInput,
              {"meta.json", "9 slices", "6 TIFF slices", "00000.tif", "00005.tif"});
  writeFile(dir / "vol" / "meta.json", R"({"width": 64, "voxelsize": "big"})");
  expectError([&] { openTiffSource(dir / "vol"); }, Status::InvalidInput, {"meta.json", "voxelsize"});
  writeFile(dir / "vol" / "meta.json", "{not json");
  expectError([&] { openTiffSource(dir / "vol"); }, Status::InvalidInput, {"meta.json", "not valid JSON"});
}

TEST(TiffSource, RejectsAGapInTheNumbering) {
  TempDir dir;
  const auto volume = makeVolume<std::uint8_t>(4, 4, 1, pattern8);
  fs::create_directories(dir / "vol");
  for (int n : {15, 16, 18, 19}) writeTiff(dir / "vol" / sliceName(n), volume.data(), 4, 4);
  expectError([&] { openTiffSource(dir / "vol"); }, Status::InvalidInput,
              {(dir / "vol").string(), "missing slice 17 between 00016.tif and 00018.tif"});
  fs::remove(dir / "vol" / sliceName(18));
  fs::remove(dir / "vol" / sliceName(19));
  writeTiff(dir / "vol" / sliceName(20), volume.data(), 4, 4);
  expectError([&] { openTiffSource(dir / "vol"); }, Status::InvalidInput,
              {"missing slices 17 to 19 between 00016.tif and 00020.tif"});
}

TEST(TiffSource, RejectsTwoSlicesWithTheSameNumber) {
  TempDir dir;
  const auto volume = makeVolume<std::uint8_t>(4, 4, 1, pattern8);
  fs::create_directories(dir / "vol");
  for (const char* name : {"0.tif", "1.tif", "001.tif", "2.tif"}) writeTiff(dir / "vol" / name, volume.data(), 4, 4);
  expectError([&] { openTiffSource(dir / "vol"); }, Status::InvalidInput,
              {"two slices numbered 1", "001.tif", "1.tif"});
}

TEST(TiffSource, RejectsAFolderWithoutTiffSlices) {
  TempDir dir;
  fs::create_directories(dir / "empty");
  expectError([&] { openTiffSource(dir / "empty"); }, Status::InvalidInput,
              {(dir / "empty").string(), "no TIFF slices"});
  writeFile(dir / "empty" / "readme.txt", "hello");
  expectError([&] { openTiffSource(dir / "empty"); }, Status::InvalidInput, {"no TIFF slices"});
}

TEST(TiffSource, RejectsATiffWithoutANumberInItsName) {
  TempDir dir;
  const auto volume = makeVolume<std::uint8_t>(4, 4, 1, pattern8);
  fs::create_directories(dir / "vol");
  writeTiff(dir / "vol" / "0000.tif", volume.data(), 4, 4);
  writeTiff(dir / "vol" / "mask.tif", volume.data(), 4, 4);
  expectError([&] { openTiffSource(dir / "vol"); }, Status::InvalidInput, {"mask.tif", "no number in its name"});
}

TEST(TiffSource, RejectsASliceOfADifferentSizeWhenItIsRead) {
  TempDir dir;
  const auto volume = makeVolume<std::uint16_t>(kW, kH, 3, pattern16);
  writeTiffFolder(dir / "vol", volume, kW, kH, 3, sliceName);
  writeTiff(dir / "vol" / sliceName(2), volume.data(), 32, 32);
  const auto source = openTiffSource(dir / "vol");
  std::vector<float> out(std::size_t(kW) * kH);
  source->readSlice(0, out.data());
  source->readSlice(1, out.data());
  expectError([&] { source->readSlice(2, out.data()); }, Status::InvalidInput,
              {"00002.tif", "32 x 32 uint16", "00000.tif", "64 x 48 uint16"});
}

TEST(TiffSource, RejectsASliceOfADifferentType) {
  TempDir dir;
  const auto volume = makeVolume<std::uint16_t>(kW, kH, 2, pattern16);
  writeTiffFolder(dir / "vol", volume, kW, kH, 2, sliceName);
  const auto floats = makeVolume<float>(kW, kH, 1, patternF);
  writeTiff(dir / "vol" / sliceName(1), floats.data(), kW, kH);
  const auto source = openTiffSource(dir / "vol");
  std::vector<float> out(std::size_t(kW) * kH);
  expectError([&] { source->readSlice(1, out.data()); }, Status::InvalidInput,
              {"00001.tif", "64 x 48 float32", "00000.tif", "64 x 48 uint16"});
}

TEST(TiffSource, RejectsAMultiPageTiffWhosePagesDiffer) {
  TempDir dir;
  const auto volume = makeVolume<std::uint8_t>(16, 8, 3, pattern8);
  TIFF* tiff = TIFFOpen((dir / "stack.tif").c_str(), "w");
  ASSERT_NE(tiff, nullptr);
  writeTiffImage(tiff, volume.data(), 16, 8, {});
  TIFFWriteDirectory(tiff);
  writeTiffImage(tiff, volume.data(), 16, 8, {});
  TIFFWriteDirectory(tiff);
  writeTiffImage(tiff, volume.data(), 8, 8, {});
  TIFFWriteDirectory(tiff);
  TIFFClose(tiff);
  const auto source = openTiffSource(dir / "stack.tif");
  EXPECT_EQ(source->info().depth, 3);
  std::vector<float> out(16 * 8);
  source->readSlice(0, out.data());
  expectError([&] { source->readSlice(2, out.data()); }, Status::InvalidInput,
              {"stack.tif", "page 2", "8 x 8 uint8", "page 0 is 16 x 8 uint8"});
}

TEST(TiffSource, RejectsRgbTiff) {
  TempDir dir;
  const auto volume = makeVolume<std::uint8_t>(8, 8, 1, pattern8);
  TiffLayout rgb;
  rgb.samplesPerPixel = 3;
  writeTiff(dir / "rgb.tif", volume.data(), 8, 8, rgb);
  expectError([&] { openTiffSource(dir / "rgb.tif"); }, Status::InvalidInput,
              {"rgb.tif", "3 samples per pixel; need 1 (greyscale)"});
}

TEST(TiffSource, RejectsPaletteTiff) {
  TempDir dir;
  const auto volume = makeVolume<std::uint8_t>(8, 8, 1, pattern8);
  TiffLayout palette;
  palette.palette = true;
  writeTiff(dir / "palette.tif", volume.data(), 8, 8, palette);
  expectError([&] { openTiffSource(dir / "palette.tif"); }, Status::InvalidInput,
              {"palette.tif", "palette (colour-mapped) image"});
}

TEST(TiffSource, ReportsATruncatedTiffAsAnIoErrorWithoutPrintingToStderr) {
  TempDir dir;
  const auto volume = makeVolume<std::uint16_t>(kW, kH, 2, pattern16);
  TiffLayout layout;
  layout.compression = COMPRESSION_LZW;
  writeTiffFolder(dir / "vol", volume, kW, kH, 2, sliceName, layout);
  const fs::path cut = dir / "vol" / sliceName(1);
  fs::resize_file(cut, fs::file_size(cut) / 2);  // libtiff writes the directory last: it is gone
  const auto source = openTiffSource(dir / "vol");
  std::vector<float> out(std::size_t(kW) * kH);
  source->readSlice(0, out.data());
  testing::internal::CaptureStderr();
  const std::string message = errorOf([&] { source->readSlice(1, out.data()); }, Status::Io);
  const std::string printed = testing::internal::GetCapturedStderr();
  EXPECT_TRUE(contains(message, cut.string())) << message;
  EXPECT_TRUE(contains(message, "not a readable TIFF")) << message;
  EXPECT_EQ(printed, "") << "libtiff printed to stderr";
}

TEST(TiffSource, ReportsCorruptCompressedDataWithLibtiffsReason) {
  TempDir dir;
  const auto volume = makeVolume<std::uint16_t>(kW, kH, 1, pattern16);
  TiffLayout layout;
  layout.compression = COMPRESSION_ADOBE_DEFLATE;
  const fs::path path = dir / "bad.tif";
  writeTiff(path, volume.data(), kW, kH, layout);
  // Overwrite the (only) strip's compressed bytes: the zlib header check then fails.
  std::uint64_t offset = 0, count = 0;
  {
    TIFF* tiff = TIFFOpen(path.c_str(), "r");
    ASSERT_NE(tiff, nullptr);
    offset = TIFFGetStrileOffset(tiff, 0);
    count = TIFFGetStrileByteCount(tiff, 0);
    TIFFClose(tiff);
  }
  ASSERT_GT(count, 2u);
  std::string bytes = readFile(path);
  for (std::uint64_t i = 0; i < count; ++i) bytes[std::size_t(offset + i)] = char(0xff);
  writeFile(path, bytes);
  const auto source = openTiffSource(path);
  std::vector<float> out(std::size_t(kW) * kH);
  testing::internal::CaptureStderr();
  const std::string message = errorOf([&] { source->readSlice(0, out.data()); }, Status::Io);
  EXPECT_EQ(testing::internal::GetCapturedStderr(), "");
  EXPECT_TRUE(contains(message, path.string())) << message;
  EXPECT_TRUE(contains(message, "cannot decode strip 0")) << message;
  EXPECT_TRUE(contains(message, "ZIP")) << message;  // libtiff's module name for Deflate
}

// A header declaring a 40000 x 40000 uint16 slice (3.2 GB) over a few bytes of data: refused when
// the source is opened, before ingest allocates a slice, naming the file and what does not fit.
TEST(TiffSource, RefusesAHugeDeclaredSliceInASmallFileWhenOpened) {
  TempDir dir;
  for (const std::uint16_t compression : {COMPRESSION_NONE, COMPRESSION_ADOBE_DEFLATE}) {
    SCOPED_TRACE(compression);
    const fs::path path = dir / "huge.tif";
    ASSERT_NO_FATAL_FAILURE(writeOneStripTiff(path, 40000, 40000, 16, 0, compression, 64));
    const std::string m = errorOf([&] { openTiffSource(path); }, Status::Io);
    EXPECT_TRUE(contains(m, path.string())) << m;
    EXPECT_TRUE(contains(m, "40000 x 40000 uint16")) << m;
    EXPECT_TRUE(contains(m, compression == COMPRESSION_NONE ? "past the end of the file" : "Deflate data")) << m;
  }
}

TEST(TiffSource, RejectsMissingPathsAndNonTiffFiles) {
  TempDir dir;
  expectError([&] { openTiffSource(dir / "nothing.tif"); }, Status::Io, {"nothing.tif", "no such file"});
  writeFile(dir / "fake.tif", "this is not a TIFF file at all");
  testing::internal::CaptureStderr();
  expectError([&] { openTiffSource(dir / "fake.tif"); }, Status::Io, {"fake.tif", "not a readable TIFF"});
  EXPECT_EQ(testing::internal::GetCapturedStderr(), "");
  writeFile(dir / "empty.tif", "");
  expectError([&] { openTiffSource(dir / "empty.tif"); }, Status::Io, {"empty.tif", "empty file"});
}

TEST(TiffSource, RefusesSlicesOutOfOrder) {
  TempDir dir;
  const auto volume = makeVolume<std::uint8_t>(4, 4, 3, pattern8);
  writeTiffFolder(dir / "vol", volume, 4, 4, 3, sliceName);
  const auto source = openTiffSource(dir / "vol");
  std::vector<float> out(16);
  source->readSlice(1, out.data());
  expectError([&] { source->readSlice(0, out.data()); }, Status::Internal, {"increasing z"});
  expectError([&] { source->readSlice(3, out.data()); }, Status::Internal, {"increasing z"});
}

}  // namespace
