// C API rendering on a known answer: a plane at z = 10 through a volume whose value is linear in
// x and z, with uvs equal to its x, y. Region renders against the whole image and against the
// TIFF / EXR files, layers, clamping to a neighbour, cancel, errors, smaller option structs, and
// two threads on one context with their own handles; a render cut into units (begin, unit, finish)
// gives the bytes of the whole render.

#include <gtest/gtest.h>

#include <cmath>
#include <cstddef>
#include <cstring>
#include <filesystem>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include "capi_test_support.hpp"
#include "unfurl/core/tiled_image.hpp"

namespace unfurl::capi_test {
namespace {

double field(double x, double /*y*/, double z) { return 100.0 + z + 0.5 * x; }

// The plane [5, 25] × [5, 20] at height z (1-voxel grid), uv = (x − 5, y − 5): pixel (px, py) of
// a render at scale s has its centre on the surface point (5 + (px + 0.5)/s, 20 − (py + 0.5)/s, z).
struct Scene {
  Context ctx;
  Volume volume;
  Mesh mesh;
  UvMap uv;
};

Mesh planeMesh(unfurl_context_t* ctx, double z, segment::Mesh* out = nullptr) {
  segment::Mesh plane = test::makeGrid(20, 15, 1.0);
  for (Vec3d& p : plane.positions) p = p + Vec3d{5.0, 5.0, z};
  if (out != nullptr) *out = plane;
  return apiMesh(ctx, plane);
}

UvMap planeUv(const unfurl_mesh_t* mesh, const segment::Mesh& plane) {
  std::vector<double> uvs;
  for (const Vec3d& p : plane.positions) uvs.insert(uvs.end(), {p.x - 5.0, p.y - 5.0});
  unfurl_uvmap_t* uv = nullptr;
  EXPECT_EQ(unfurl_uvmap_create(mesh, uvs.data(), &uv), UNFURL_STATUS_OK);
  return UvMap(uv);
}

Scene makeScene(Context ctx, double z = 10.0) {
  Scene s;
  s.ctx = std::move(ctx);
  s.volume = apiVolume(s.ctx.get(), 40, 30, 24, [](int x, int y, int zz) { return field(x, y, zz); });
  segment::Mesh plane;
  s.mesh = planeMesh(s.ctx.get(), z, &plane);
  s.uv = planeUv(s.mesh.get(), plane);
  return s;
}

unfurl_render_options_t options(int32_t method = UNFURL_RENDER_INTERSECTION) {
  unfurl_render_options_t o;
  unfurl_render_options_init(&o, sizeof o);
  o.method = method;
  o.tile_size = 16;
  return o;
}

unfurl_render_grid_t gridOf(const unfurl_uvmap_t* uv, const unfurl_render_options_t& o) {
  unfurl_render_grid_t g;
  g.struct_size = sizeof g;
  EXPECT_EQ(unfurl_render_get_grid(uv, &o, &g), UNFURL_STATUS_OK);
  return g;
}

std::vector<float> renderRegion(const Scene& s, const unfurl_render_options_t& o, const unfurl_region_t* region,
                                std::size_t planes = 1, std::vector<std::uint8_t>* mask = nullptr,
                                unfurl_render_info_t* info = nullptr) {
  const unfurl_render_grid_t g = gridOf(s.uv.get(), o);
  const std::size_t w = region ? std::size_t(region->width) : std::size_t(g.width);
  const std::size_t h = region ? std::size_t(region->height) : std::size_t(g.height);
  std::vector<float> values(w * h * planes, -1.0f);
  if (mask) mask->assign(w * h, 7);
  EXPECT_EQ(unfurl_render_region(s.volume.get(), s.uv.get(), &o, region, values.data(), values.size(),
                                 mask ? mask->data() : nullptr, info),
            UNFURL_STATUS_OK)
      << unfurl_last_error(s.ctx.get());
  return values;
}

/// What rendering `region` (nullptr: the whole grid) of `uv` (nullptr: the scene's map) with `o` into
/// the first `count` floats of `values` gives.
Outcome regionOutcome(const Scene& s, const unfurl_render_options_t& o, const unfurl_region_t* region,
                      std::vector<float>& values, std::size_t count, const unfurl_uvmap_t* uv = nullptr) {
  return outcome(s.ctx.get(), [&] {
    return unfurl_render_region(s.volume.get(), uv ? uv : s.uv.get(), &o, region, values.data(), count, nullptr,
                                nullptr);
  });
}

TEST(CApiRender, EveryPixelIsTheVolumeAtItsSurfacePoint) {
  const Scene s = makeScene(makeContext(2));
  unfurl_render_options_t o = options();
  o.scale = 2.0;
  const unfurl_render_grid_t g = gridOf(s.uv.get(), o);
  ASSERT_EQ(g.width, 40);
  ASSERT_EQ(g.height, 30);
  EXPECT_EQ(g.tiles_x, 3);
  EXPECT_EQ(g.layers, 1);
  std::vector<std::uint8_t> mask;
  unfurl_render_info_t info;
  info.struct_size = sizeof info;
  const std::vector<float> v = renderRegion(s, o, nullptr, 1, &mask, &info);
  for (int py = 0; py < g.height; ++py) {
    for (int px = 0; px < g.width; ++px) {
      const std::size_t i = std::size_t(py) * std::size_t(g.width) + std::size_t(px);
      ASSERT_EQ(mask[i], 1) << px << ", " << py;
      ASSERT_NEAR(v[i], field(5.0 + (px + 0.5) / 2.0, 0.0, 10.0), 1e-3) << px << ", " << py;
    }
  }
  EXPECT_EQ(info.width, 40);
  EXPECT_EQ(info.covered_pixels, 1200u);
  EXPECT_NEAR(info.min_value, field(5.25, 0, 10), 1e-3);
  EXPECT_NEAR(info.max_value, field(24.75, 0, 10), 1e-3);
}

TEST(CApiRender, ARegionHasExactlyThePixelsOfTheWholeImage) {
  const Scene s = makeScene(makeContext(2));
  for (int32_t method : {UNFURL_RENDER_COMPOSITE, UNFURL_RENDER_LAYERS}) {
    unfurl_render_options_t o = options(method);
    o.scale = 1.7;
    o.radius = 3.0;
    o.layers = 5;
    o.filter = UNFURL_FILTER_MEAN;
    const unfurl_render_grid_t g = gridOf(s.uv.get(), o);
    const std::size_t planes = method == UNFURL_RENDER_LAYERS ? 5 : 1;
    EXPECT_EQ(std::size_t(g.layers), planes);
    const std::vector<float> whole = renderRegion(s, o, nullptr, planes);
    const unfurl_region_t region{7, 5, 19, 13};  // across tile boundaries (16 px tiles)
    std::vector<std::uint8_t> mask;
    const std::vector<float> part = renderRegion(s, o, &region, planes, &mask);
    for (std::size_t p = 0; p < planes; ++p) {
      for (int y = 0; y < region.height; ++y) {
        for (int x = 0; x < region.width; ++x) {
          const float a =
              part[(p * std::size_t(region.height) + std::size_t(y)) * std::size_t(region.width) + std::size_t(x)];
          const float b = whole[(p * std::size_t(g.height) + std::size_t(y + region.y0)) * std::size_t(g.width) +
                                std::size_t(x + region.x0)];
          ASSERT_EQ(a, b) << "plane " << p << " pixel " << x << ", " << y;
        }
      }
    }
    if (method == UNFURL_RENDER_LAYERS) {
      // Layer l samples offset (l − 2) × interval along +z: field(x, z = 10 + l − 2).
      const double x = 5.0 + (region.x0 + 0.5) / 1.7;
      for (std::size_t l = 0; l < planes; ++l) {
        EXPECT_NEAR(part[l * std::size_t(region.width) * std::size_t(region.height)],
                    field(x, 0, 10.0 + double(l) - 2.0), 1e-3);
      }
    }
  }
}

TEST(CApiRender, FilesHoldTheSameValuesAsTheBuffer) {
  test::TempDir dir;
  const Scene s = makeScene(makeContext(2));
  unfurl_render_options_t o = options(UNFURL_RENDER_COMPOSITE);
  o.radius = 2.0;
  o.sample_type = UNFURL_SAMPLE_FLOAT32;
  const std::vector<float> buffer = renderRegion(s, o, nullptr);
  const unfurl_render_grid_t g = gridOf(s.uv.get(), o);
  for (const char* name : {"out.tif", "out.exr"}) {
    const std::string path = (dir / name).string();
    unfurl_render_info_t info;
    info.struct_size = sizeof info;
    ASSERT_EQ(unfurl_render_to_file(s.volume.get(), s.uv.get(), &o, path.c_str(), &info), UNFURL_STATUS_OK)
        << unfurl_last_error(s.ctx.get());
    EXPECT_EQ(info.width, g.width);
    EXPECT_EQ(info.covered_pixels, std::uint64_t(g.width) * std::uint64_t(g.height));
    const ImageF image = std::string(name) == "out.tif" ? readTiffAsFloat(path) : readExr(path);
    ASSERT_EQ(image.width(), g.width);
    ASSERT_EQ(image.height(), g.height);
    for (std::size_t i = 0; i < buffer.size(); ++i) ASSERT_EQ(image.data()[i], buffer[i]) << name << " " << i;
  }
  // A layer stack into a folder of TIFFs.
  unfurl_render_options_t layers = options(UNFURL_RENDER_LAYERS);
  layers.layers = 3;
  layers.sample_type = UNFURL_SAMPLE_FLOAT32;
  const std::string stack = (dir / "stack").string();
  ASSERT_EQ(unfurl_render_to_file(s.volume.get(), s.uv.get(), &layers, stack.c_str(), nullptr), UNFURL_STATUS_OK)
      << unfurl_last_error(s.ctx.get());
  const ImageF top = readTiffAsFloat(dir / "stack" / "02.tif");
  EXPECT_NEAR(top.at(0, 0), field(5.5, 0, 11.0), 1e-3);
}

TEST(CApiRender, ClampingToANeighbourStopsTheSamplesBeforeIt) {
  const Scene s = makeScene(makeContext(2));
  segment::Mesh neighbourPlane;
  const Mesh neighbour = planeMesh(s.ctx.get(), 13.5, &neighbourPlane);  // 3.5 voxels above
  unfurl_render_options_t o = options(UNFURL_RENDER_COMPOSITE);
  o.radius = 6.0;
  o.direction = 1;  // z = 10 .. 16
  const unfurl_region_t region{2, 3, 5, 4};
  const std::vector<float> free = renderRegion(s, o, &region);
  const unfurl_mesh_t* neighbours[] = {neighbour.get()};
  o.clamp_to_neighbours = 1;
  o.neighbour_margin = 1.0;
  o.neighbours = neighbours;
  o.neighbour_count = 1;
  const std::vector<float> clamped = renderRegion(s, o, &region);
  const double x = 5.0 + (region.x0 + 0.5);
  EXPECT_NEAR(free[0], field(x, 0, 16.0), 1e-3);
  EXPECT_NEAR(clamped[0], field(x, 0, 12.0), 1e-3);  // offsets up to 3.5 − 1 = 2.5: z = 10, 11, 12
  o.neighbours = nullptr;
  expectFailure(outcome(s.ctx.get(), [&] { return unfurl_render_get_grid(s.uv.get(), &o, nullptr); }),
                UNFURL_STATUS_INVALID_ARGUMENT, {"grid is NULL"});
  unfurl_render_grid_t g;
  g.struct_size = sizeof g;
  expectFailure(outcome(s.ctx.get(), [&] { return unfurl_render_get_grid(s.uv.get(), &o, &g); }),
                UNFURL_STATUS_INVALID_ARGUMENT, {"options.neighbours is NULL"});
}

TEST(CApiRender, CancelReturnsCancelledAndLeavesNoFile) {
  test::TempDir dir;
  const Scene s = makeScene(makeContext(2));
  int calls = 0;
  ASSERT_EQ(unfurl_context_set_progress_callback(
                s.ctx.get(),
                [](void* user, double, const char* stage) {
                  EXPECT_NE(std::string(stage).find("render"), std::string::npos) << stage;
                  return ++*static_cast<int*>(user) < 2 ? 1 : 0;  // cancel at the second report
                },
                &calls),
            UNFURL_STATUS_OK);
  unfurl_render_options_t o = options(UNFURL_RENDER_COMPOSITE);
  o.preview_path = nullptr;
  const std::string path = (dir / "out.tif").string(), mask = (dir / "mask.tif").string();
  o.mask_path = mask.c_str();
  expectFailure(outcome(s.ctx.get(),
                        [&] { return unfurl_render_to_file(s.volume.get(), s.uv.get(), &o, path.c_str(), nullptr); }),
                UNFURL_STATUS_CANCELLED, {"cancelled"});
  EXPECT_EQ(calls, 2);
  EXPECT_TRUE(std::filesystem::is_empty(dir.path()));  // no image, no mask, no temporary
  calls = 0;
  std::vector<float> values(20 * 15);
  expectFailure(regionOutcome(s, o, nullptr, values, values.size()), UNFURL_STATUS_CANCELLED, {"cancelled"});
}

TEST(CApiRender, BadRegionsBuffersAndMeshesAreRefusedWithAMessage) {
  const Scene s = makeScene(makeContext(1));
  const unfurl_render_options_t o = options();
  std::vector<float> values(20 * 15);
  const unfurl_region_t outside{15, 0, 6, 4};
  expectFailure(regionOutcome(s, o, &outside, values, values.size()), UNFURL_STATUS_INVALID_ARGUMENT,
                {"region (15, 0) + 6 x 4", "20 x 15"});
  const unfurl_region_t empty{0, 0, 0, 4};
  EXPECT_EQ(
      unfurl_render_region(s.volume.get(), s.uv.get(), &o, &empty, values.data(), values.size(), nullptr, nullptr),
      UNFURL_STATUS_INVALID_ARGUMENT);
  expectFailure(regionOutcome(s, o, nullptr, values, values.size() - 1), UNFURL_STATUS_BUFFER_TOO_SMALL,
                {"299 floats", "needs 300"});
  // A mesh far outside the volume: the core's message, for files and regions alike.
  segment::Mesh plane;
  const Mesh far = planeMesh(s.ctx.get(), 500.0, &plane);
  const UvMap farUv = planeUv(far.get(), plane);
  expectFailure(regionOutcome(s, o, nullptr, values, values.size(), farUv.get()), UNFURL_STATUS_INVALID_INPUT,
                {"lies outside the volume's index bounds"});
  test::TempDir dir;
  expectFailure(
      outcome(s.ctx.get(),
              [&] { return unfurl_render_to_file(s.volume.get(), farUv.get(), &o, (dir / "x.tif").c_str(), nullptr); }),
      UNFURL_STATUS_INVALID_INPUT, {"lies outside the volume's index bounds"});
  expectFailure(
      outcome(s.ctx.get(),
              [&] { return unfurl_render_to_file(s.volume.get(), s.uv.get(), &o, (dir / "x.png").c_str(), nullptr); }),
      UNFURL_STATUS_INVALID_INPUT, {"x.png"});
  unfurl_render_options_t negative = options(UNFURL_RENDER_COMPOSITE);
  negative.radius = -1.0;
  expectFailure(regionOutcome(s, negative, nullptr, values, values.size()), UNFURL_STATUS_INVALID_INPUT,
                {"radius must be finite and >= 0"});
}

TEST(CApiRender, AnOlderSmallerOptionsStructGetsTheDefaultsForTheRest) {
  const Scene s = makeScene(makeContext(1));
  unfurl_render_options_t o;
  std::memset(&o, 0x7f, sizeof o);  // garbage beyond the caller's fields
  o.struct_size = offsetof(unfurl_render_options_t, radius);
  o.method = UNFURL_RENDER_INTERSECTION;
  o.filter = UNFURL_FILTER_MAX;
  const unfurl_render_grid_t g = gridOf(s.uv.get(), o);
  EXPECT_EQ(g.tile_size, 256);  // the default, not the garbage
  EXPECT_EQ(g.scale, 1.0);
  EXPECT_EQ(g.width, 20);
  const std::vector<float> v = renderRegion(s, o, nullptr);
  EXPECT_NEAR(v[0], field(5.5, 0, 10), 1e-3);
}

TEST(CApiRender, TwoThreadsOnOneContextWithTheirOwnHandlesGetTheSerialResults) {
  const Context ctx = makeContext(2);
  auto work = [&](double z, std::vector<float>& out, std::string& error) {
    const Volume volume = apiVolume(ctx.get(), 40, 30, 24, [](int x, int y, int zz) { return field(x, y, zz); });
    segment::Mesh plane;
    const Mesh mesh = planeMesh(ctx.get(), z, &plane);
    const UvMap uv = flattenWith(mesh.get(), UNFURL_FLATTEN_LSCM, ctx.get());
    unfurl_render_options_t o = options(UNFURL_RENDER_COMPOSITE);
    o.radius = 2.0;
    const unfurl_render_grid_t g = gridOf(uv.get(), o);
    out.assign(std::size_t(g.width) * std::size_t(g.height), 0.0f);
    for (int repeat = 0; repeat < 3; ++repeat) {
      EXPECT_EQ(unfurl_render_region(volume.get(), uv.get(), &o, nullptr, out.data(), out.size(), nullptr, nullptr),
                UNFURL_STATUS_OK);
    }
    unfurl_mesh_t* none = nullptr;
    const std::string missing = "/nonexistent/" + std::to_string(z) + ".obj";
    unfurl_mesh_load(ctx.get(), missing.c_str(), nullptr, &none);
    error = unfurl_last_error(ctx.get());
  };
  std::vector<float> a, b, serialA, serialB;
  std::string errorA, errorB, serialErrorA, serialErrorB;
  work(8.0, serialA, serialErrorA);
  work(12.0, serialB, serialErrorB);
  std::thread t1([&] { work(8.0, a, errorA); });
  std::thread t2([&] { work(12.0, b, errorB); });
  t1.join();
  t2.join();
  EXPECT_EQ(a, serialA);
  EXPECT_EQ(b, serialB);
  EXPECT_NE(a, b);
  EXPECT_NE(errorA.find("/nonexistent/8"), std::string::npos) << errorA;
  EXPECT_NE(errorB.find("/nonexistent/12"), std::string::npos) << errorB;
}

TEST(CApiRender, UnitsRenderedOneByOneInAnyOrderGiveTheWholeRendersStore) {
  test::TempDir dir;
  const Scene s = makeScene(makeContext(2));
  unfurl_render_options_t o = options(UNFURL_RENDER_COMPOSITE);
  o.radius = 2.0;
  o.scale = 20.0;  // 400 x 300 px: 19 rows of 16-px tiles, 8 per unit
  o.sample_type = UNFURL_SAMPLE_FLOAT32;
  // The same store name in two folders (the name is in the store's metadata).
  std::filesystem::create_directories(dir / "want");
  std::filesystem::create_directories(dir / "got");
  const std::string want = (dir / "want" / "r.zarr").string(), got = (dir / "got" / "r.zarr").string();
  unfurl_render_info_t whole;
  whole.struct_size = sizeof whole;
  ASSERT_EQ(unfurl_render_to_file(s.volume.get(), s.uv.get(), &o, want.c_str(), &whole), UNFURL_STATUS_OK)
      << unfurl_last_error(s.ctx.get());
  unfurl_unit_plan_t plan;
  plan.struct_size = sizeof plan;
  ASSERT_EQ(unfurl_render_units_begin(s.volume.get(), s.uv.get(), &o, got.c_str(), 0, &plan), UNFURL_STATUS_OK)
      << unfurl_last_error(s.ctx.get());
  EXPECT_EQ(plan.units, 3);
  EXPECT_EQ(plan.tile_rows_per_unit, 8);
  EXPECT_EQ(plan.width, 400);
  EXPECT_EQ(plan.height, 300);
  EXPECT_EQ(plan.units_complete, 0);
  std::uint64_t covered = 0;
  for (int32_t unit : {1, 2, 0}) {
    unfurl_unit_info_t info;
    info.struct_size = sizeof info;
    ASSERT_EQ(unfurl_render_unit(s.volume.get(), s.uv.get(), &o, got.c_str(), unit, &info), UNFURL_STATUS_OK)
        << unfurl_last_error(s.ctx.get());
    EXPECT_EQ(info.unit, unit);
    EXPECT_EQ(info.tile_row0, unit * 8);
    EXPECT_EQ(info.tile_row1, std::min(19, unit * 8 + 8));
    EXPECT_EQ(info.skipped, 0);
    EXPECT_EQ(info.bytes_fetched, 0u) << "an in-memory volume fetches nothing";
    covered += info.covered_pixels;
  }
  EXPECT_EQ(covered, whole.covered_pixels);
  // A retried task: the unit is complete, so it is checked and not rendered again.
  unfurl_unit_info_t again;
  again.struct_size = sizeof again;
  ASSERT_EQ(unfurl_render_unit(s.volume.get(), s.uv.get(), &o, got.c_str(), 1, &again), UNFURL_STATUS_OK);
  EXPECT_EQ(again.skipped, 1);
  unfurl_render_info_t info;
  info.struct_size = sizeof info;
  ASSERT_EQ(unfurl_render_units_finish(s.uv.get(), &o, got.c_str(), &info), UNFURL_STATUS_OK)
      << unfurl_last_error(s.ctx.get());
  EXPECT_EQ(info.covered_pixels, whole.covered_pixels);
  EXPECT_EQ(info.samples, whole.samples);
  EXPECT_DOUBLE_EQ(info.min_value, whole.min_value);
  EXPECT_DOUBLE_EQ(info.max_value, whole.max_value);
  EXPECT_FALSE(std::filesystem::exists(got + ".partial-units"));
  EXPECT_EQ(test::storeFiles(got), test::storeFiles(want));
}

TEST(CApiRender, UnitsOfAStoreWithPyramidLevelsGiveTheWholeRendersStore) {
  test::TempDir dir;
  const Scene s = makeScene(makeContext(1));
  unfurl_render_options_t o = options(UNFURL_RENDER_COMPOSITE);
  o.scale = 20.0;     // 400 x 300 px
  o.zarr_levels = 2;  // units of 256 px rows: 16 rows of 16-px tiles
  std::filesystem::create_directories(dir / "want");
  std::filesystem::create_directories(dir / "got");
  const std::string want = (dir / "want" / "r.zarr").string(), got = (dir / "got" / "r.zarr").string();
  ASSERT_EQ(unfurl_render_to_file(s.volume.get(), s.uv.get(), &o, want.c_str(), nullptr), UNFURL_STATUS_OK)
      << unfurl_last_error(s.ctx.get());
  ASSERT_TRUE(std::filesystem::exists(dir / "want" / "r.zarr" / "1" / ".zarray"));
  unfurl_unit_plan_t plan;
  plan.struct_size = sizeof plan;
  ASSERT_EQ(unfurl_render_units_begin(s.volume.get(), s.uv.get(), &o, got.c_str(), 0, &plan), UNFURL_STATUS_OK);
  EXPECT_EQ(plan.tile_rows_per_unit, 16);
  ASSERT_EQ(plan.units, 2);
  for (int32_t unit : {1, 0}) {
    ASSERT_EQ(unfurl_render_unit(s.volume.get(), s.uv.get(), &o, got.c_str(), unit, nullptr), UNFURL_STATUS_OK)
        << unfurl_last_error(s.ctx.get());
  }
  ASSERT_EQ(unfurl_render_units_finish(s.uv.get(), &o, got.c_str(), nullptr), UNFURL_STATUS_OK);
  EXPECT_EQ(test::storeFiles(got), test::storeFiles(want));
}

TEST(CApiRender, AUnitRenderRefusesWhatItCannotDoNamingIt) {
  test::TempDir dir;
  const Scene s = makeScene(makeContext(1));
  unfurl_render_options_t o = options(UNFURL_RENDER_COMPOSITE);
  o.scale = 20.0;
  const std::string path = (dir / "r.zarr").string();
  unfurl_unit_plan_t plan;
  plan.struct_size = sizeof plan;
  const auto begin = [&](const unfurl_render_options_t& with, const std::string& where) {
    return outcome(s.ctx.get(), [&] {
      return unfurl_render_units_begin(s.volume.get(), s.uv.get(), &with, where.c_str(), 0, &plan);
    });
  };
  expectFailure(begin(o, (dir / "r.tif").string()), UNFURL_STATUS_INVALID_INPUT, {"r.tif", ".zarr store only"});
  unfurl_render_options_t masked = o;
  const std::string mask = (dir / "mask.tif").string();
  masked.mask_path = mask.c_str();
  expectFailure(begin(masked, path), UNFURL_STATUS_INVALID_INPUT, {"r.zarr", "mask"});
  expectFailure(outcome(s.ctx.get(),
                        [&] { return unfurl_render_unit(s.volume.get(), s.uv.get(), &o, path.c_str(), 0, nullptr); }),
                UNFURL_STATUS_IO, {"r.zarr.partial-units", "start the render first"});
  ASSERT_EQ(begin(o, path).status, UNFURL_STATUS_OK);
  expectFailure(outcome(s.ctx.get(),
                        [&] { return unfurl_render_unit(s.volume.get(), s.uv.get(), &o, path.c_str(), 3, nullptr); }),
                UNFURL_STATUS_INVALID_ARGUMENT, {"unit 3 is not in 0 .. 2"});
  ASSERT_EQ(unfurl_render_unit(s.volume.get(), s.uv.get(), &o, path.c_str(), 0, nullptr), UNFURL_STATUS_OK);
  expectFailure(outcome(s.ctx.get(), [&] { return unfurl_render_units_finish(s.uv.get(), &o, path.c_str(), nullptr); }),
                UNFURL_STATUS_INVALID_INPUT, {"2 of 3 units are not complete", ": 1, 2"});
  EXPECT_FALSE(std::filesystem::exists(path));
}

}  // namespace
}  // namespace unfurl::capi_test
