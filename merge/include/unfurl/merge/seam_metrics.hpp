#pragma once
// Seam-distortion statistics (docs/METRICS.md, "Seam metrics"): displacements
// d = b' − a' between where two merged segments put the same surface points, in canvas units.
#include <cstddef>
#include <vector>

#include "unfurl/core/math.hpp"

namespace unfurl::merge {

struct DisplacementStats {
  std::size_t count = 0;
  double weight = 0.0;  ///< Σ weights (e.g. the overlap area the displacements stand for)
  Vec2d mean;           ///< weighted mean vector: the global shift
  double rms = 0.0;     ///< sqrt(Σ w |d|² / Σ w)
  double p95 = 0.0;     ///< weighted 95th percentile of |d|
  double max = 0.0;     ///< max |d|
  /// The mean's component perpendicular to the text lines (the paper's Figure 2 baseline shift):
  /// mean · n, n = the text direction turned +90° (text along +u → n = +v).
  double baselineShift = 0.0;
};

/// Statistics of `d` with weights `w` (empty: all 1; else one per displacement, > 0). `textDirection`
/// is normalized (default +u: text reads along +u in an upright render). Empty input → count 0 and
/// zeros. \throw InvalidInputError for mismatched sizes, non-finite values or non-positive weights.
DisplacementStats displacementStats(const std::vector<Vec2d>& d, const std::vector<double>& w = {},
                                    Vec2d textDirection = {1.0, 0.0});

}  // namespace unfurl::merge
