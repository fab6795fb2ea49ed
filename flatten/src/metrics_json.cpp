#include "unfurl/flatten/metrics_json.hpp"

#include <nlohmann/json.hpp>

namespace unfurl::flatten {

std::string metricsJson(const DistortionMetrics& m) {
  nlohmann::ordered_json j;
  j["L2"] = m.l2;
  j["Linf"] = m.linf;
  j["F_deg"] = m.fDeg;
  j["F_abf"] = m.fAbf;
  j["E"] = m.e;
  j["flips"] = m.flips;
  j["degenerate"] = m.degenerate;
  j["angle_error_mean_deg"] = m.angleErrorMeanDeg;
  j["angle_error_max_deg"] = m.angleErrorMaxDeg;
  j["area_ratio_p1"] = m.areaRatioP1;
  j["area_ratio_p50"] = m.areaRatioP50;
  j["area_ratio_p99"] = m.areaRatioP99;
  return j.dump();
}

}  // namespace unfurl::flatten
