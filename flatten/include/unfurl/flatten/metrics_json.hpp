#pragma once
// The one JSON form of the distortion metrics (docs/FORMATS.md, "metrics object"), written by every
// report that shows them: `unfurl flatten` / `unfurl metrics` --json, `unfurl compare`'s report.json,
// the demo's --json and the C API.
#include <string>

#include "unfurl/flatten/metrics.hpp"

namespace unfurl::flatten {

/// {"L2", "Linf", "F_deg", "F_abf", "E", "flips", "degenerate", "angle_error_mean_deg",
/// "angle_error_max_deg", "area_ratio_p1", "area_ratio_p50", "area_ratio_p99"} as one JSON object's
/// text (compact); an infinite L2 / L∞ (a degenerate face) is written as null.
std::string metricsJson(const DistortionMetrics& metrics);

}  // namespace unfurl::flatten
