#pragma once
// What `unfurl flatten` and `unfurl metrics` both report: the metrics object (flatten::metricsJson),
// the two human lines, and the error images with their list in the JSON.
#include <filesystem>
#include <vector>

#include "cli.hpp"
#include "unfurl/core/math.hpp"
#include "unfurl/flatten/metrics.hpp"
#include "unfurl/segment/mesh.hpp"

namespace unfurl::cli {

/// flatten::metricsJson as a JSON object.
Json metricsObject(const flatten::DistortionMetrics& m);
/// L2, Linf, F(M), E(M) and the rest on two lines.
void sayMetrics(const Output& out, const flatten::DistortionMetrics& m);
/// The error images into dir, listed under "images" in j.
void writeImages(const Output& out, const std::filesystem::path& dir, const segment::Mesh& mesh,
                 const std::vector<Vec2d>& uv, const flatten::DistortionMetrics& m, Json& j);

}  // namespace unfurl::cli
