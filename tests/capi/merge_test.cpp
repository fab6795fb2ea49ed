// C API merging: a plane cut into two overlapping pieces, each flattened in its own frame, merges
// back with a zero seam (a known answer), the seam report's JSON and the canvas uvs; bad inputs;
// cancelled at any progress report, a merge and its render return CANCELLED and leave nothing.

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <vector>

#include "capi_test_support.hpp"

namespace unfurl::capi_test {
namespace {

struct Pair {
  Context ctx = makeContext(2);
  segment::Mesh a, b;
  Mesh meshA, meshB;
  UvMap uvA, uvB;
};

// The plane z = 0 over [0, 100] × [0, 40] cut into [0, 60] and [40, 100]: a 20 × 40 overlap.
Pair flatPair() {
  Pair p;
  const segment::Mesh sheet = test::makeGrid(50, 20, 2.0);
  p.a = test::submesh(sheet, [](Vec3d c) { return c.x < 60.0; });
  p.b = test::submesh(sheet, [](Vec3d c) { return c.x > 40.0; });
  p.meshA = apiMesh(p.ctx.get(), p.a);
  p.meshB = apiMesh(p.ctx.get(), p.b);
  p.uvA = flattenWith(p.meshA.get(), UNFURL_FLATTEN_LSCM, p.ctx.get());
  p.uvB = flattenWith(p.meshB.get(), UNFURL_FLATTEN_LSCM, p.ctx.get());
  return p;
}

TEST(CApiMerge, TwoPiecesOfAPlaneMergeWithAZeroSeamAndAReport) {
  const Pair p = flatPair();
  const unfurl_uvmap_t* segments[] = {p.uvA.get(), p.uvB.get()};
  const char* names[] = {"left", nullptr};
  unfurl_merge_t* raw = nullptr;
  ASSERT_EQ(unfurl_merge_segments(p.ctx.get(), 2, segments, names, nullptr, &raw), UNFURL_STATUS_OK)
      << unfurl_last_error(p.ctx.get());
  const Merge merge(raw);
  unfurl_merge_info_t info;
  info.struct_size = sizeof info;
  ASSERT_EQ(unfurl_merge_get_info(merge.get(), &info), UNFURL_STATUS_OK);
  EXPECT_EQ(info.segments, 2u);
  EXPECT_EQ(info.pairs, 1u);
  EXPECT_EQ(info.overlapping_pairs, 1u);
  EXPECT_EQ(info.unplaced, 0u);
  EXPECT_LT(info.seam_rms, 1e-6);
  // The canvas is the whole plane: 100 × 40 voxels.
  EXPECT_NEAR(info.canvas_max[0] - info.canvas_min[0], 100.0, 1e-6);
  EXPECT_NEAR(info.canvas_max[1] - info.canvas_min[1], 40.0, 1e-6);

  const char* text = nullptr;
  ASSERT_EQ(unfurl_merge_get_report_json(merge.get(), &text), UNFURL_STATUS_OK);
  const nlohmann::json report = nlohmann::json::parse(text);
  ASSERT_EQ(report["pairs"].size(), 1u);
  const auto& pair = report["pairs"][0];
  EXPECT_EQ(pair["a"], 0);
  EXPECT_EQ(pair["b"], 1);
  EXPECT_EQ(report["placements"][0]["name"], "left");
  EXPECT_EQ(report["placements"][1]["name"], "segment_1");
  EXPECT_TRUE(pair["overlaps"].get<bool>());
  EXPECT_NEAR(pair["overlap_area"].get<double>(), 20.0 * 40.0, 1e-6);
  EXPECT_LT(pair["seam"]["rms"].get<double>(), 1e-6);
  EXPECT_GT(pair["seam_line"]["count"].get<int>(), 0);
  EXPECT_TRUE(pair["ncc_before"].is_null());
  EXPECT_EQ(report["segments"][0], "left");  // the schema of `unfurl merge`'s seams.json
  EXPECT_TRUE(report["placements"][1]["placed"].get<bool>());
  EXPECT_TRUE(report["alignment"]["converged"].get<bool>());

  // Canvas uv: the same surface points land on the same canvas point in both segments.
  const double *ca = nullptr, *cb = nullptr;
  size_t na = 0, nb = 0;
  ASSERT_EQ(unfurl_merge_get_canvas_uvs(merge.get(), 0, &ca, &na), UNFURL_STATUS_OK);
  ASSERT_EQ(unfurl_merge_get_canvas_uvs(merge.get(), 1, &cb, &nb), UNFURL_STATUS_OK);
  EXPECT_EQ(na, p.a.vertexCount());
  EXPECT_EQ(nb, p.b.vertexCount());
  int shared = 0;
  for (std::size_t i = 0; i < na; ++i) {
    for (std::size_t j = 0; j < nb; ++j) {
      if (!(p.a.positions[i] == p.b.positions[j])) continue;
      ++shared;
      ASSERT_NEAR(ca[2 * i], cb[2 * j], 1e-6);
      ASSERT_NEAR(ca[2 * i + 1], cb[2 * j + 1], 1e-6);
    }
  }
  EXPECT_EQ(shared, 11 * 21);  // the vertices of the overlap strip x ∈ [40, 60]
  expectFailure(outcome(p.ctx.get(), [&] { return unfurl_merge_get_canvas_uvs(merge.get(), 2, &ca, &na); }),
                UNFURL_STATUS_INVALID_ARGUMENT, {"index 2"});
}

TEST(CApiMerge, RendersTheMergedCanvasAndMeasuresTheRendersAgreement) {
  const Pair p = flatPair();
  const unfurl_uvmap_t* segments[] = {p.uvA.get(), p.uvB.get()};
  unfurl_merge_t* raw = nullptr;
  ASSERT_EQ(unfurl_merge_segments(p.ctx.get(), 2, segments, nullptr, nullptr, &raw), UNFURL_STATUS_OK);
  const Merge merge(raw);
  const Volume volume = apiVolume(p.ctx.get(), 110, 50, 6,
                                  [](int x, int y, int) { return float(std::sin(x / 3.0) * std::cos(y / 4.0)); });
  unfurl_render_options_t options;
  ASSERT_EQ(unfurl_render_options_init(&options, sizeof options), UNFURL_STATUS_OK);
  options.method = UNFURL_RENDER_INTERSECTION;
  options.sample_type = UNFURL_SAMPLE_FLOAT32;
  unfurl_composite_options_t composite;
  ASSERT_EQ(unfurl_composite_options_init(&composite, sizeof composite), UNFURL_STATUS_OK);
  EXPECT_EQ(composite.mode, UNFURL_COMPOSITE_FEATHER);
  test::TempDir dir;
  const std::string sources = (dir / "from.tif").string();
  composite.sources_path = sources.c_str();
  unfurl_render_info_t info;
  info.struct_size = sizeof info;
  const std::string path = (dir / "merged.tif").string();
  ASSERT_EQ(unfurl_merge_render(merge.get(), volume.get(), &options, &composite, path.c_str(), &info), UNFURL_STATUS_OK)
      << unfurl_last_error(p.ctx.get());
  EXPECT_NEAR(info.width, 100, 1);  // the canvas: LSCM's layout of the 100 x 40 plane
  EXPECT_NEAR(info.height, 40, 1);
  EXPECT_GE(info.covered_pixels, 3900u);
  EXPECT_TRUE(std::filesystem::exists(path));
  EXPECT_TRUE(std::filesystem::exists(sources));
  const char* text = nullptr;
  ASSERT_EQ(unfurl_merge_get_report_json(merge.get(), &text), UNFURL_STATUS_OK);
  const nlohmann::json report = nlohmann::json::parse(text);
  EXPECT_GT(report["pairs"][0]["ncc_after"].get<double>(), 0.999);  // the same surface, the same texture
  options.method = UNFURL_RENDER_LAYERS;
  expectFailure(outcome(p.ctx.get(),
                        [&] {
                          return unfurl_merge_render(merge.get(), volume.get(), &options, nullptr,
                                                     (dir / "x.tif").string().c_str(), nullptr);
                        }),
                UNFURL_STATUS_INVALID_INPUT, {"composite or intersection"});
  EXPECT_FALSE(std::filesystem::exists(dir / "x.tif"));
}

// Counts the reports and cancels at the `stopAt`-th (0: never).
struct CancelAt {
  int stopAt = 0, seen = 0;
  static int callback(void* user, double, const char*) {
    auto* self = static_cast<CancelAt*>(user);
    return ++self->seen == self->stopAt ? 0 : 1;
  }
};

// Merges the pair and renders the canvas into dir/merged.tif (+ sources); the first failing status.
unfurl_status_t mergeAndRender(const Pair& p, const Volume& volume, const test::TempDir& dir) {
  const unfurl_uvmap_t* segments[] = {p.uvA.get(), p.uvB.get()};
  unfurl_merge_t* raw = nullptr;
  const unfurl_status_t merged = unfurl_merge_segments(p.ctx.get(), 2, segments, nullptr, nullptr, &raw);
  if (merged != UNFURL_STATUS_OK) return merged;
  const Merge merge(raw);
  unfurl_render_options_t options;
  unfurl_render_options_init(&options, sizeof options);
  options.tile_size = 16;  // several tiles: reports during the render
  unfurl_composite_options_t composite;
  unfurl_composite_options_init(&composite, sizeof composite);
  const std::string sources = (dir / "from.tif").string(), path = (dir / "merged.tif").string();
  composite.sources_path = sources.c_str();
  return unfurl_merge_render(merge.get(), volume.get(), &options, &composite, path.c_str(), nullptr);
}

TEST(CApiMerge, CancelAtAnyReportReturnsCancelledAndLeavesNoFile) {
  const Pair p = flatPair();
  const Volume volume = apiVolume(p.ctx.get(), 110, 50, 6, [](int x, int y, int) { return float(x + y); });
  CancelAt cancel;
  ASSERT_EQ(unfurl_context_set_progress_callback(p.ctx.get(), CancelAt::callback, &cancel), UNFURL_STATUS_OK);
  {
    test::TempDir dir;
    ASSERT_EQ(mergeAndRender(p, volume, dir), UNFURL_STATUS_OK) << unfurl_last_error(p.ctx.get());
  }
  const int total = cancel.seen;
  ASSERT_GE(total, 4);
  std::mt19937 random(3);
  for (int trial = 0; trial < 6; ++trial) {
    test::TempDir dir;
    cancel = {trial == 0 ? total : std::uniform_int_distribution<int>(1, total)(random), 0};
    SCOPED_TRACE("cancelled at report " + std::to_string(cancel.stopAt) + " of " + std::to_string(total));
    expectFailure(outcome(p.ctx.get(), [&] { return mergeAndRender(p, volume, dir); }), UNFURL_STATUS_CANCELLED,
                  {"cancelled"});
    EXPECT_EQ(cancel.seen, cancel.stopAt) << "went on reporting after the cancel";
    EXPECT_TRUE(std::filesystem::is_empty(dir.path()));  // no image, no sources map, no temporary
  }
}

TEST(CApiMerge, BadInputsAreRefusedWithTheCoresOrTheApisMessage) {
  const Pair p = flatPair();
  const unfurl_uvmap_t* one[] = {p.uvA.get()};
  unfurl_merge_t* merge = nullptr;
  expectFailure(
      outcome(p.ctx.get(), [&] { return unfurl_merge_segments(p.ctx.get(), 1, one, nullptr, nullptr, &merge); }),
      UNFURL_STATUS_INVALID_INPUT, {"merge: needs at least two segments, got 1"});
  const unfurl_uvmap_t* two[] = {p.uvA.get(), p.uvB.get()};
  unfurl_merge_options_t o;
  unfurl_merge_options_init(&o, sizeof o);
  o.fixed_segment = 5;
  expectFailure(outcome(p.ctx.get(), [&] { return unfurl_merge_segments(p.ctx.get(), 2, two, nullptr, &o, &merge); }),
                UNFURL_STATUS_INVALID_ARGUMENT, {"fixed_segment 5"});
  const unfurl_uvmap_t* withNull[] = {p.uvA.get(), nullptr};
  expectFailure(
      outcome(p.ctx.get(), [&] { return unfurl_merge_segments(p.ctx.get(), 2, withNull, nullptr, nullptr, &merge); }),
      UNFURL_STATUS_INVALID_ARGUMENT, {"segments[1] is NULL"});
  unfurl_merge_options_init(&o, sizeof o);
  o.model = 7;
  expectFailure(outcome(p.ctx.get(), [&] { return unfurl_merge_segments(p.ctx.get(), 2, two, nullptr, &o, &merge); }),
                UNFURL_STATUS_INVALID_ARGUMENT, {"model is 7"});
  EXPECT_EQ(merge, nullptr);
}

}  // namespace
}  // namespace unfurl::capi_test
