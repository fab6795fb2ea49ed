// Seam displacement statistics (see seam_metrics.hpp).

#include "unfurl/merge/seam_metrics.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>

#include "unfurl/core/error.hpp"

namespace unfurl::merge {

DisplacementStats displacementStats(const std::vector<Vec2d>& d, const std::vector<double>& w, Vec2d textDirection) {
  if (!w.empty() && w.size() != d.size()) {
    throw InvalidInputError("seam metrics: " + std::to_string(w.size()) + " weights for " + std::to_string(d.size()) +
                            " displacements");
  }
  const double tl = norm(textDirection);
  if (!(tl > 0.0) || !std::isfinite(tl)) throw InvalidInputError("seam metrics: the text direction must be non-zero");
  const auto weight = [&w](std::size_t i) { return w.empty() ? 1.0 : w[i]; };
  DisplacementStats s;
  s.count = d.size();
  if (d.empty()) return s;
  std::vector<std::pair<double, double>> lengths(d.size());  // |d|, weight
  double sum2 = 0.0;
  for (std::size_t i = 0; i < d.size(); ++i) {
    const double wi = weight(i);
    if (!std::isfinite(d[i].x) || !std::isfinite(d[i].y) || !(wi > 0.0) || !std::isfinite(wi)) {
      throw InvalidInputError("seam metrics: displacement " + std::to_string(i) +
                              " is not finite or its weight is not positive");
    }
    s.weight += wi;
    s.mean += d[i] * wi;
    sum2 += wi * dot(d[i], d[i]);
    lengths[i] = {norm(d[i]), wi};
    s.max = std::max(s.max, lengths[i].first);
  }
  s.mean = s.mean / s.weight;
  s.rms = std::sqrt(sum2 / s.weight);
  std::sort(lengths.begin(), lengths.end());
  double acc = 0.0;
  s.p95 = lengths.back().first;
  for (const auto& [len, wi] : lengths) {
    acc += wi;
    if (acc >= 0.95 * s.weight) {
      s.p95 = len;
      break;
    }
  }
  const Vec2d t = textDirection / tl;
  s.baselineShift = dot(s.mean, Vec2d{-t.y, t.x});
  return s;
}

}  // namespace unfurl::merge
