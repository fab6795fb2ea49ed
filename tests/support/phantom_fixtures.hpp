#pragma once
// The phantom the tests build: a small roll with one text column (header only; include it from tests
// that link unfurl_phantom).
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

}  // namespace unfurl::test
