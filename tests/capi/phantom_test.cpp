// C API phantom: the segments with their ground-truth sheet coordinates (flattening one recovers
// them up to a rigid motion), the CT volume (papyrus on the sheet, air inside the roll) and the
// ground-truth ink image; geometry-only phantoms have no volume.

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "capi_test_support.hpp"

namespace unfurl::capi_test {
namespace {

unfurl_phantom_options_t smallPhantom(int withVolume) {
  unfurl_phantom_options_t o;
  unfurl_phantom_options_init(&o, sizeof o);
  o.turns = 1.5;
  o.inner_radius = 30.0;
  o.outer_radius = 60.0;
  o.height = 50.0;
  o.segment_width = 150.0;
  o.overlap = 30.0;
  o.edge_length = 3.0;
  o.dot_size = 2.0;
  o.text = "AB";
  o.with_volume = withVolume;
  return o;
}

/// A test with a small phantom (smallPhantom) made in a context of 2 threads.
class CApiPhantom : public testing::Test {
protected:
  /// Makes the phantom, with a volume or without, and reads its info, which must say which.
  void make(int withVolume) {
    const unfurl_phantom_options_t o = smallPhantom(withVolume);
    unfurl_phantom_t* p = nullptr;
    ASSERT_EQ(unfurl_phantom_create(ctx.get(), &o, &p), UNFURL_STATUS_OK) << unfurl_last_error(ctx.get());
    phantom.reset(p);
    info.struct_size = sizeof info;
    ASSERT_EQ(unfurl_phantom_get_info(phantom.get(), &info), UNFURL_STATUS_OK);
    EXPECT_EQ(info.has_volume, withVolume);
  }

  const Context ctx = makeContext(2);
  Phantom phantom;
  unfurl_phantom_info_t info;
};

TEST_F(CApiPhantom, SegmentsCarryTheirSheetCoordinatesAndFlattenOntoThem) {
  ASSERT_NO_FATAL_FAILURE(make(0));
  EXPECT_EQ(info.sheet_height, 50.0);
  EXPECT_NEAR(info.wrap_spacing, 30.0 / 1.5, 1e-9);  // (outer − inner) / turns
  // Segments of 150 voxels overlapping by 30 along the sheet.
  EXPECT_EQ(info.segments, std::uint64_t(std::ceil((info.sheet_length - 30.0) / 120.0)));
  unfurl_mesh_t* raw = nullptr;
  const char* name = nullptr;
  ASSERT_EQ(unfurl_phantom_get_segment(phantom.get(), 0, &raw, &name), UNFURL_STATUS_OK);
  const Mesh mesh(raw);
  EXPECT_STREQ(name, "segment_00");
  const double* sh = nullptr;
  size_t count = 0, vertices = 0;
  ASSERT_EQ(unfurl_phantom_get_sheet_coords(phantom.get(), 0, &sh, &count), UNFURL_STATUS_OK);
  unfurl_mesh_get_counts(mesh.get(), &vertices, nullptr);
  EXPECT_EQ(count, vertices);
  // The sheet is developable: the flattening's distances are the sheet coordinates' distances.
  const UvMap uv = flattenWith(mesh.get(), UNFURL_FLATTEN_ABFPP, ctx.get());
  const double* u = nullptr;
  ASSERT_EQ(unfurl_uvmap_get_uvs(uv.get(), &u, &count), UNFURL_STATUS_OK);
  for (std::size_t j : {std::size_t(1), count / 2, count - 1}) {
    const double du = std::hypot(u[2 * j] - u[0], u[2 * j + 1] - u[1]);
    const double ds = std::hypot(sh[2 * j] - sh[0], sh[2 * j + 1] - sh[1]);
    EXPECT_NEAR(du, ds, 1e-3 * ds) << j;
  }
  unfurl_volume_t* volume = nullptr;
  expectFailure(outcome(ctx.get(), [&] { return unfurl_phantom_get_volume(phantom.get(), &volume); }),
                UNFURL_STATUS_INVALID_ARGUMENT, {"with_volume = 0"});
  expectFailure(outcome(ctx.get(), [&] { return unfurl_phantom_get_segment(phantom.get(), 99, &raw, &name); }),
                UNFURL_STATUS_INVALID_ARGUMENT, {"index 99"});
}

TEST_F(CApiPhantom, TheVolumeHasPapyrusOnTheSheetAirInsideAndAGroundTruthInkImage) {
  ASSERT_NO_FATAL_FAILURE(make(1));
  EXPECT_EQ(info.ink_width, int(std::ceil(info.sheet_length)));
  EXPECT_EQ(info.ink_height, 50);
  EXPECT_DOUBLE_EQ(info.ink_offset, 6.0 / 2 + 1.5 / 2);
  const uint8_t* ink = nullptr;
  int32_t w = 0, h = 0;
  ASSERT_EQ(unfurl_phantom_get_ink_image(phantom.get(), &ink, &w, &h), UNFURL_STATUS_OK);
  std::size_t inked = 0;
  for (int i = 0; i < w * h; ++i) inked += ink[i] == 255 ? 1 : 0;
  EXPECT_GT(inked, 0u);  // "AB" is drawn
  unfurl_volume_t* raw = nullptr;
  ASSERT_EQ(unfurl_phantom_get_volume(phantom.get(), &raw), UNFURL_STATUS_OK);
  const Volume volume(raw);
  unfurl_mesh_t* m = nullptr;
  ASSERT_EQ(unfurl_phantom_get_segment(phantom.get(), 0, &m, nullptr), UNFURL_STATUS_OK);
  const Mesh mesh(m);
  const double* p = nullptr;
  unfurl_mesh_get_positions(mesh.get(), &p);
  // A vertex of the mid-surface (papyrus, 24000 ± texture and noise) and the roll's axis (air).
  const double extent = 60.0 + 1.5 + 20.0;
  const std::vector<double> points = {p[30], p[31], p[32], extent, extent, 30.0};
  std::vector<float> values(2);
  ASSERT_EQ(unfurl_volume_sample(volume.get(), nullptr, 2, points.data(), values.data()), UNFURL_STATUS_OK);
  EXPECT_GT(values[0], 24000.0 * (1.0 - 0.15) - 5 * 1200.0);
  EXPECT_EQ(values[1], 0.0f);
}

}  // namespace
}  // namespace unfurl::capi_test
