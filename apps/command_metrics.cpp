// unfurl metrics MESH_WITH_UV: the distortion of a mesh's own texture coordinates.
#include <filesystem>

#include "cli.hpp"
#include "metrics_report.hpp"
#include "unfurl/core/error.hpp"
#include "unfurl/flatten/metrics.hpp"
#include "unfurl/flatten/uv_map.hpp"
#include "unfurl/segment/io.hpp"

namespace unfurl::cli {

int runMetrics(const std::vector<std::string>& arguments) {
  Args args("metrics", "MESH_WITH_UV [--images DIR] [--json]",
            {{"images", 0, "DIR", "write the error images (L2 stretch, area error, angle error) into DIR"}});
  if (!args.parse(arguments, 1, 1)) return kExitOk;
  const Output out{args.json(), args.quiet()};
  const std::filesystem::path input = args.positional()[0];
  const double start = nowSeconds();
  segment::ReadResult read = segment::readMesh(input);
  for (const auto& w : read.warnings) out.warn(input.string() + ": " + w);
  if (!read.mesh.hasUvs()) {
    throw InvalidInputError(fileMessage(input, "has no per-vertex texture coordinates to measure"));
  }
  const std::vector<Vec2d> uv =
      read.format == segment::MeshFormat::Obj ? flatten::physicalUvs(input, read.mesh) : read.mesh.uvs;
  const flatten::DistortionMetrics m = flatten::computeMetrics(read.mesh, uv);
  Json j;
  j["method"] = nullptr;
  j["converged"] = nullptr;
  j["iterations"] = nullptr;
  j["fallback"] = nullptr;
  j["fallback_reason"] = nullptr;
  j["seconds"] = nowSeconds() - start;
  j["peak_rss_mb"] = peakRssMb();
  j["scale"] = m.scale;
  const Json metrics = metricsObject(m);
  for (const auto& [key, value] : metrics.items()) j[key] = value;
  j["output"] = args.has("images") ? Json(args.value("images")) : Json(nullptr);
  j["input"] = input.string();
  j["vertices"] = read.mesh.vertexCount();
  j["faces"] = read.mesh.faceCount();
  if (args.has("images")) writeImages(out, args.value("images"), read.mesh, uv, m, j);
  if (args.json()) {
    printJson(j);
    return kExitOk;
  }
  out.say(input.string() + ": " + std::to_string(read.mesh.faceCount()) + " faces, area scale " +
          std::to_string(m.scale));
  sayMetrics(out, m);
  return kExitOk;
}

}  // namespace unfurl::cli
