// C API volumes: dense creation and batch sampling (index and world space, every interpolation)
// against a linear field, .vdb write / open, ingest of an NRRD into memory and to a file, cancel,
// and the core's errors coming out with their status and message.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "capi_test_support.hpp"

namespace unfurl::capi_test {
namespace {

double linearField(double x, double y, double z) { return x + 10.0 * y + 100.0 * z; }

std::vector<float> sample(const unfurl_volume_t* v, int32_t space, int32_t interpolation,
                          const std::vector<double>& points) {
  unfurl_sample_options_t o;
  unfurl_sample_options_init(&o, sizeof o);
  o.space = space;
  o.interpolation = interpolation;
  std::vector<float> values(points.size() / 3, -1.0f);
  EXPECT_EQ(unfurl_volume_sample(v, &o, values.size(), points.data(), values.data()), UNFURL_STATUS_OK)
      << unfurl_last_error(nullptr);
  return values;
}

// A uint16 NRRD of 5 × 4 × 3 voxels with value 1000 + x + 7y + 31z.
std::uint16_t nrrdValue(int x, int y, int z) { return std::uint16_t(1000 + x + 7 * y + 31 * z); }
void writeNrrd(const std::filesystem::path& path) {
  std::string text = "NRRD0004\ntype: uint16\ndimension: 3\nsizes: 5 4 3\nendian: little\nencoding: raw\n\n";
  for (int z = 0; z < 3; ++z)
    for (int y = 0; y < 4; ++y)
      for (int x = 0; x < 5; ++x) {
        const std::uint16_t v = nrrdValue(x, y, z);
        text.push_back(char(v & 0xff));
        text.push_back(char(v >> 8));
      }
  test::writeFile(path, text);
}

TEST(CApiVolume, SamplesABatchOfPointsInIndexAndWorldSpaceExactlyOnALinearField) {
  const Context ctx = makeContext(2);
  const Volume v = apiVolume(
      ctx.get(), 9, 8, 7, [](int x, int y, int z) { return linearField(x, y, z); }, 2.0);
  std::vector<double> index, world;
  for (int i = 0; i < 20000; ++i) {  // several sampler chunks
    const double x = 0.5 + 7.0 * ((i * 37) % 1000) / 1000.0, y = 0.25 + 6.5 * ((i * 91) % 1000) / 1000.0,
                 z = 5.9 * ((i * 53) % 1000) / 1000.0;
    index.insert(index.end(), {x, y, z});
    world.insert(world.end(), {2.0 * x, 2.0 * y, 2.0 * z});
  }
  const std::vector<float> a = sample(v.get(), UNFURL_SPACE_INDEX, UNFURL_INTERPOLATION_TRILINEAR, index);
  const std::vector<float> b = sample(v.get(), UNFURL_SPACE_WORLD, UNFURL_INTERPOLATION_TRILINEAR, world);
  const std::vector<float> c = sample(v.get(), UNFURL_SPACE_INDEX, UNFURL_INTERPOLATION_TRICUBIC, index);
  for (std::size_t i = 0; i < a.size(); ++i) {
    const double expected = linearField(index[3 * i], index[3 * i + 1], index[3 * i + 2]);
    ASSERT_NEAR(a[i], expected, 2e-3) << i;
    ASSERT_NEAR(b[i], expected, 2e-3) << i;
    const bool interior = index[3 * i] >= 1.0 && index[3 * i] <= 7.0 && index[3 * i + 1] >= 1.0 &&
                          index[3 * i + 1] <= 6.0 && index[3 * i + 2] >= 1.0 && index[3 * i + 2] <= 5.0;
    if (interior) {
      ASSERT_NEAR(c[i], expected, 2e-3) << i;  // Catmull-Rom: exact on linear fields inside
    }
  }
  // Nearest: the closest voxel's value; outside: the background (0).
  const std::vector<float> n =
      sample(v.get(), UNFURL_SPACE_INDEX, UNFURL_INTERPOLATION_NEAREST, {2.4, 3.6, 1.2, 50.0, 1.0, 1.0});
  EXPECT_EQ(n[0], float(linearField(2, 4, 1)));
  EXPECT_EQ(n[1], 0.0f);
  // The same values on one thread.
  const Context one = makeContext(1);
  const Volume w = apiVolume(
      one.get(), 9, 8, 7, [](int x, int y, int z) { return linearField(x, y, z); }, 2.0);
  EXPECT_EQ(sample(w.get(), UNFURL_SPACE_INDEX, UNFURL_INTERPOLATION_TRILINEAR, index), a);
}

TEST(CApiVolume, ANonFinitePointIsAnInvalidArgumentNamingItAndNothingIsWritten) {
  const Context ctx = makeContext(1);
  const Volume v = apiVolume(ctx.get(), 4, 4, 4, [](int, int, int) { return 1.0; });
  const std::vector<double> points = {1, 1, 1, 2, 2, 2, 1, NAN, 1};
  std::vector<float> values(3, -7.0f);
  expectFailure(
      outcome(ctx.get(), [&] { return unfurl_volume_sample(v.get(), nullptr, 3, points.data(), values.data()); }),
      UNFURL_STATUS_INVALID_ARGUMENT, {"unfurl_volume_sample", "point 2"});
  EXPECT_EQ(values, std::vector<float>(3, -7.0f));
  unfurl_sample_options_t o;
  unfurl_sample_options_init(&o, sizeof o);
  o.space = 5;
  expectFailure(outcome(ctx.get(), [&] { return unfurl_volume_sample(v.get(), &o, 1, points.data(), values.data()); }),
                UNFURL_STATUS_INVALID_ARGUMENT, {"space is 5"});
}

TEST(CApiVolume, CreateRefusesEmptyDimensions) {
  const Context ctx = makeContext(1);
  const int32_t dims[3] = {4, 0, 2};
  const float values[1] = {0.0f};
  unfurl_volume_t* v = nullptr;
  expectFailure(outcome(ctx.get(), [&] { return unfurl_volume_create(ctx.get(), dims, values, nullptr, &v); }),
                UNFURL_STATUS_INVALID_ARGUMENT, {"dims[1] is 0"});
  EXPECT_EQ(v, nullptr);
}

TEST(CApiVolume, WritesAndOpensAVdbWithItsInfo) {
  test::TempDir dir;
  const Context ctx = makeContext(1);
  const Volume v = apiVolume(
      ctx.get(), 6, 5, 4, [](int x, int y, int z) { return 1.0 + linearField(x, y, z); }, 3.5);
  const std::string path = (dir / "v.vdb").string();
  ASSERT_EQ(unfurl_volume_write(v.get(), path.c_str(), nullptr), UNFURL_STATUS_OK) << unfurl_last_error(ctx.get());
  unfurl_volume_t* opened = nullptr;
  ASSERT_EQ(unfurl_volume_open(ctx.get(), path.c_str(), nullptr, &opened), UNFURL_STATUS_OK)
      << unfurl_last_error(ctx.get());
  const Volume w(opened);
  unfurl_volume_info_t info;
  info.struct_size = sizeof info;
  ASSERT_EQ(unfurl_volume_get_info(w.get(), &info), UNFURL_STATUS_OK);
  EXPECT_EQ(std::string(info.path), path);
  EXPECT_EQ(info.dims[0], 6);
  EXPECT_EQ(info.dims[1], 5);
  EXPECT_EQ(info.dims[2], 4);
  EXPECT_EQ(info.voxel_size_um, 3.5);
  EXPECT_STREQ(info.value_type, "float");
  EXPECT_EQ(info.has_stats, 1);
  EXPECT_EQ(info.min, 1.0);
  EXPECT_EQ(info.max, 1.0 + linearField(5, 4, 3));
  const std::vector<double> points = {2.5, 3.25, 1.75};
  EXPECT_NEAR(sample(w.get(), UNFURL_SPACE_INDEX, UNFURL_INTERPOLATION_TRILINEAR, points)[0],
              1.0 + linearField(2.5, 3.25, 1.75), 1e-3);
  // The core's errors keep their status and message.
  unfurl_volume_open_options_t o;
  unfurl_volume_open_options_init(&o, sizeof o);
  o.grid_name = "density";
  expectFailure(outcome(ctx.get(), [&] { return unfurl_volume_open(ctx.get(), path.c_str(), &o, &opened); }),
                UNFURL_STATUS_INVALID_INPUT, {"density", "intensity"});
  EXPECT_EQ(opened, nullptr);
  const std::string missing = (dir / "missing.vdb").string();
  expectFailure(outcome(ctx.get(), [&] { return unfurl_volume_open(ctx.get(), missing.c_str(), nullptr, &opened); }),
                UNFURL_STATUS_IO, {missing});
}

// unfurl_volume_open takes a zarr store too (here a hand-written uncompressed v2 array, z, y, x).
TEST(CApiVolume, OpensAZarrStore) {
  test::TempDir dir;
  const std::filesystem::path store = dir / "s.zarr";
  std::filesystem::create_directories(store);
  test::writeFile(store / ".zarray",
                  R"({"zarr_format":2,"shape":[3,4,5],"chunks":[2,2,4],"dtype":"|u1","fill_value":9,)"
                  R"("order":"C","filters":null,"compressor":null})");
  auto value = [](int x, int y, int z) { return 1 + x + 5 * y + 20 * z; };  // < 256
  for (int cz = 0; cz < 2; ++cz) {
    for (int cy = 0; cy < 2; ++cy) {
      for (int cx = 0; cx < 2; ++cx) {
        if (cz == 1 && cy == 1 && cx == 1) continue;  // missing: the fill value
        std::string chunk;
        for (int z = 0; z < 2; ++z) {
          for (int y = 0; y < 2; ++y) {
            for (int x = 0; x < 4; ++x) chunk += char(value(cx * 4 + x, cy * 2 + y, cz * 2 + z) & 0xFF);
          }
        }
        test::writeFile(store / (std::to_string(cz) + "." + std::to_string(cy) + "." + std::to_string(cx)), chunk);
      }
    }
  }
  const Context ctx = makeContext(1);
  unfurl_volume_t* opened = nullptr;
  ASSERT_EQ(unfurl_volume_open(ctx.get(), store.string().c_str(), nullptr, &opened), UNFURL_STATUS_OK)
      << unfurl_last_error(ctx.get());
  const Volume w(opened);
  unfurl_volume_info_t info;
  info.struct_size = sizeof info;
  ASSERT_EQ(unfurl_volume_get_info(w.get(), &info), UNFURL_STATUS_OK);
  EXPECT_EQ(info.dims[0], 5);
  EXPECT_EQ(info.dims[1], 4);
  EXPECT_EQ(info.dims[2], 3);
  const std::vector<double> points = {3, 1, 2, 4, 3, 2, 1.5, 0, 0};
  const std::vector<float> got = sample(w.get(), UNFURL_SPACE_INDEX, UNFURL_INTERPOLATION_NEAREST, points);
  EXPECT_EQ(got[0], float(value(3, 1, 2)));
  EXPECT_EQ(got[1], 9.0f);  // chunk (1, 1, 1) is missing
  EXPECT_EQ(sample(w.get(), UNFURL_SPACE_INDEX, UNFURL_INTERPOLATION_TRILINEAR, points)[2],
            0.5f * float(value(1, 0, 0) + value(2, 0, 0)));
  EXPECT_EQ(info.voxel_size_um, 1.0);
  // The zarr options: a voxel size, a cache too small for one chunk.
  unfurl_volume_open_options_t o;
  unfurl_volume_open_options_init(&o, sizeof o);
  EXPECT_EQ(o.zarr_level, 0);
  EXPECT_EQ(o.zarr_cache_bytes, 0u);
  o.zarr_voxel_size_um = 2.5;
  ASSERT_EQ(unfurl_volume_open(ctx.get(), store.string().c_str(), &o, &opened), UNFURL_STATUS_OK)
      << unfurl_last_error(ctx.get());
  const Volume w2(opened);
  ASSERT_EQ(unfurl_volume_get_info(w2.get(), &info), UNFURL_STATUS_OK);
  EXPECT_EQ(info.voxel_size_um, 2.5);
  o.zarr_cache_bytes = 10;
  expectFailure(outcome(ctx.get(), [&] { return unfurl_volume_open(ctx.get(), store.string().c_str(), &o, &opened); }),
                UNFURL_STATUS_INVALID_INPUT, {"cache"});
  o.zarr_cache_bytes = 0;
  // An OME level-0 translation of (1, 2, 3) voxels (z, y, x) places the array at x 3, y 2, z 1
  // (index_min); zarr_origin_array starts it at 0 again.
  test::writeFile(store / ".zgroup", R"({"zarr_format":2})");
  std::filesystem::create_directories(store / "0");
  for (const auto& e : std::filesystem::directory_iterator(store)) {
    if (e.is_regular_file() && e.path().filename() != ".zgroup") {
      std::filesystem::rename(e.path(), store / "0" / e.path().filename());
    }
  }
  test::writeFile(store / ".zattrs",
                  R"({"multiscales":[{"version":"0.4","axes":[{"name":"z"},{"name":"y"},{"name":"x"}],)"
                  R"("datasets":[{"path":"0","coordinateTransformations":[{"type":"scale","scale":[2,2,2]},)"
                  R"({"type":"translation","translation":[2,4,6]}]}]}]})");
  ASSERT_EQ(unfurl_volume_open(ctx.get(), store.string().c_str(), nullptr, &opened), UNFURL_STATUS_OK)
      << unfurl_last_error(ctx.get());
  const Volume placed(opened);
  ASSERT_EQ(unfurl_volume_get_info(placed.get(), &info), UNFURL_STATUS_OK);
  EXPECT_EQ(info.index_min[0], 3);
  EXPECT_EQ(info.index_min[1], 2);
  EXPECT_EQ(info.index_min[2], 1);
  EXPECT_EQ(sample(placed.get(), UNFURL_SPACE_INDEX, UNFURL_INTERPOLATION_NEAREST, {6, 3, 3})[0],
            float(value(3, 1, 2)));
  o.zarr_voxel_size_um = 0.0;
  o.zarr_origin_array = 1;
  ASSERT_EQ(unfurl_volume_open(ctx.get(), store.string().c_str(), &o, &opened), UNFURL_STATUS_OK)
      << unfurl_last_error(ctx.get());
  const Volume fromZero(opened);
  ASSERT_EQ(unfurl_volume_get_info(fromZero.get(), &info), UNFURL_STATUS_OK);
  EXPECT_EQ(info.index_min[0], 0);
  EXPECT_EQ(sample(fromZero.get(), UNFURL_SPACE_INDEX, UNFURL_INTERPOLATION_NEAREST, {3, 1, 2})[0],
            float(value(3, 1, 2)));
  o.zarr_origin_array = 2;
  expectFailure(outcome(ctx.get(), [&] { return unfurl_volume_open(ctx.get(), store.string().c_str(), &o, &opened); }),
                UNFURL_STATUS_INVALID_ARGUMENT, {"zarr_origin_array"});
  o.zarr_origin_array = 0;
  o.zarr_level = 1;
  expectFailure(outcome(ctx.get(), [&] { return unfurl_volume_open(ctx.get(), store.string().c_str(), &o, &opened); }),
                UNFURL_STATUS_INVALID_INPUT, {"level 1", "1 level"});
  // Bad metadata: INVALID_INPUT naming the document.
  test::writeFile(store / "0" / ".zarray", R"({"zarr_format":2})");
  expectFailure(
      outcome(ctx.get(), [&] { return unfurl_volume_open(ctx.get(), store.string().c_str(), nullptr, &opened); }),
      UNFURL_STATUS_INVALID_INPUT, {".zarray", "shape"});
}

TEST(CApiVolume, IngestsAnNrrdIntoMemoryAndIntoAFile) {
  test::TempDir dir;
  writeNrrd(dir / "scan.nrrd");
  const Context ctx = makeContext(1);
  unfurl_ingest_options_t o;
  unfurl_ingest_options_init(&o, sizeof o);
  o.voxel_size_um = 4.0;
  unfurl_volume_t* raw = nullptr;
  ASSERT_EQ(unfurl_volume_ingest(ctx.get(), (dir / "scan.nrrd").c_str(), nullptr, &o, &raw), UNFURL_STATUS_OK)
      << unfurl_last_error(ctx.get());
  const Volume memory(raw);
  std::vector<double> points;
  for (int z = 0; z < 3; ++z)
    for (int y = 0; y < 4; ++y)
      for (int x = 0; x < 5; ++x) points.insert(points.end(), {double(x), double(y), double(z)});
  const std::vector<float> values = sample(memory.get(), UNFURL_SPACE_INDEX, UNFURL_INTERPOLATION_NEAREST, points);
  for (std::size_t i = 0; i < values.size(); ++i) {
    ASSERT_EQ(values[i], float(nrrdValue(int(points[3 * i]), int(points[3 * i + 1]), int(points[3 * i + 2])))) << i;
  }
  const std::string vdb = (dir / "scan.vdb").string();
  raw = nullptr;
  ASSERT_EQ(unfurl_volume_ingest(ctx.get(), (dir / "scan.nrrd").c_str(), vdb.c_str(), &o, &raw), UNFURL_STATUS_OK)
      << unfurl_last_error(ctx.get());
  const Volume file(raw);
  unfurl_volume_info_t info;
  info.struct_size = sizeof info;
  ASSERT_EQ(unfurl_volume_get_info(file.get(), &info), UNFURL_STATUS_OK);
  EXPECT_STREQ(info.source_dtype, "uint16");
  EXPECT_EQ(info.voxel_size_um, 4.0);
  EXPECT_EQ(std::string(info.path), vdb);
  EXPECT_EQ(sample(file.get(), UNFURL_SPACE_INDEX, UNFURL_INTERPOLATION_NEAREST, points), values);
  // Writing without keeping a handle.
  ASSERT_EQ(unfurl_volume_ingest(ctx.get(), (dir / "scan.nrrd").c_str(), (dir / "again.vdb").c_str(), &o, nullptr),
            UNFURL_STATUS_OK);
  EXPECT_TRUE(std::filesystem::exists(dir / "again.vdb"));
}

TEST(CApiVolume, ACancelledIngestReturnsCancelledAndLeavesNoFile) {
  test::TempDir dir;
  writeNrrd(dir / "scan.nrrd");
  int calls = 0;
  unfurl_context_options_t c;
  unfurl_context_options_init(&c, sizeof c);
  c.threads = 1;
  c.progress_callback = [](void* user, double, const char*) {
    ++*static_cast<int*>(user);
    return 0;
  };
  c.progress_user = &calls;
  unfurl_context_t* raw = nullptr;
  ASSERT_EQ(unfurl_context_create(&c, &raw), UNFURL_STATUS_OK);
  const Context ctx(raw);
  unfurl_volume_t* v = nullptr;
  expectFailure(outcome(ctx.get(),
                        [&] {
                          return unfurl_volume_ingest(ctx.get(), (dir / "scan.nrrd").c_str(), (dir / "out.vdb").c_str(),
                                                      nullptr, &v);
                        }),
                UNFURL_STATUS_CANCELLED, {"cancelled"});
  EXPECT_EQ(v, nullptr);
  EXPECT_EQ(calls, 1);
  std::vector<std::string> left;
  for (const auto& e : std::filesystem::directory_iterator(dir.path())) left.push_back(e.path().filename().string());
  EXPECT_EQ(left, std::vector<std::string>{"scan.nrrd"});
}

TEST(CApiVolume, IngestOfABadSourceKeepsTheCoresStatusAndMessage) {
  test::TempDir dir;
  test::writeFile(dir / "bad.nrrd", "NRRD0004\ntype: uint16\ndimension: 3\nsizes: 5 4 3\nendian: little\n\n");
  const Context ctx = makeContext(1);
  unfurl_volume_t* v = nullptr;
  expectFailure(
      outcome(ctx.get(),
              [&] { return unfurl_volume_ingest(ctx.get(), (dir / "bad.nrrd").c_str(), nullptr, nullptr, &v); }),
      UNFURL_STATUS_INVALID_INPUT, {"bad.nrrd", "encoding"});
}

}  // namespace
}  // namespace unfurl::capi_test
