#include "unfurl/merge/seam_report.hpp"

#include <cmath>
#include <nlohmann/json.hpp>

#include "unfurl/core/math.hpp"
#include "unfurl/core/version.hpp"

namespace unfurl::merge {
namespace {

using Json = nlohmann::ordered_json;

Json statsJson(const DisplacementStats& s, double voxelSizeUm) {
  Json j = {{"mean", {s.mean.x, s.mean.y}},      {"rms", s.rms},    {"p95", s.p95}, {"max", s.max},
            {"baseline_shift", s.baselineShift}, {"count", s.count}};
  if (voxelSizeUm > 0.0) {
    j["rms_um"] = s.rms * voxelSizeUm;
    j["baseline_shift_um"] = s.baselineShift * voxelSizeUm;
  }
  return j;
}

Json nullableNumber(double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); }

}  // namespace

std::string seamReportJson(const std::vector<MergeInput>& inputs, const MergeResult& r, const MergeOptions& options,
                           const SeamReportContext& context) {
  const double voxelSizeUm = context.voxelSizeUm;
  Json j;
  j["unfurl_version"] = versionString();
  Json segs = Json::array();
  for (const std::string& s : context.segments) segs.push_back(s);
  j["segments"] = segs;
  j["model"] = alignmentModelName(options.alignment.model);
  j["warp"] = options.alignment.warp;
  j["seam_aware"] = options.seamAware;
  j["canvas"] = {{"min", {r.canvasMin.x, r.canvasMin.y}}, {"max", {r.canvasMax.x, r.canvasMax.y}}};
  Json placements = Json::array();
  for (std::size_t i = 0; i < inputs.size(); ++i) {
    const auto& t = r.alignment.placements[i].transform;
    const auto& m = r.segments[i];
    Json e = {{"name", inputs[i].name},
              {"placed", m.placed},
              {"angle_deg", t.angle() * 180.0 / kPi},
              {"scale", t.scale()},
              {"translation", {t.t.x, t.t.y}},
              {"L2", m.l2},
              {"independent_L2", m.independentL2}};
    if (options.seamAware) {
      e["iterations"] = m.iterations;
      e["converged"] = m.converged;
      e["constraint_rms"] = m.constraintRms;
    }
    placements.push_back(e);
  }
  j["placements"] = placements;
  Json pairs = Json::array();
  for (std::size_t p = 0; p < r.pairs.size(); ++p) {
    const auto& s = r.pairs[p];
    Json e = {{"a", s.a},
              {"b", s.b},
              {"overlaps", s.overlaps},
              {"overlap_area", s.areaA},
              {"overlap_area_b", s.areaB},
              {"fraction_a", s.fractionA},
              {"fraction_b", s.fractionB},
              {"correspondences", s.correspondences}};
    if (s.overlaps) {
      e["seam"] = statsJson(s.after, voxelSizeUm);
      e["seam_line"] = statsJson(s.seamLine, voxelSizeUm);
      // In-sample (`seam`: the points the placement was fit on) and held out (the offset lattice).
      e["seam_held_out"] = statsJson(s.heldOut, voxelSizeUm);
      e["seam_before"] = statsJson(s.before, voxelSizeUm);
      e["ncc_before"] = nullableNumber(s.nccBefore);
      e["ncc_after"] = nullableNumber(s.nccAfter);
      if (p < context.heatmaps.size() && !context.heatmaps[p].empty()) e["heatmap"] = context.heatmaps[p];
    }
    pairs.push_back(e);
  }
  j["pairs"] = pairs;
  j["seam_rms"] = r.seamRms;
  j["alignment"] = {{"converged", r.alignment.converged},
                    {"iterations", r.alignment.iterations},
                    {"rms", nullableNumber(r.alignment.rms)},
                    {"rms_without_warp", nullableNumber(r.alignment.rmsWithoutWarp)},
                    {"unplaced", r.alignment.unplaced}};
  j["warnings"] = r.warnings;
  j["units"] = "canvas units = voxels (x render scale for pixels)";
  j["output"] = context.output;
  j["seconds"] = r.seconds;
  return j.dump(2);
}

}  // namespace unfurl::merge
