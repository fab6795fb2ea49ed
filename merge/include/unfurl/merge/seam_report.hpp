#pragma once
// The one seam report (docs/FORMATS.md, "seam report"): what `unfurl merge` writes to seams.json and
// prints with --json, what the demo writes to merge/seams.json and what the C API returns from
// unfurl_merge_get_report_json.
#include <string>
#include <vector>

#include "unfurl/merge/merge.hpp"

namespace unfurl::merge {

/// What the report says beyond the merge itself.
struct SeamReportContext {
  std::vector<std::string> segments;  ///< the inputs as the caller named them (file paths, or names)
  double voxelSizeUm = 0.0;           ///< > 0: seam figures also in µm (rms_um, baseline_shift_um)
  std::vector<std::string> heatmaps;  ///< per pair: its |d| heatmap's path ("" or missing: none)
  std::string output;                 ///< what the merge wrote (a folder or an image; "" none)
};

/// The report as JSON text (2-space indented): unfurl_version, segments, model, warp, seam_aware,
/// canvas, placements (per segment: name, placed, angle_deg, scale, translation, L2, independent_L2,
/// and seam-aware: iterations, converged, constraint_rms), pairs (a, b, overlaps, overlap areas and
/// fractions, correspondences; overlapping: seam (in-sample), seam_line, seam_held_out (offset
/// lattice, points the placement was not fit on), seam_before, ncc_before, ncc_after,
/// heatmap), seam_rms, alignment (converged, iterations, rms, rms_without_warp, unplaced), warnings,
/// units, output, seconds. NCCs not measured are null.
std::string seamReportJson(const std::vector<MergeInput>& inputs, const MergeResult& result,
                           const MergeOptions& options, const SeamReportContext& context);

}  // namespace unfurl::merge
