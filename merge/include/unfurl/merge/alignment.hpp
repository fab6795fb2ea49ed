#pragma once
// Placing N flattened segments in one 2D canvas from their overlaps.
//
// Every overlapping pair (A, B) brings matches: the same 3D points' uv in A's map and in B's
// (a_k, b_k, weight w_k). Per-segment transforms T_i (translation, rigid or similarity) are solved
// jointly so that T_A(a_k) ≈ T_B(b_k) over all pairs, one segment fixed (the gauge):
//   minimize Σ_pairs Σ_k w_k ρ(|T_A(a_k) − T_B(b_k)|),
// ρ Huber's loss (quadratic up to huberDelta, linear beyond), by iteratively reweighted least
// squares. Similarity and translation residuals are linear in (c, s, tx, ty) with
// T(p) = [[c, −s], [s, c]] p + t, so each IRLS step is one small dense solve; rigid keeps
// c² + s² = 1 through Gauss–Newton on (θ, tx, ty), started from the similarity solution.
//
// Segments with no chain of overlapping pairs to the fixed one cannot be placed: they keep the
// identity and are reported (placed = false), never a singular solve.
//
// Residual warp (optional): after the global fit, each non-fixed segment gets a thin-plate spline
// displacement w(p) fitted (with regularization λ) to the residuals T_partner(x) − T_self(x) of its
// matches, at up to maxWarpCentres control points spread evenly over its overlap. The warped
// position of a uv p is T(p) + w(T(p)).
#include <cstddef>
#include <string>
#include <vector>

#include "unfurl/core/math.hpp"
#include "unfurl/core/progress.hpp"

namespace unfurl::merge {

enum class AlignmentModel { Translation, Rigid, Similarity };
const char* alignmentModelName(AlignmentModel model) noexcept;
/// "translation", "rigid" or "similarity". \throw InvalidInputError otherwise.
AlignmentModel parseAlignmentModel(const std::string& name);

/// T(p) = [[c, −s], [s, c]] p + t: rotation by atan2(s, c), scale hypot(c, s).
struct Similarity2 {
  double c = 1.0, s = 0.0;
  Vec2d t;
  Vec2d apply(Vec2d p) const noexcept { return {c * p.x - s * p.y + t.x, s * p.x + c * p.y + t.y}; }
  Similarity2 inverse() const noexcept;
  double angle() const noexcept;
  double scale() const noexcept;
};

/// A thin-plate spline displacement field: w(p) = a0 + A p + Σ_i w_i φ(|p − c_i|), φ(r) = r² log r.
struct ThinPlateSpline {
  std::vector<Vec2d> centres, weights;
  Vec2d a0;
  Vec2d ax{0.0, 0.0}, ay{0.0, 0.0};  ///< the affine part's columns: A p = ax p.x + ay p.y
  bool empty() const noexcept { return centres.empty(); }
  Vec2d displacement(Vec2d p) const noexcept;
};

/// A segment's place in the canvas: p ↦ transform(p), then + warp displacement when it has one.
struct CanvasPlacement {
  Similarity2 transform;
  ThinPlateSpline warp;
  bool placed = true;  ///< false: no chain of overlaps to the fixed segment (identity kept)
  Vec2d apply(Vec2d p) const noexcept {
    const Vec2d q = transform.apply(p);
    return warp.empty() ? q : q + warp.displacement(q);
  }
};

/// The matches of one overlapping pair: a[k] (in segment `a`'s uv) and b[k] (in `b`'s) are the
/// same surface point; weight[k] > 0 (e.g. the area the match stands for), or empty for all 1.
struct PairMatches {
  std::size_t a = 0, b = 0;
  std::vector<Vec2d> uvA, uvB;
  std::vector<double> weight;
};

struct AlignmentOptions {
  AlignmentModel model = AlignmentModel::Rigid;
  std::size_t fixedSegment = 0;     ///< keeps the identity
  double huberDelta = 1.0;          ///< uv units (voxels): residuals beyond it weigh 1/|r| (robust)
  int maxIterations = 100;          ///< IRLS / Gauss–Newton iterations at most
  double tolerance = 1e-12;         ///< converged when no parameter moves more than this (relative to the extent)
  bool warp = false;                ///< fit a residual thin-plate spline per non-fixed segment
  double warpRegularization = 1.0;  ///< λ: larger = smoother (λ = 0 interpolates the centres)
  std::size_t maxWarpCentres = 200;
  Progress progress;  ///< stage "align"
};

struct AlignmentResult {
  std::vector<CanvasPlacement> placements;  ///< one per segment
  bool converged = false;
  int iterations = 0;
  double rms = 0.0;             ///< weighted RMS |T_A(a) − T_B(b)| over all matches (after the warp, if any)
  double rmsWithoutWarp = 0.0;  ///< the same with the global transforms only
  std::vector<double> pairRms;  ///< per pair, after
  std::size_t unplaced = 0;     ///< segments with placed = false
  double seconds = 0.0;
};

/// \throw InvalidInputError for a pair naming a segment ≥ segmentCount, or a == b, mismatched or
/// non-finite matches, a non-positive weight, or bad options (naming them); CancelledError.
AlignmentResult alignSegments(std::size_t segmentCount, const std::vector<PairMatches>& pairs,
                              const AlignmentOptions& options = {});

/// Fits a thin-plate spline w with w(centre_i) ≈ value_i (regularized by λ; needs ≥ 3 centres
/// not on one line, else the result is the mean displacement as a constant).
ThinPlateSpline fitThinPlateSpline(const std::vector<Vec2d>& centres, const std::vector<Vec2d>& values,
                                   double regularization);

}  // namespace unfurl::merge
