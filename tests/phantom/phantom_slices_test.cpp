#include "phantom_slices.hpp"

#include <gtest/gtest.h>
#include <tbb/task_arena.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <vector>

#include "phantom_fixtures.hpp"
#include "test_support.hpp"
#include "unfurl/core/error.hpp"

using namespace unfurl;
using namespace unfurl::volume;
using namespace unfurl::phantom::detail;
using namespace unfurl::phantom;

namespace {

// A small phantom (2 turns, 64 voxels high, 2-voxel dots): ~230 × 230 × 75 voxels.
PhantomVolumeParams smallParams() { return test::smallPhantomParams(2.0, 30.0, 110.0, 120.0, 2.0, 2.0, 4.0); }

std::vector<float> readSlice(PhantomSlices& source, int z) {
  std::vector<float> slice(std::size_t(source.dims()[0]) * std::size_t(source.dims()[1]));
  source.readSlice(z, slice.data());
  return slice;
}

// Every voxel of slice z with its location on the sheet.
template <typename F>
void forEachVoxel(PhantomSlices& source, int z, F&& f) {
  const std::vector<float> slice = readSlice(source, z);
  const auto& m = source.indexMin();
  const int width = source.dims()[0];
  for (int j = 0; j < source.dims()[1]; ++j) {
    for (int i = 0; i < width; ++i) {
      const Vec3d p{double(m[0] + i), double(m[1] + j), double(m[2] + z)};
      f(p, source.sheet().locate(p), slice[std::size_t(j) * std::size_t(width) + std::size_t(i)]);
    }
  }
}

int sliceAtHeight(const PhantomSlices& source, double h) {
  return int(std::lround(source.params().sheet.center.z + h)) - source.indexMin()[2];
}

}  // namespace

TEST(PhantomSlices, ExtentCoversTheSheet) {
  PhantomSlices source(smallParams());
  const auto m = source.indexMin();
  const auto d = source.dims();
  EXPECT_GT(d[0], 0);
  EXPECT_GT(d[2], 0);
  for (int a = 0; a < 3; ++a) EXPECT_GE(m[a], 0);
  // The sheet's points, offset by the material's reach plus the margin, lie inside the extent.
  const auto& p = source.params();
  const auto& sheet = source.sheet();
  const double reach = p.thickness / 2 + p.inkThickness + 0.5;
  for (double s = 0.0; s <= sheet.length(); s += 3.0) {
    for (double h : {0.0, p.sheet.height}) {
      for (double side : {-1.0, 1.0}) {
        const Vec3d q = sheet.point(s, h) + sheet.normal(s) * (side * (reach + p.margin));
        EXPECT_GE(q.x, m[0] - 1.0);
        EXPECT_LE(q.x, m[0] + d[0]);
        EXPECT_GE(q.y, m[1] - 1.0);
        EXPECT_LE(q.y, m[1] + d[1]);
      }
    }
  }
  EXPECT_LE(m[2], p.sheet.center.z - 0.5 - p.margin + 1);
  EXPECT_GE(m[2] + d[2] - 1, p.sheet.center.z + p.sheet.height + 0.5 + p.margin - 1);
  // and the extent is tight: one margin (plus rounding) around the material.
  EXPECT_LE(d[0], 2 * (p.sheet.outerRadius + p.sheet.waviness + reach + p.margin) + 4);
}

TEST(PhantomSlices, GroundTruthImageIsTheLayoutsInk) {
  PhantomSlices source(smallParams());
  const Image8& image = source.inkImage();
  const double height = source.params().sheet.height;
  EXPECT_EQ(image.width(), int(std::ceil(source.sheet().length())));
  EXPECT_EQ(image.height(), 64);
  std::size_t ink = 0;
  ASSERT_NO_FATAL_FAILURE(test::expectInkImage(
      image, height, [&](double s, double h) { return source.inkAt(s, h); },
      [&](int x, int y) {
        // At pixel centres the volume's in-plane ink fill is the pixel itself, placed with row 0 at
        // the lowest slices (inkSheetPoint: unfurl's default orientation reads it upright).
        const Vec2d v = inkSheetPoint(x, y);
        ASSERT_DOUBLE_EQ(source.inkCoverage(v.x, v.y), image.at(x, y) / 255.0);
      },
      ink));
  EXPECT_GT(ink, 2000u);
  EXPECT_FALSE(source.text().lines().empty());
}

// The test: the ink is where the ground truth says. Voxels whose centre lies in the core
// of the ink layer (offset within ¼ voxel of thickness/2 + inkThickness/2, where the layer's
// ramps are 1) read ink wherever the ground truth's in-plane fill is 1, and air where it is 0.
TEST(PhantomSlices, InkIsWhereTheGroundTruthSays) {
  PhantomSlices source(smallParams());
  const auto& p = source.params();
  const double inkMid = p.thickness / 2 + p.inkThickness / 2;
  const double dense = p.papyrusLevel + p.inkContrast / 2;
  int inked = 0, blank = 0;
  double inkSum = 0.0;
  for (const auto& line : source.text().lines()) {
    if (line.column != 0) continue;
    for (double h = line.h0 + 1.0; h < line.h1 - 1.0; h += 4.0) {
      forEachVoxel(source, sliceAtHeight(source, h), [&](const Vec3d&, const phantom::SheetLocation& at, float v) {
        if (std::abs(at.offset - inkMid) > 0.25 || at.beyond > 0) return;
        const double fill = source.inkCoverage(at.s, at.h);
        if (fill == 1.0) {
          EXPECT_GT(v, dense) << "s " << at.s << " h " << at.h;
          ++inked;
          inkSum += v;
        } else if (fill == 0.0) {
          EXPECT_EQ(v, 0.0f) << "s " << at.s << " h " << at.h;
          ++blank;
        }
      });
    }
  }
  EXPECT_GT(inked, 200);
  EXPECT_GT(blank, 1000);
  EXPECT_NEAR(inkSum / inked, p.papyrusLevel + p.inkContrast, 3 * p.noiseSigma / std::sqrt(inked) + 1.0);
}

// The same at the sheet points of ground-truth pixels: at point(s, h) + (thickness/2 +
// inkThickness/2) · normal(s) of every pixel centre (s, h) the phantom holds ink (papyrus + ink
// contrast, noise aside) under ink pixels and air under blank ones; the nearest voxel agrees where
// the pixel's 3 × 3 neighbourhood does (the glyphs' 1-voxel edge ramp aside) and the voxel centre
// lies in the core of the ink layer.
TEST(PhantomSlices, GroundTruthPixelsPredictTheVolumeOnTheRecto) {
  PhantomSlices source(smallParams());
  const auto& p = source.params();
  const auto& sheet = source.sheet();
  const Image8& image = source.inkImage();
  const double inkMid = p.thickness / 2 + p.inkThickness / 2;
  int inked = 0, blank = 0, voxels = 0;
  for (int y = 1; y + 1 < image.height(); ++y) {
    for (int x = 1; x + 1 < image.width(); ++x) {
      const Vec2d c = inkSheetPoint(x, y);
      const Vec3d q = sheet.point(c.x, c.y) + sheet.normal(c.x) * inkMid;
      const double mean = source.meanValue(q);
      if (image.at(x, y)) {
        ASSERT_NEAR(mean, p.papyrusLevel + p.inkContrast, 1e-6) << "pixel " << x << ", " << y;
        ++inked;
      } else {
        ASSERT_NEAR(mean, 0.0, 1e-6) << "pixel " << x << ", " << y;
        ++blank;
      }
      int sum = 0;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) sum += image.at(x + dx, y + dy) != 0;
      const int i = int(std::lround(q.x)), j = int(std::lround(q.y)), k = int(std::lround(q.z));
      if ((sum != 0 && sum != 9) || std::abs(sheet.locate({double(i), double(j), double(k)}).offset - inkMid) > 0.25) {
        continue;
      }
      const float v = source.voxelValue(i, j, k);
      if (sum == 9) {
        EXPECT_GT(v, p.papyrusLevel + p.inkContrast / 2);
      } else {
        EXPECT_EQ(v, 0.0f);
      }
      ++voxels;
    }
  }
  EXPECT_GT(inked, 3000);
  EXPECT_GT(blank, 30000);
  EXPECT_GT(voxels, 5000);
}

// The image convention's claim: seen from outside the roll (looking at the recto against its
// normal, z up), growing s runs to the viewer's right, so the recto reads like the image: the
// first character of a line lies left of its last one, and line 0 above line 1.
TEST(PhantomSlices, RectoReadsLeftToRightSeenFromOutsideTheRoll) {
  PhantomSlices source(smallParams());
  const auto& sheet = source.sheet();
  int checked = 0;
  for (const auto& line : source.text().lines()) {
    if (line.text.size() < 2) continue;
    const double s = 0.5 * (line.s0 + line.s1);
    const Vec3d n = sheet.normal(s);
    const Vec3d forward = -n, up{0.0, 0.0, 1.0};
    const Vec3d right = cross(forward, up);
    const Vec3d first = sheet.point(line.s0, line.h0), last = sheet.point(line.s1, line.h0);
    EXPECT_GT(dot(last - first, right), 0.5 * (line.s1 - line.s0)) << line.text;  // curved: chord < arc
    EXPECT_GT(dot(sheet.point(s, line.h1) - sheet.point(s, line.h0), up), 0.0);
    ++checked;
  }
  EXPECT_GT(checked, 5);
}

TEST(PhantomSlices, PapyrusAtTheMidSurfaceWithFibreTexture) {
  PhantomSlices source(smallParams());
  const auto& p = source.params();
  const double lo = p.papyrusLevel * (1 - p.fibreContrast), hi = p.papyrusLevel * (1 + p.fibreContrast);
  double sum = 0, sum2 = 0;
  int n = 0;
  for (double s = 5.0; s < source.sheet().length() - 5.0; s += 4.1) {
    for (double h = 2.0; h < p.sheet.height - 2.0; h += 1.3) {
      const double v = source.meanValue(source.sheet().point(s, h));
      ASSERT_GE(v, lo);
      ASSERT_LE(v, hi);
      sum += v, sum2 += v * v, ++n;
    }
  }
  const double mean = sum / n, sd = std::sqrt(sum2 / n - mean * mean);
  EXPECT_NEAR(mean, p.papyrusLevel, 0.02 * p.papyrusLevel);
  EXPECT_GT(sd, 0.02 * p.papyrusLevel);  // the texture is there
  // Voxels filled by the sheet (|offset| ≤ thickness/2 − ½) read papyrus with noise.
  int voxels = 0;
  forEachVoxel(source, sliceAtHeight(source, 30.0), [&](const Vec3d&, const phantom::SheetLocation& at, float v) {
    if (std::abs(at.offset) > p.thickness / 2 - 0.5 || at.s < 0.5 || at.s > source.sheet().length() - 0.5) return;
    EXPECT_GE(v, lo - 6 * p.noiseSigma);
    EXPECT_LE(v, hi + 6 * p.noiseSigma);
    ++voxels;
  });
  EXPECT_GT(voxels, 2000);
}

TEST(PhantomSlices, FibresRunAlongSOnTheRectoAndAlongHOnTheVerso) {
  PhantomSlices source(smallParams());
  const auto& p = source.params();
  const auto& sheet = source.sheet();
  // Mean squared change of the texture over 1 voxel along s and along h, on each half.
  const auto roughness = [&](double offset, double ds, double dh) {
    double sum = 0;
    int n = 0;
    for (double s = 20.0; s < sheet.length() - 20.0; s += 7.3) {
      for (double h = 5.0; h < p.sheet.height - 5.0; h += 2.9) {
        const double a = source.meanValue(sheet.point(s, h) + sheet.normal(s) * offset);
        const double b = source.meanValue(sheet.point(s + ds, h + dh) + sheet.normal(s + ds) * offset);
        sum += (a - b) * (a - b), ++n;
      }
    }
    return sum / n;
  };
  const double recto = p.thickness / 4, verso = -p.thickness / 4;
  EXPECT_GT(roughness(recto, 0, 1), 10 * roughness(recto, 1, 0));
  EXPECT_GT(roughness(verso, 1, 0), 10 * roughness(verso, 0, 1));
}

TEST(PhantomSlices, SurfacesHaveALinearOneVoxelRamp) {
  PhantomVolumeParams params = smallParams();
  params.fibreContrast = 0.0;  // a flat papyrus level, so that the ramps show alone
  PhantomSlices source(params);
  const auto& p = source.params();
  const auto& sheet = source.sheet();
  for (double s = 40.0; s < sheet.length() - 40.0; s += 53.0) {
    const double h = 3.0;  // below the text
    const auto at = [&](double d) { return source.meanValue(sheet.point(s, h) + sheet.normal(s) * d); };
    const double half = p.thickness / 2;
    const double inside = at(-half + 0.75);
    EXPECT_DOUBLE_EQ(inside, p.papyrusLevel);
    EXPECT_NEAR(at(-half - 0.5), 0.0, 1e-6);
    EXPECT_NEAR(at(-half), 0.5 * inside, 1e-9 * inside);
    EXPECT_NEAR(at(-half + 0.25), 0.75 * inside, 1e-9 * inside);
    EXPECT_EQ(at(-half - 0.6), 0.0);
    // Recto surface (no ink below the text).
    EXPECT_NEAR(at(half), 0.5 * inside, 1e-9 * inside);
    EXPECT_NEAR(at(half + 0.5), 0.0, 1e-6);
  }
  // The bottom edge of the sheet: half filled at h = 0, empty half a voxel below.
  const double s = 100.0;
  const double full = source.meanValue(sheet.point(s, 0.5));
  EXPECT_NEAR(source.meanValue(sheet.point(s, 0.0)), 0.5 * full, 1e-9 * full);
  EXPECT_EQ(source.meanValue(sheet.point(s, -0.5)), 0.0);
  // The ends of the sheet.
  const Vec3d n0 = sheet.normal(0.0), t0{-n0.y, n0.x, 0.0};
  EXPECT_EQ(source.meanValue(sheet.point(0.0, 30.0) - t0 * 0.5), 0.0);
  EXPECT_GT(source.meanValue(sheet.point(0.0, 30.0) - t0 * 0.25), 0.0);
}

TEST(PhantomSlices, AirIsExactlyZeroMidwayBetweenWrapsAndAwayFromTheSheet) {
  PhantomSlices source(smallParams());
  const auto& p = source.params();
  const auto& sheet = source.sheet();
  const double spacing = sheet.wrapSpacing();
  const double turnLength = sheet.arcLengthAtAngle(2 * kPi);
  // Midway between a wrap and the next one out (not past the outermost wrap).
  int checked = 0;
  for (double s = 5.0; s < sheet.length() - turnLength - 5.0; s += 11.0) {
    for (double h = 0.0; h <= p.sheet.height; h += 16.0) {
      const Vec3d q = sheet.point(s, h) + sheet.normal(s) * (spacing / 2);
      EXPECT_EQ(source.meanValue(q), 0.0);
      EXPECT_EQ(source.voxelValue(int(std::lround(q.x)), int(std::lround(q.y)), int(std::lround(q.z))), 0.0f);
      ++checked;
    }
  }
  EXPECT_GT(checked, 100);
  // Every voxel farther from the sheet than its material reaches is 0, every closer one inside
  // the sheet's extent is not.
  const double reachOut = p.thickness / 2 + p.inkThickness + 0.5, reachIn = p.thickness / 2 + 0.5;
  int air = 0, material = 0;
  forEachVoxel(source, sliceAtHeight(source, 20.0), [&](const Vec3d&, const phantom::SheetLocation& at, float v) {
    if (at.offset >= reachOut || at.offset <= -reachIn || at.beyond >= 0.5) {
      ASSERT_EQ(v, 0.0f);
      ++air;
    } else if (std::abs(at.offset) < p.thickness / 2 && at.beyond == 0) {
      ASSERT_GT(v, 0.0f);
      ++material;
    }
  });
  EXPECT_GT(air, 30000);
  EXPECT_GT(material, 2000);
  // Slices wholly above and below the sheet are air.
  for (int z : {0, source.dims()[2] - 1}) {
    const auto slice = readSlice(source, z);
    EXPECT_TRUE(std::all_of(slice.begin(), slice.end(), [](float v) { return v == 0.0f; })) << "slice " << z;
  }
}

TEST(PhantomSlices, SlicesEqualTheVoxelFunctionWithAndWithoutBumps) {
  for (double bumps : {0.0, 1.5}) {
    PhantomVolumeParams params = smallParams();
    params.sheet.bumpAmplitude = bumps;
    params.sheet.bumpWavelength = 40.0;
    PhantomSlices source(params);
    const auto& m = source.indexMin();
    for (int z : {sliceAtHeight(source, 11.0), sliceAtHeight(source, 37.0)}) {
      int material = 0;
      forEachVoxel(source, z, [&](const Vec3d& q, const phantom::SheetLocation&, float v) {
        ASSERT_EQ(v, source.voxelValue(int(q.x), int(q.y), m[2] + z)) << q.x << " " << q.y << " bumps " << bumps;
        material += v > 0;
      });
      EXPECT_GT(material, 5000);
    }
  }
}

TEST(PhantomSlices, ValuesAreIntegersInTheUint16Range) {
  PhantomVolumeParams params = smallParams();
  params.papyrusLevel = 60000.0;  // with the ink above 65535: clamped
  PhantomSlices source(params);
  std::size_t ramp = 0, clamped = 0, material = 0;
  for (int z = 0; z < source.dims()[2]; z += 3) {
    for (float v : readSlice(source, z)) {
      ASSERT_EQ(v, std::round(v));
      ASSERT_GE(v, 0.0f);
      ASSERT_LE(v, 65535.0f);
      material += v > 0;
      ramp += v > 0 && v < 20000;
      clamped += v == 65535.0f;
    }
  }
  EXPECT_GT(material, 10000u);
  EXPECT_GT(ramp, 1000u);  // partial-volume voxels at the surfaces
  EXPECT_GT(clamped, 100u);
}

TEST(PhantomSlices, IsDeterministicBySeedAndThreadCount) {
  const PhantomVolumeParams params = smallParams();
  PhantomSlices a(params), b(params);
  PhantomVolumeParams other = params;
  other.seed = 2;
  PhantomSlices c(other);
  const int z = sliceAtHeight(a, 20.0);
  const auto sa = readSlice(a, z), sb = readSlice(b, z), sc = readSlice(c, z);
  EXPECT_EQ(std::memcmp(sa.data(), sb.data(), sa.size() * sizeof(float)), 0);
  std::size_t differ = 0;
  for (std::size_t i = 0; i < sa.size(); ++i) differ += sa[i] != sc[i];
  EXPECT_GT(differ, 1000u);  // the noise (and the texture and text) follow the seed
  // Slices do not depend on the thread count nor on the order they are read in.
  std::vector<float> one, two;
  tbb::task_arena(1).execute([&] {
    PhantomSlices s(params);
    one = readSlice(s, z);
  });
  tbb::task_arena(2).execute([&] {
    PhantomSlices s(params);
    readSlice(s, z + 5);
    two = readSlice(s, z);
  });
  ASSERT_EQ(one.size(), two.size());
  EXPECT_EQ(std::memcmp(one.data(), two.data(), one.size() * sizeof(float)), 0);
  EXPECT_EQ(std::memcmp(one.data(), sa.data(), one.size() * sizeof(float)), 0);
}

TEST(PhantomSlices, RejectsBadParametersAndSlicesOutOfRange) {
  PhantomVolumeParams p = smallParams();
  p.thickness = 35.0;  // the wraps are 40 voxels apart, 37 with the waviness
  EXPECT_NE(test::errorOf([&] { PhantomSlices{p}; }).find("gap between wraps"), std::string::npos);
  p = smallParams();
  p.sheet.center.x = 50.0;  // the outer wrap reaches x < 0
  EXPECT_NE(test::errorOf([&] { PhantomSlices{p}; }).find("non-negative index space"), std::string::npos);
  p = smallParams();
  p.noiseSigma = -1.0;
  EXPECT_NE(test::errorOf([&] { PhantomSlices{p}; }).find("noise sigma"), std::string::npos);
  p = smallParams();
  p.fibreContrast = 1.0;
  EXPECT_NE(test::errorOf([&] { PhantomSlices{p}; }).find("fibre contrast"), std::string::npos);
  p = smallParams();
  p.sheet.waviness = -1.0;
  test::expectError([&] { PhantomSlices{p}; }, Status::InvalidInput, {"waviness"});
  p = smallParams();
  p.sheet.innerRadius = 9000.0;
  p.sheet.outerRadius = 9100.0;
  p.sheet.turns = 1.0;
  p.sheet.center = {10000.0, 10000.0, 0.0};
  test::expectError([&] { PhantomSlices{p}; }, Status::OutOfMemory, {"exceeds the generator's limits"});

  PhantomSlices source(smallParams());
  std::vector<float> slice(std::size_t(source.dims()[0]) * std::size_t(source.dims()[1]));
  test::expectError([&] { source.readSlice(source.dims()[2], slice.data()); }, Status::InvalidInput, {"out of range"});
  test::expectError([&] { source.readSlice(-1, slice.data()); }, Status::InvalidInput, {"out of range"});
}

// Not a check of speed (the box is shared): prints what the default phantom costs here.
TEST(PhantomSlices, DefaultSizeTiming) {
  const auto start = std::chrono::steady_clock::now();
  PhantomSlices source(PhantomVolumeParams{});
  const double setup = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const auto d = source.dims();
  std::vector<float> slice(std::size_t(d[0]) * std::size_t(d[1]));
  std::uint64_t active = 0;
  for (int z = 0; z < d[2]; ++z) {
    source.readSlice(z, slice.data());
    for (float v : slice) active += v >= 1.0f;
  }
  const double total = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::printf(
      "default phantom: %d x %d x %d voxels from index (%d, %d, %d), %llu active (%.2f %%); set-up %.2f s, "
      "all slices %.2f s (%d threads)\n",
      d[0], d[1], d[2], source.indexMin()[0], source.indexMin()[1], source.indexMin()[2], (unsigned long long)active,
      100.0 * double(active) / (double(d[0]) * d[1] * d[2]), setup, total, tbb::this_task_arena::max_concurrency());
  EXPECT_GT(active, 1000000u);
}
