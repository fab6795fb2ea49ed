#include "unfurl/flatten/error_images.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <filesystem>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "test_support.hpp"
#include "unfurl/core/error.hpp"

namespace unfurl::flatten {
namespace {

using Rgb = std::array<int, 3>;
constexpr Rgb kGrey{128, 128, 128};
constexpr Rgb kBottom{68, 1, 84};     // viridis(0)
constexpr Rgb kTop{253, 231, 37};     // viridis(1)
constexpr Rgb kMagenta{255, 0, 255};  // +inf marker

Rgb pixel(const Image8& image, int x, int y) { return {image.at(x, y, 0), image.at(x, y, 1), image.at(x, y, 2)}; }

/// A kite-like pair of triangles in z = 0 (uv = xy, so the normalization scale is 1):
/// v0 (0,0), v1 (8,0), v2 (8,8), v3 (4,8); face 0 = (0,1,2) below the diagonal u = v, face 1 = (0,2,3).
segment::Mesh twoFaces() {
  segment::Mesh mesh;
  mesh.positions = {{0, 0, 0}, {8, 0, 0}, {8, 8, 0}, {4, 8, 0}};
  mesh.faces = {{0, 1, 2}, {0, 2, 3}};
  return mesh;
}

std::vector<Vec2d> uvOf(const segment::Mesh& mesh) {
  std::vector<Vec2d> uv;
  for (const Vec3d& p : mesh.positions) uv.push_back({p.x, p.y});
  return uv;
}

ErrorImageOptions noLegend() {
  ErrorImageOptions options;
  options.pixelsPerUnit = 1.0;
  options.legend = false;
  return options;
}

TEST(PaintFaceValues, PaintsTwoColoursExactlyWhereTheTrianglesAreWithNoGapOnTheDiagonal) {
  const segment::Mesh mesh = twoFaces();
  const Image8 image = paintFaceValues(mesh, uvOf(mesh), {0.0, 1.0}, 0.0, 1.0, noLegend());
  ASSERT_EQ(image.width(), 8);
  ASSERT_EQ(image.height(), 8);
  ASSERT_EQ(image.channels(), 3);
  int onDiagonal = 0;
  for (int y = 0; y < 8; ++y) {
    for (int x = 0; x < 8; ++x) {
      // Pixel centre in uv: row 0 is the largest v.
      const double u = x + 0.5, v = 8.0 - (y + 0.5);
      const Rgb rgb = pixel(image, x, y);
      if (u > v) {
        EXPECT_EQ(rgb, kBottom) << x << "," << y;  // face 0, value 0
      } else if (u == v) {
        ++onDiagonal;  // shared edge: painted by exactly one of the two
        EXPECT_TRUE(rgb == kBottom || rgb == kTop) << x << "," << y;
      } else if (v > 2.0 * u) {
        EXPECT_EQ(rgb, kGrey) << x << "," << y;  // outside, left of edge v3 → v0
      } else {
        EXPECT_EQ(rgb, kTop) << x << "," << y;  // face 1, value 1
      }
    }
  }
  EXPECT_EQ(onDiagonal, 8);
}

TEST(PaintFaceValues, SharedEdgesOfAFineGridLeaveNoGaps) {
  // A grid with irrational-looking spacing: every pixel of the covered square must be painted.
  const segment::Mesh mesh = test::makeGrid(7, 5, 1.37);
  ErrorImageOptions options = noLegend();
  options.pixelsPerUnit = 3.3;
  std::vector<double> values(mesh.faceCount());
  for (std::size_t f = 0; f < values.size(); ++f) values[f] = double(f % 2);
  const Image8 image = paintFaceValues(mesh, uvOf(mesh), values, 0.0, 1.0, options);
  int grey = 0;
  for (int y = 0; y < image.height(); ++y) {
    for (int x = 0; x < image.width(); ++x) {
      // Only pixels whose centre lies beyond the map's far edges may stay grey.
      const double px = x + 0.5, py = y + 0.5;
      if (px < 7 * 1.37 * 3.3 && py < 5 * 1.37 * 3.3 && pixel(image, x, y) == kGrey) ++grey;
    }
  }
  EXPECT_EQ(grey, 0);
}

TEST(PaintFaceValues, ValuesOutsideTheRangeClamp) {
  const segment::Mesh mesh = twoFaces();
  const Image8 image = paintFaceValues(mesh, uvOf(mesh), {-3.0, 5.0}, 0.0, 1.0, noLegend());
  EXPECT_EQ(pixel(image, 6, 6), kBottom);  // face 0 (u = 6.5, v = 1.5)
  EXPECT_EQ(pixel(image, 5, 1), kTop);     // face 1 (u = 5.5, v = 6.5)
}

TEST(PaintFaceValues, MidRangeValueInterpolatesTheColourMap) {
  const segment::Mesh mesh = twoFaces();
  const Image8 image = paintFaceValues(mesh, uvOf(mesh), {0.5, 0.5}, 0.0, 1.0, noLegend());
  EXPECT_EQ(pixel(image, 6, 6), (Rgb{38, 130, 142}));  // viridis(0.5), a control point
}

TEST(PaintFaceValues, LogScaleColoursTheGeometricMidpointMidRange) {
  const segment::Mesh mesh = twoFaces();
  ErrorImageOptions options = noLegend();
  options.scale = ErrorImageOptions::Scale::Log;
  // 100 is half-way between 1 and 10⁴ on a log scale (a linear scale would give viridis(0.0099)).
  const Image8 image = paintFaceValues(mesh, uvOf(mesh), {100.0, 100.0}, 1.0, 1e4, options);
  EXPECT_EQ(pixel(image, 6, 6), (Rgb{38, 130, 142}));  // viridis(0.5)
  EXPECT_THROW(paintFaceValues(mesh, uvOf(mesh), {1.0, 1.0}, 0.0, 1.0, options), InvalidInputError);
}

TEST(WriteErrorImages, StretchIsOnALogScaleOverARobustRangeAndTheLegendSaysSo) {
  test::TempDir dir;
  const segment::Mesh mesh = twoFaces();
  std::vector<Vec2d> uv = uvOf(mesh);
  uv[3] = {2, 8};
  const DistortionMetrics metrics = computeMetrics(mesh, uv);
  const std::vector<ErrorImageInfo> infos = writeErrorImages(dir / "images", mesh, uv, metrics);
  ASSERT_EQ(infos.size(), 3u);
  EXPECT_EQ(infos[0].scale, ErrorImageOptions::Scale::Log);
  EXPECT_EQ(infos[1].scale, ErrorImageOptions::Scale::Linear);
  const nlohmann::json json = nlohmann::json::parse(test::readFile(dir / "images" / "error_images.json"));
  EXPECT_EQ(json["images"][0]["scale"], "log");
  EXPECT_EQ(json["images"][1]["scale"], "linear");
  EXPECT_NE(json["images"][0]["range_rule"].get<std::string>().find("p1-p99"), std::string::npos);
  // The legend strip holds the note: more dark text pixels than the two labels alone draw.
  ErrorImageOptions plain;
  plain.rangeMin = infos[0].rangeMin;
  plain.rangeMax = infos[0].rangeMax;
  plain.scale = ErrorImageOptions::Scale::Log;
  const Image8 withoutNote = paintFaceValues(mesh, uv, metrics.faceL2, plain.rangeMin, plain.rangeMax, plain);
  plain.legendNote = "P1-P99 LOG";
  const Image8 withNote = paintFaceValues(mesh, uv, metrics.faceL2, plain.rangeMin, plain.rangeMax, plain);
  const auto dark = [](const Image8& image) {
    int n = 0;
    for (int y = 0; y < image.height(); ++y)
      for (int x = 0; x < image.width(); ++x) n += image.at(x, y, 0) < 40 && image.at(x, y, 1) < 40 ? 1 : 0;
    return n;
  };
  EXPECT_GT(dark(withNote), dark(withoutNote));
}

TEST(PaintFaceValues, InfinityPaintsTheMarkerStripes) {
  const segment::Mesh mesh = twoFaces();
  const Image8 image =
      paintFaceValues(mesh, uvOf(mesh), {std::numeric_limits<double>::infinity(), 0.0}, 0.0, 1.0, noLegend());
  int magenta = 0, top = 0;
  for (int y = 0; y < 8; ++y) {
    for (int x = 0; x < 8; ++x) {
      if (x + 0.5 > 8.0 - (y + 0.5)) {  // face 0
        const Rgb rgb = pixel(image, x, y);
        magenta += rgb == kMagenta;
        top += rgb == kTop;
        EXPECT_TRUE(rgb == kMagenta || rgb == kTop);
      }
    }
  }
  EXPECT_GT(magenta, 0);
  EXPECT_GT(top, 0);
}

TEST(PaintFaceValues, LegendAddsAColourBarAndLabelsBelowTheMap) {
  const segment::Mesh mesh = twoFaces();
  ErrorImageOptions options = noLegend();
  options.legend = true;
  const Image8 image = paintFaceValues(mesh, uvOf(mesh), {0.0, 1.0}, 0.0, 1.0, options);
  ASSERT_GT(image.height(), 8);
  ASSERT_GE(image.width(), 8);
  EXPECT_EQ(pixel(image, 6, 6), kBottom);  // the map is unchanged at the top left
  bool bottom = false, top = false;
  int text = 0;
  for (int y = 8; y < image.height(); ++y) {
    for (int x = 0; x < image.width(); ++x) {
      const Rgb rgb = pixel(image, x, y);
      bottom = bottom || rgb == kBottom;
      top = top || rgb == kTop;
      text += rgb == Rgb{0, 0, 0};
    }
  }
  EXPECT_TRUE(bottom);
  EXPECT_TRUE(top);
  EXPECT_GT(text, 10);  // "0" and "1" drawn in black
}

TEST(PaintFaceValues, RangeFromTheDataWhenMinIsNotBelowMax) {
  const segment::Mesh mesh = twoFaces();
  // Range [p1, p99] = [2, 4]: the faces get the end colours.
  const Image8 image = paintFaceValues(mesh, uvOf(mesh), {2.0, 4.0}, 1.0, 1.0, noLegend());
  EXPECT_EQ(pixel(image, 6, 6), kBottom);
  EXPECT_EQ(pixel(image, 5, 1), kTop);
}

TEST(PaintFaceValues, MaxSizeLimitsTheLongerSide) {
  const segment::Mesh mesh = twoFaces();
  ErrorImageOptions options = noLegend();
  options.pixelsPerUnit = 0.0;  // one pixel per voxel...
  options.maxSize = 4;          // ...reduced to 4 pixels for 8 voxels
  const Image8 image = paintFaceValues(mesh, uvOf(mesh), {0.0, 1.0}, 0.0, 1.0, options);
  EXPECT_EQ(image.width(), 4);
  EXPECT_EQ(image.height(), 4);
}

TEST(PaintFaceValues, RejectsBadInput) {
  const segment::Mesh mesh = twoFaces();
  EXPECT_THROW(paintFaceValues(mesh, uvOf(mesh), {0.0}, 0.0, 1.0), InvalidInputError);
  EXPECT_THROW(paintFaceValues(mesh, uvOf(mesh), {0.0, std::nan("")}, 0.0, 1.0), InvalidInputError);
  EXPECT_THROW(paintFaceValues(mesh, {{0, 0}}, {0.0, 1.0}, 0.0, 1.0), InvalidInputError);
  ErrorImageOptions options;
  options.pixelsPerUnit = -1.0;
  EXPECT_THROW(paintFaceValues(mesh, uvOf(mesh), {0.0, 1.0}, 0.0, 1.0, options), InvalidInputError);
}

TEST(WriteErrorImages, WritesThreePngsAndAJsonWithTheRanges) {
  test::TempDir dir;
  const segment::Mesh mesh = twoFaces();
  std::vector<Vec2d> uv = uvOf(mesh);
  uv[3] = {2, 8};  // distort face 1
  const DistortionMetrics metrics = computeMetrics(mesh, uv);
  ErrorImageOptions options;
  options.pixelsPerUnit = 2.0;
  const std::filesystem::path folder = dir / "out" / "images";  // created
  const std::vector<ErrorImageInfo> infos = writeErrorImages(folder, mesh, uv, metrics, options);
  ASSERT_EQ(infos.size(), 3u);

  const std::array<std::string, 3> files{"l2_stretch.png", "area_error.png", "angle_error.png"};
  const std::array<std::string, 3> quantities{"l2_stretch", "area_error", "angle_error_deg"};
  // Two faces: the nearest-rank p1 is the smaller value, p99 the larger (L2 from at least 1).
  const double l2Low = std::max(1.0, std::min(metrics.faceL2[0], metrics.faceL2[1]));
  const std::array<std::pair<double, double>, 3> ranges{
      {{l2Low, std::max({metrics.faceL2[0], metrics.faceL2[1], l2Low + std::max(1e-6, l2Low * 1e-6)})},
       {std::min(metrics.faceAreaError[0], metrics.faceAreaError[1]),
        std::max(metrics.faceAreaError[0], metrics.faceAreaError[1])},
       {std::min(metrics.faceAngleErrorDeg[0], metrics.faceAngleErrorDeg[1]),
        std::max(metrics.faceAngleErrorDeg[0], metrics.faceAngleErrorDeg[1])}}};
  ASSERT_GT(ranges[1].second, 0.0);

  const nlohmann::json json = nlohmann::json::parse(test::readFile(folder / "error_images.json"));
  EXPECT_EQ(json["colormap"], "viridis");
  EXPECT_EQ(json["pixelsPerUnit"].get<double>(), 2.0);
  ASSERT_EQ(json["images"].size(), 3u);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(infos[i].path, folder / files[i]);
    EXPECT_EQ(infos[i].quantity, quantities[i]);
    EXPECT_DOUBLE_EQ(infos[i].rangeMin, ranges[i].first);
    EXPECT_DOUBLE_EQ(infos[i].rangeMax, ranges[i].second);
    const Image8 png = readPng8(folder / files[i]);
    EXPECT_EQ(png.width(), infos[i].width);
    EXPECT_EQ(png.height(), infos[i].height);
    EXPECT_GT(png.height(), json["images"][i]["mapSize"][1].get<int>());  // map + legend strip

    const nlohmann::json& entry = json["images"][i];
    EXPECT_EQ(entry["file"], files[i]);
    EXPECT_EQ(entry["quantity"], quantities[i]);
    EXPECT_EQ(entry["range"][0].get<double>(), infos[i].rangeMin);  // exact round trip
    EXPECT_EQ(entry["range"][1].get<double>(), infos[i].rangeMax);
    EXPECT_EQ(entry["size"][0].get<int>(), infos[i].width);
    EXPECT_EQ(entry["size"][1].get<int>(), infos[i].height);
  }
}

TEST(WriteErrorImages, UsesTheGivenRange) {
  test::TempDir dir;
  const segment::Mesh mesh = twoFaces();
  const DistortionMetrics metrics = computeMetrics(mesh, uvOf(mesh));
  ErrorImageOptions options;
  options.rangeMin = 0.25;
  options.rangeMax = 2.5;
  for (const ErrorImageInfo& info : writeErrorImages(dir.path(), mesh, uvOf(mesh), metrics, options)) {
    EXPECT_EQ(info.rangeMin, 0.25);
    EXPECT_EQ(info.rangeMax, 2.5);
  }
}

TEST(WriteErrorImages, IdealMapGetsAWidenedRange) {
  test::TempDir dir;
  const segment::Mesh mesh = twoFaces();
  const DistortionMetrics metrics = computeMetrics(mesh, uvOf(mesh));
  const auto infos = writeErrorImages(dir.path(), mesh, uvOf(mesh), metrics);
  EXPECT_EQ(infos[0].rangeMin, 1.0);
  EXPECT_EQ(infos[0].rangeMax, 1.0 + 1e-6);
  EXPECT_EQ(infos[1].rangeMin, 0.0);
  EXPECT_EQ(infos[1].rangeMax, 1e-6);
}

TEST(WriteErrorImages, RejectsMetricsWithoutPerFaceValues) {
  test::TempDir dir;
  const segment::Mesh mesh = twoFaces();
  const DistortionMetrics metrics = computeMetrics(mesh, uvOf(mesh), MetricsOptions{.perFace = false});
  try {
    writeErrorImages(dir.path(), mesh, uvOf(mesh), metrics);
    ADD_FAILURE() << "expected InvalidInputError";
  } catch (const InvalidInputError& e) {
    EXPECT_NE(std::string(e.what()).find("perFace"), std::string::npos) << e.what();
  }
}

TEST(WriteErrorImages, UnwritableFolderIsAnIoError) {
  test::TempDir dir;
  test::writeFile(dir / "file", "not a folder");
  const segment::Mesh mesh = twoFaces();
  const DistortionMetrics metrics = computeMetrics(mesh, uvOf(mesh));
  try {
    writeErrorImages(dir / "file" / "sub", mesh, uvOf(mesh), metrics);
    ADD_FAILURE() << "expected IoError";
  } catch (const IoError& e) {
    EXPECT_EQ(e.status(), Status::Io);
    EXPECT_NE(std::string(e.what()).find("sub"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace unfurl::flatten
