#pragma once
// Merging overlapping, separately flattened segments into one 2D canvas, and measuring the seam
// (docs/METRICS.md, "Seam metrics").
//
// 1. Overlap: every pair of segments whose 3D boxes come within the tolerance is queried
//    (segment::findOverlap, A = the lower index); pairs without correspondences are reported as
//    not overlapping.
// 2. Placement: per-segment transforms solved jointly over all pairs (alignSegments), optionally
//    with a residual warp; or, seam-aware, each segment (in breadth-first order from the fixed one)
//    re-flattened by the isometric solver with its overlap softly held to where its already placed
//    partners put the same surface points (flatten::PointConstraint, weight seamWeight × the area
//    each correspondence stands for), starting from its rigid placement.
// 3. Seam metrics per pair: d = b' − a' over the correspondences, a' and b' the canvas positions of
//    the same surface point through each segment's canvas uv (per vertex, interpolated by the
//    correspondence's barycentrics): the whole overlap, and its seam line — where the composite
//    switches source: the points whose distances to the two segments' boundaries (geodesic along
//    mesh edges, per vertex, interpolated) differ by at most seamBand and grow in opposite
//    directions (not a tie along an edge both share). "Before" is the naive merge, every segment
//    placed by a translation only.
//
// Canvas units are uv units (voxels): × render scale for pixels, × voxel size for µm.
#include <cstddef>
#include <limits>
#include <string>
#include <vector>

#include "unfurl/core/image.hpp"
#include "unfurl/core/math.hpp"
#include "unfurl/core/progress.hpp"
#include "unfurl/flatten/isometric.hpp"
#include "unfurl/merge/alignment.hpp"
#include "unfurl/merge/seam_metrics.hpp"
#include "unfurl/segment/mesh.hpp"
#include "unfurl/segment/overlap.hpp"
#include "unfurl/texture/render.hpp"

namespace unfurl::merge {

/// One segment: its mesh (faces oriented as flattened) and its own flattening (one uv per vertex,
/// voxel units, flip-free). The mesh must outlive the merge and its result.
struct MergeInput {
  std::string name;
  const segment::Mesh* mesh = nullptr;
  std::vector<Vec2d> uv;
};

struct MergeOptions {
  segment::OverlapOptions overlap;  ///< its progress is ignored (use `progress`)
  AlignmentOptions alignment;       ///< model, fixed segment, robustness, warp
  bool seamAware = false;
  double seamWeight = 10.0;  ///< seam-aware: penalty per unit of overlap area (1/voxel²)
  /// Seam-aware solver: symmetric Dirichlet with exponent 1 (p = 1 converges fastest with constraints).
  flatten::IsometricOptions isometric = [] {
    flatten::IsometricOptions o;
    o.exponent = 1.0;
    o.maxIterations = 200;
    o.relativeEnergyTolerance = 1e-10;
    return o;
  }();
  double seamBand = 1.0;          ///< voxels: half-width of the seam line
  Vec2d textDirection{1.0, 0.0};  ///< for the baseline shift
  Progress progress;              ///< stages "overlap", "align", "seam-aware"
};

struct PairSeam {
  std::size_t a = 0, b = 0;
  bool overlaps = false;
  double areaA = 0.0, areaB = 0.0, fractionA = 0.0, fractionB = 0.0;  ///< voxels², of each segment
  std::size_t correspondences = 0;
  DisplacementStats before;    ///< the naive merge (translations only), over the overlap
  DisplacementStats after;     ///< over the overlap
  DisplacementStats seamLine;  ///< after, on the seam line
  /// After, measured on points the placement was not fit on: the overlap sampled on the offset
  /// lattice (OverlapOptions::offsetLattice, about half a spacing from the fitted samples). The
  /// alignment and the seam-aware re-flattening only see `after`'s points, so `after` is in-sample.
  DisplacementStats heldOut;
  /// NCC of the two segments' renders over the overlap, before / after (measureImageAgreement;
  /// NaN until measured).
  double nccBefore = std::numeric_limits<double>::quiet_NaN();
  double nccAfter = std::numeric_limits<double>::quiet_NaN();
};

struct MergedSegment {
  std::vector<Vec2d> canvasUv;           ///< per vertex, in the canvas (the fixed segment's frame)
  std::vector<Vec2d> beforeUv;           ///< the naive merge's placement (translation only)
  bool placed = true;                    ///< false: no chain of overlaps to the fixed segment (own uv kept)
  double l2 = 0.0, independentL2 = 0.0;  ///< Sander L2 stretch of canvasUv / of the own flattening
  /// Seam-aware: the re-flattening's iterations, convergence and constraint RMS (voxels).
  int iterations = 0;
  bool converged = true;
  double constraintRms = 0.0;
};

struct MergeResult {
  std::vector<MergedSegment> segments;
  std::vector<PairSeam> pairs;                   ///< every pair (a < b) in order (0,1), (0,2), ..., (1,2), ...
  std::vector<segment::OverlapResult> overlaps;  ///< per pair, the correspondences
  AlignmentResult alignment;
  double seamRms = 0.0;        ///< RMS |d| over every overlapping pair's correspondences (area-weighted)
  Vec2d canvasMin, canvasMax;  ///< bounding box of every placed canvas uv
  /// One line per iterate kept at its cap: the alignment (alignment.converged false) and each
  /// placed segment's seam-aware re-flattening (MergedSegment::converged false). Callers print them.
  std::vector<std::string> warnings;
  double seconds = 0.0;
};

/// \throw InvalidInputError for fewer than 2 segments, seamAware together with alignment.warp
/// (the re-flattening would drop the warp), a null mesh, a uv count that differs from the
/// vertex count, a pair whose overlap is oriented oppositely (normals disagree: reorient one
/// segment) or bad options; SolverError when the overlaps do not determine the placement;
/// CancelledError.
MergeResult mergeSegments(const std::vector<MergeInput>& segments, const MergeOptions& options = {});

/// The displacements d = b' − a' (canvas units) of pair `pair`'s correspondences, in their order,
/// with the given canvas uv per segment (e.g. MergedSegment::canvasUv or ::beforeUv).
std::vector<Vec2d> pairDisplacements(const std::vector<MergeInput>& segments, const MergeResult& result,
                                     std::size_t pair, bool before = false);

/// Fills every overlapping pair's nccBefore / nccAfter: at each correspondence (at most
/// maxPoints per pair, evenly strided), A's render at its point (PointRenderer with `options`, along
/// A's interpolated vertex normal) against B's render at the point B puts at the same canvas
/// position (found in B's canvas map; before: the naive merge's). Positions B does not cover are
/// skipped. \throw InvalidInputError for bad render options (Layers is refused).
void measureImageAgreement(const volume::Volume& volume, const std::vector<MergeInput>& segments, MergeResult& result,
                           const texture::RenderOptions& options, std::size_t maxPoints = 20000);

/// The seam heatmap of pair `pair`: |d| (after; canvas units) averaged per face of segment A that
/// holds correspondences, painted over A's canvas layout with a colour bar (flatten::paintFaceValues,
/// grey where A has no overlap), range [0, rangeMax] (rangeMax ≤ 0: the pair's max |d|, at least
/// 1e-3). Returns the range used through `rangeUsed`.
Image8 seamHeatmap(const std::vector<MergeInput>& segments, const MergeResult& result, std::size_t pair,
                   double rangeMax = 0.0, double* rangeUsed = nullptr);

}  // namespace unfurl::merge
