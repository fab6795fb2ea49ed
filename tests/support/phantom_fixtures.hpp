#pragma once
// The phantom the tests build: a small roll with one text column (header only; include it from tests
// that link unfurl_phantom).
#include <gtest/gtest.h>

#include <cstddef>

#include "unfurl/phantom/phantom_volume.hpp"

namespace unfurl::test {

/// A roll of `turns` turns between radii `innerRadius` and `outerRadius`, 64 voxels high, its axis
/// at (centre, centre) from z = 6, with 120-voxel text columns 24 apart and margins 16 (start, end)
/// and 6 (top, bottom). `dotSize`, `letterSpacing`, `lineSpacing` set the text's dots when > 0
/// (otherwise the defaults stay).
inline phantom::PhantomVolumeParams smallPhantomParams(double turns, double innerRadius, double outerRadius,
                                                       double centre, double dotSize = 0.0, double letterSpacing = 0.0,
                                                       double lineSpacing = 0.0) {
  phantom::PhantomVolumeParams p;
  p.sheet.turns = turns;
  p.sheet.innerRadius = innerRadius;
  p.sheet.outerRadius = outerRadius;
  p.sheet.height = 64.0;
  p.sheet.center = {centre, centre, 6.0};
  if (dotSize > 0.0) p.text.dotSize = dotSize;
  if (letterSpacing > 0.0) p.text.letterSpacing = letterSpacing;
  if (lineSpacing > 0.0) p.text.lineSpacing = lineSpacing;
  p.text.columnWidth = 120.0;
  p.text.columnGap = 24.0;
  p.text.marginStart = 16.0;
  p.text.marginEnd = 16.0;
  p.text.marginTop = 6.0;
  p.text.marginBottom = 6.0;
  return p;
}

/// Expects every pixel of a ground-truth ink image of a sheet `height` voxels high to be 255 where
/// inkAt(s, h) says ink at the pixel's centre and 0 elsewhere, calls eachPixel(x, y) on every pixel
/// (after that check), and counts the inked pixels into `inked`. It stops at the first fatal failure
/// (the caller's ASSERT_NO_FATAL_FAILURE then stops the test).
template <typename Image, typename InkAt, typename EachPixel>
void expectInkImage(const Image& image, double height, InkAt inkAt, EachPixel eachPixel, std::size_t& inked) {
  inked = 0;
  for (int y = 0; y < image.height(); ++y) {
    for (int x = 0; x < image.width(); ++x) {
      const Vec2d c = phantom::inkPixelCentre(x, y, height);
      ASSERT_EQ(image.at(x, y), inkAt(c.x, c.y) ? 255 : 0) << "pixel (" << x << ", " << y << ")";
      eachPixel(x, y);
      if (testing::Test::HasFatalFailure()) return;
      inked += image.at(x, y) != 0;
    }
  }
}

}  // namespace unfurl::test
