// Joint robust 2D alignment of segments from their overlap matches (see alignment.hpp).

#include "unfurl/merge/alignment.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <queue>
#include <string>

#include "unfurl/core/error.hpp"

namespace unfurl::merge {

const char* alignmentModelName(AlignmentModel model) noexcept {
  switch (model) {
    case AlignmentModel::Translation: return "translation";
    case AlignmentModel::Rigid: return "rigid";
    case AlignmentModel::Similarity: return "similarity";
  }
  return "?";
}

AlignmentModel parseAlignmentModel(const std::string& name) {
  if (name == "translation") return AlignmentModel::Translation;
  if (name == "rigid") return AlignmentModel::Rigid;
  if (name == "similarity") return AlignmentModel::Similarity;
  throw InvalidInputError("unknown alignment model '" + name + "' (use translation, rigid or similarity)");
}

Similarity2 Similarity2::inverse() const noexcept {
  const double n = c * c + s * s;
  Similarity2 inv;
  inv.c = c / n;
  inv.s = -s / n;
  inv.t = Vec2d{0.0, 0.0} - Vec2d{inv.c * t.x - inv.s * t.y, inv.s * t.x + inv.c * t.y};
  return inv;
}

double Similarity2::angle() const noexcept { return std::atan2(s, c); }
double Similarity2::scale() const noexcept { return std::hypot(c, s); }

namespace {

double tpsKernel(double r2) { return r2 > 0.0 ? 0.5 * r2 * std::log(r2) : 0.0; }  // r² log r

int parameterCount(AlignmentModel model) {
  return model == AlignmentModel::Translation ? 2 : (model == AlignmentModel::Rigid ? 3 : 4);
}

// Current parameters of one segment: translation (tx, ty); rigid (θ, tx, ty); similarity (c, s, tx, ty).
struct Parameters {
  double theta = 0.0;
  Similarity2 transform;
};

// ∂T(x)/∂p, 2 × k, for the model at the current parameters.
Eigen::Matrix<double, 2, Eigen::Dynamic> jacobian(AlignmentModel model, const Parameters& p, Vec2d x) {
  Eigen::Matrix<double, 2, Eigen::Dynamic> j(2, parameterCount(model));
  if (model == AlignmentModel::Translation) {
    j << 1, 0, 0, 1;
  } else if (model == AlignmentModel::Rigid) {
    const double c = std::cos(p.theta), s = std::sin(p.theta);
    j << -s * x.x - c * x.y, 1, 0, c * x.x - s * x.y, 0, 1;
  } else {
    j << x.x, -x.y, 1, 0, x.y, x.x, 0, 1;
  }
  return j;
}

void update(AlignmentModel model, Parameters& p, const double* d) {
  if (model == AlignmentModel::Translation) {
    p.transform.t += Vec2d{d[0], d[1]};
  } else if (model == AlignmentModel::Rigid) {
    p.theta += d[0];
    p.transform.c = std::cos(p.theta);
    p.transform.s = std::sin(p.theta);
    p.transform.t += Vec2d{d[1], d[2]};
  } else {
    p.transform.c += d[0];
    p.transform.s += d[1];
    p.transform.t += Vec2d{d[2], d[3]};
  }
}

void validate(std::size_t segmentCount, const std::vector<PairMatches>& pairs, const AlignmentOptions& o) {
  if (segmentCount == 0) throw InvalidInputError("align: no segments");
  if (o.fixedSegment >= segmentCount) throw InvalidInputError("align: the fixed segment is out of range");
  if (!(o.huberDelta > 0.0) || !std::isfinite(o.huberDelta)) throw InvalidInputError("align: huberDelta must be > 0");
  if (o.maxIterations < 1) throw InvalidInputError("align: maxIterations must be >= 1");
  if (!(o.warpRegularization >= 0.0)) throw InvalidInputError("align: warpRegularization must be >= 0");
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    const PairMatches& p = pairs[i];
    const std::string name = "align: pair " + std::to_string(i);
    if (p.a >= segmentCount || p.b >= segmentCount || p.a == p.b) {
      throw InvalidInputError(name + " names segments " + std::to_string(p.a) + " and " + std::to_string(p.b) +
                              " (need two different ones below " + std::to_string(segmentCount) + ")");
    }
    if (p.uvA.size() != p.uvB.size() || (!p.weight.empty() && p.weight.size() != p.uvA.size())) {
      throw InvalidInputError(name + " has mismatched match arrays");
    }
    for (std::size_t k = 0; k < p.uvA.size(); ++k) {
      const bool finite = std::isfinite(p.uvA[k].x) && std::isfinite(p.uvA[k].y) && std::isfinite(p.uvB[k].x) &&
                          std::isfinite(p.uvB[k].y);
      if (!finite || (!p.weight.empty() && !(p.weight[k] > 0.0 && std::isfinite(p.weight[k])))) {
        throw InvalidInputError(name + ", match " + std::to_string(k) + ": non-finite uv or non-positive weight");
      }
    }
  }
}

double weightOf(const PairMatches& p, std::size_t k) { return p.weight.empty() ? 1.0 : p.weight[k]; }

// Evenly spread control points: matches binned on a grid over their bounding box, one centre per
// occupied cell (the weighted means of position and value).
void binCentres(const std::vector<Vec2d>& points, const std::vector<Vec2d>& values, const std::vector<double>& weights,
                std::size_t maxCentres, std::vector<Vec2d>& centres, std::vector<Vec2d>& means) {
  Vec2d lo = points[0], hi = points[0];
  for (const Vec2d& p : points) {
    lo = {std::min(lo.x, p.x), std::min(lo.y, p.y)};
    hi = {std::max(hi.x, p.x), std::max(hi.y, p.y)};
  }
  for (int side = int(std::ceil(std::sqrt(double(maxCentres)))); side >= 1; --side) {
    const double cell = std::max({hi.x - lo.x, hi.y - lo.y, 1e-9}) / side;
    std::map<std::pair<long, long>, std::array<double, 5>> bins;  // Σw, Σw x, Σw y, Σw vx, Σw vy
    for (std::size_t k = 0; k < points.size(); ++k) {
      const auto key = std::make_pair(long((points[k].x - lo.x) / cell), long((points[k].y - lo.y) / cell));
      auto& b = bins[key];
      const double w = weights[k];
      b[0] += w, b[1] += w * points[k].x, b[2] += w * points[k].y, b[3] += w * values[k].x, b[4] += w * values[k].y;
    }
    if (bins.size() > maxCentres && side > 1) continue;
    centres.clear();
    means.clear();
    for (const auto& [key, b] : bins) {
      centres.push_back({b[1] / b[0], b[2] / b[0]});
      means.push_back({b[3] / b[0], b[4] / b[0]});
    }
    return;
  }
}

}  // namespace

Vec2d ThinPlateSpline::displacement(Vec2d p) const noexcept {
  Vec2d d = a0 + ax * p.x + ay * p.y;
  for (std::size_t i = 0; i < centres.size(); ++i) {
    const Vec2d r = p - centres[i];
    d += weights[i] * tpsKernel(dot(r, r));
  }
  return d;
}

ThinPlateSpline fitThinPlateSpline(const std::vector<Vec2d>& centres, const std::vector<Vec2d>& values,
                                   double regularization) {
  ThinPlateSpline tps;
  if (centres.empty() || centres.size() != values.size()) return tps;
  const auto n = Eigen::Index(centres.size());
  Vec2d mean{0.0, 0.0};
  for (const Vec2d& v : values) mean += v / double(n);
  // Collinear or too few centres: the affine part is undetermined; a constant displacement.
  double spread = 0.0;
  for (Eigen::Index i = 2; i < n; ++i) {
    spread =
        std::max(spread, std::abs(cross(centres[std::size_t(1)] - centres[0], centres[std::size_t(i)] - centres[0])));
  }
  if (n < 3 || spread < 1e-9) {
    tps.centres = {centres[0]};
    tps.weights = {Vec2d{0.0, 0.0}};
    tps.a0 = mean;
    return tps;
  }
  Eigen::MatrixXd m = Eigen::MatrixXd::Zero(n + 3, n + 3);
  Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(n + 3, 2);
  for (Eigen::Index i = 0; i < n; ++i) {
    const Vec2d ci = centres[std::size_t(i)];
    for (Eigen::Index j = 0; j < n; ++j) {
      const Vec2d r = ci - centres[std::size_t(j)];
      m(i, j) = tpsKernel(dot(r, r));
    }
    m(i, i) += regularization;
    m(i, n) = m(n, i) = 1.0;
    m(i, n + 1) = m(n + 1, i) = ci.x;
    m(i, n + 2) = m(n + 2, i) = ci.y;
    rhs(i, 0) = values[std::size_t(i)].x;
    rhs(i, 1) = values[std::size_t(i)].y;
  }
  const Eigen::MatrixXd x = m.fullPivLu().solve(rhs);
  tps.centres = centres;
  tps.weights.resize(centres.size());
  for (Eigen::Index i = 0; i < n; ++i) tps.weights[std::size_t(i)] = {x(i, 0), x(i, 1)};
  tps.a0 = {x(n, 0), x(n, 1)};
  tps.ax = {x(n + 1, 0), x(n + 1, 1)};
  tps.ay = {x(n + 2, 0), x(n + 2, 1)};
  return tps;
}

AlignmentResult alignSegments(std::size_t segmentCount, const std::vector<PairMatches>& pairs,
                              const AlignmentOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  validate(segmentCount, pairs, options);
  AlignmentResult result;
  result.placements.resize(segmentCount);

  // Which segments a chain of non-empty pairs joins to the fixed one, in breadth-first order.
  std::vector<std::vector<std::size_t>> adjacent(segmentCount);
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    if (pairs[i].uvA.empty()) continue;
    adjacent[pairs[i].a].push_back(i);
    adjacent[pairs[i].b].push_back(i);
  }
  std::vector<char> reached(segmentCount, 0);
  std::vector<std::size_t> order{options.fixedSegment};
  reached[options.fixedSegment] = 1;
  for (std::size_t q = 0; q < order.size(); ++q) {
    for (const std::size_t pi : adjacent[order[q]]) {
      const std::size_t other = pairs[pi].a == order[q] ? pairs[pi].b : pairs[pi].a;
      if (!reached[other]) {
        reached[other] = 1;
        order.push_back(other);
      }
    }
  }
  // Unknowns: every reached segment but the fixed one.
  std::vector<int> slot(segmentCount, -1);
  int unknownSegments = 0;
  for (std::size_t s = 0; s < segmentCount; ++s) {
    result.placements[s].placed = reached[s] != 0;
    if (!reached[s]) ++result.unplaced;
    if (reached[s] && s != options.fixedSegment) slot[s] = unknownSegments++;
  }

  std::vector<Parameters> params(segmentCount);
  const auto solveModel = [&](AlignmentModel model) {
    const int k = parameterCount(model);
    const auto size = Eigen::Index(k * unknownSegments);
    double extent = 1.0;
    for (const PairMatches& p : pairs) {
      for (std::size_t i = 0; i < p.uvA.size(); ++i) {
        extent =
            std::max({extent, std::abs(p.uvA[i].x), std::abs(p.uvA[i].y), std::abs(p.uvB[i].x), std::abs(p.uvB[i].y)});
      }
    }
    bool converged = false;
    int iteration = 0;
    for (; iteration < options.maxIterations && size > 0 && !converged; ++iteration) {
      options.progress.check();
      Eigen::MatrixXd h = Eigen::MatrixXd::Zero(size, size);
      Eigen::VectorXd g = Eigen::VectorXd::Zero(size);
      for (const PairMatches& p : pairs) {
        const int sa = slot[p.a], sb = slot[p.b];
        if (!reached[p.a] || (sa < 0 && sb < 0)) continue;
        for (std::size_t i = 0; i < p.uvA.size(); ++i) {
          const Vec2d r = params[p.a].transform.apply(p.uvA[i]) - params[p.b].transform.apply(p.uvB[i]);
          const double len = std::sqrt(dot(r, r));
          const double w = weightOf(p, i) * (len <= options.huberDelta ? 1.0 : options.huberDelta / len);
          Eigen::Matrix<double, 2, Eigen::Dynamic> ja = jacobian(model, params[p.a], p.uvA[i]);
          Eigen::Matrix<double, 2, Eigen::Dynamic> jb = -jacobian(model, params[p.b], p.uvB[i]);
          const Eigen::Vector2d rv(r.x, r.y);
          const int slots[2] = {sa, sb};
          const Eigen::Matrix<double, 2, Eigen::Dynamic>* js[2] = {&ja, &jb};
          for (int u = 0; u < 2; ++u) {
            if (slots[u] < 0) continue;
            g.segment(slots[u] * k, k) += w * js[u]->transpose() * rv;
            for (int v = 0; v < 2; ++v) {
              if (slots[v] < 0) continue;
              h.block(slots[u] * k, slots[v] * k, k, k) += w * js[u]->transpose() * (*js[v]);
            }
          }
        }
      }
      const Eigen::LDLT<Eigen::MatrixXd> ldlt(h);
      const Eigen::VectorXd d = ldlt.solve(-g);
      if (ldlt.info() != Eigen::Success || !d.allFinite() || !ldlt.isPositive() ||
          ldlt.vectorD().minCoeff() <= 1e-14 * std::max(1.0, ldlt.vectorD().maxCoeff())) {
        throw SolverError(
            "align: the overlaps do not determine the transforms (too few distinct matches between some pair)");
      }
      double largest = 0.0;
      for (std::size_t s = 0; s < segmentCount; ++s) {
        if (slot[s] < 0) continue;
        update(model, params[s], d.data() + slot[s] * k);
        for (int j = 0; j < k; ++j) {
          // Angles and (c, s) are scaled by the extent to compare with translations.
          const bool linear = model == AlignmentModel::Translation || (model == AlignmentModel::Rigid ? j > 0 : j > 1);
          largest = std::max(largest, std::abs(d(slot[s] * k + j)) * (linear ? 1.0 : extent));
        }
      }
      converged = largest <= options.tolerance * extent;
      options.progress.report(0.9 * double(iteration + 1) / double(options.maxIterations), "align");
    }
    result.iterations += iteration;
    return converged || size == 0;
  };
  if (options.model == AlignmentModel::Rigid) {
    solveModel(AlignmentModel::Similarity);  // the start: then the scale is dropped
    for (std::size_t s = 0; s < segmentCount; ++s) {
      params[s].theta = params[s].transform.angle();
      params[s].transform.c = std::cos(params[s].theta);
      params[s].transform.s = std::sin(params[s].theta);
    }
  }
  result.converged = solveModel(options.model);
  for (std::size_t s = 0; s < segmentCount; ++s) result.placements[s].transform = params[s].transform;

  // Weighted RMS over all matches (of reached pairs) with the current placements.
  const auto rmsOf = [&](const PairMatches& p, double* sumOut = nullptr, double* weightOut = nullptr) {
    double sum = 0.0, weights = 0.0;
    for (std::size_t i = 0; i < p.uvA.size(); ++i) {
      const Vec2d r = result.placements[p.a].apply(p.uvA[i]) - result.placements[p.b].apply(p.uvB[i]);
      sum += weightOf(p, i) * dot(r, r);
      weights += weightOf(p, i);
    }
    if (sumOut) *sumOut += sum;
    if (weightOut) *weightOut += weights;
    return weights > 0.0 ? std::sqrt(sum / weights) : 0.0;
  };
  const auto totalRms = [&] {
    double sum = 0.0, weights = 0.0;
    for (const PairMatches& p : pairs) {
      if (reached[p.a] && reached[p.b]) rmsOf(p, &sum, &weights);
    }
    return weights > 0.0 ? std::sqrt(sum / weights) : 0.0;
  };
  result.rmsWithoutWarp = totalRms();

  if (options.warp) {
    // In breadth-first order, each segment is warped onto its already final partners.
    std::vector<char> final(segmentCount, 0);
    final[options.fixedSegment] = 1;
    for (std::size_t q = 1; q < order.size(); ++q) {
      const std::size_t s = order[q];
      std::vector<Vec2d> points, residuals;
      std::vector<double> weights;
      for (const std::size_t pi : adjacent[s]) {
        const PairMatches& p = pairs[pi];
        const bool selfIsA = p.a == s;
        if (!final[selfIsA ? p.b : p.a]) continue;
        for (std::size_t i = 0; i < p.uvA.size(); ++i) {
          const Vec2d self = result.placements[s].transform.apply(selfIsA ? p.uvA[i] : p.uvB[i]);
          const Vec2d other = result.placements[selfIsA ? p.b : p.a].apply(selfIsA ? p.uvB[i] : p.uvA[i]);
          points.push_back(self);
          residuals.push_back(other - self);
          weights.push_back(weightOf(p, i));
        }
      }
      if (!points.empty()) {
        std::vector<Vec2d> centres, values;
        binCentres(points, residuals, weights, std::max<std::size_t>(1, options.maxWarpCentres), centres, values);
        result.placements[s].warp = fitThinPlateSpline(centres, values, options.warpRegularization);
      }
      final[s] = 1;
    }
  }
  result.pairRms.reserve(pairs.size());
  for (const PairMatches& p : pairs) result.pairRms.push_back(reached[p.a] && reached[p.b] ? rmsOf(p) : 0.0);
  result.rms = totalRms();
  options.progress.report(1.0, "align");
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace unfurl::merge
