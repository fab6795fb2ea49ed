// What `unfurl flatten` and `unfurl metrics` both report (metrics_report.hpp).
#include "metrics_report.hpp"

#include <cstdio>

#include "unfurl/flatten/error_images.hpp"
#include "unfurl/flatten/metrics_json.hpp"

namespace unfurl::cli {

Json metricsObject(const flatten::DistortionMetrics& m) { return Json::parse(flatten::metricsJson(m)); }

void sayMetrics(const Output& out, const flatten::DistortionMetrics& m) {
  char line[200];
  std::snprintf(line, sizeof line, "L2 %.6f   Linf %.6f   F(M) %.6g deg²   F_abf %.6g   E(M) %.6g", m.l2, m.linf,
                m.fDeg, m.fAbf, m.e);
  out.say(line);
  std::snprintf(line, sizeof line,
                "flips %zu   degenerate %zu   angle error mean %.4f° max %.4f°   area ratio p1 %.4f p50 %.4f p99 %.4f",
                m.flips, m.degenerate, m.angleErrorMeanDeg, m.angleErrorMaxDeg, m.areaRatioP1, m.areaRatioP50,
                m.areaRatioP99);
  out.say(line);
}

void writeImages(const Output& out, const std::filesystem::path& dir, const segment::Mesh& mesh,
                 const std::vector<Vec2d>& uv, const flatten::DistortionMetrics& m, Json& j) {
  const auto images = flatten::writeErrorImages(dir, mesh, uv, m);
  Json list = Json::array();
  for (const auto& i : images) {
    list.push_back({{"quantity", i.quantity}, {"path", i.path.string()}, {"range", {i.rangeMin, i.rangeMax}}});
    out.say("wrote " + i.path.string());
  }
  j["images"] = list;
}

}  // namespace unfurl::cli
