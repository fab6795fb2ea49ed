#include "abf_system.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>

#include "unfurl/core/error.hpp"
#include "unfurl/core/math.hpp"
#include "unfurl/segment/topology.hpp"

namespace unfurl::flatten::detail {
namespace {

constexpr std::size_t kGrain = 4096;

template <typename F>
void parallelFaces(std::size_t faces, F&& body) {
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, faces, kGrain), [&](const tbb::blocked_range<std::size_t>& r) {
    for (std::size_t f = r.begin(); f != r.end(); ++f) body(f);
  });
}

}  // namespace

AbfSystem buildAbfSystem(const segment::Mesh& mesh, const AbfOptions& options) {
  AbfSystem s;
  s.faces = mesh.faces.size();
  const std::vector<std::uint8_t> interior = segment::interiorVertexFlags(mesh);
  s.interiorIndex.assign(mesh.positions.size(), -1);
  for (std::size_t v = 0; v < interior.size(); ++v) {
    if (interior[v]) s.interiorIndex[v] = std::int32_t(s.interiorVertices++);
  }
  const std::size_t corners = 3 * s.faces;
  s.meshFaces = &mesh.faces;
  std::vector<double> beta(corners);
  parallelFaces(s.faces, [&](std::size_t f) {
    const auto& t = mesh.faces[f];
    for (int k = 0; k < 3; ++k) {
      const Vec3d p = mesh.positions[t[k]];
      const Vec3d a = mesh.positions[t[(k + 1) % 3]] - p, b = mesh.positions[t[(k + 2) % 3]] - p;
      beta[3 * f + k] = std::atan2(norm(cross(a, b)), dot(a, b));
    }
  });
  for (std::size_t c = 0; c < corners; ++c) {
    if (!(beta[c] > options.minAngle && beta[c] < kPi - options.minAngle)) {
      throw InvalidInputError("ABF: face " + std::to_string(c / 3) + " has a corner angle of " +
                              std::to_string(beta[c] * 180.0 / kPi) +
                              " degrees (degenerate triangle); run cleanup or remesh first");
    }
  }
  // Optimal angles: scale the 3D angles around each interior vertex to sum to 2π.
  std::vector<double> angleSum(s.interiorVertices, 0.0);
  for (std::size_t c = 0; c < corners; ++c) {
    const std::int32_t i = s.interiorIndex[s.cornerVertex(c)];
    if (i >= 0) angleSum[std::size_t(i)] += beta[c];
  }
  s.phi.resize(corners);
  for (std::size_t c = 0; c < corners; ++c) {
    const std::int32_t i = s.interiorIndex[s.cornerVertex(c)];
    s.phi[c] = i >= 0 ? beta[c] * (2.0 * kPi / angleSum[std::size_t(i)]) : beta[c];
  }
  s.optimalAngleWeights = options.optimalAngleWeights;
  s.alpha = s.phi;
  s.lambdaTri.assign(s.faces, 0.0);
  s.lambda2.assign(2 * s.interiorVertices, 0.0);
  return s;
}

double evaluateAbf(AbfSystem& s) {
  const std::size_t corners = 3 * s.faces;
  s.gradAlpha.resize(corners);
  s.cTri.resize(s.faces);
  std::vector<double> logSinAlpha(corners);  // for the wheel constraints below
  s.cotAlpha.resize(corners);
  parallelFaces(s.faces, [&](std::size_t f) {
    double sum = 0.0;
    for (int k = 0; k < 3; ++k) {
      const std::size_t c = 3 * f + k;
      const double a = s.alpha[c];
      const double sine = std::sin(a);
      s.cotAlpha[c] = std::cos(a) / sine;
      logSinAlpha[c] = std::log(sine);
      sum += a;
    }
    s.cTri[f] = sum - kPi;
    for (int k = 0; k < 3; ++k) {
      const std::size_t c = 3 * f + k;
      double g = 2.0 * s.weight(c) * (s.alpha[c] - s.phi[c]) + s.lambdaTri[f];
      if (const auto row = s.planarityRow(s.cornerVertex(c)); row >= 0) g += s.lambda2[std::size_t(row)];
      // Corner k is "next" for the wheel at corner k−1's vertex, "prev" for the wheel at k+1's.
      if (const auto row = s.wheelRow(s.cornerVertex(3 * f + (k + 2) % 3)); row >= 0) {
        g += s.lambda2[std::size_t(row)] * s.cotAlpha[c];
      }
      if (const auto row = s.wheelRow(s.cornerVertex(3 * f + (k + 1) % 3)); row >= 0) {
        g -= s.lambda2[std::size_t(row)] * s.cotAlpha[c];
      }
      s.gradAlpha[c] = g;
    }
  });
  // Vertex constraints: a serial pass over corners (deterministic summation order).
  s.c2.assign(2 * s.interiorVertices, 0.0);
  for (std::size_t i = 0; i < s.interiorVertices; ++i) s.c2[2 * i] = -2.0 * kPi;
  for (std::size_t f = 0; f < s.faces; ++f) {
    for (int k = 0; k < 3; ++k) {
      const std::size_t c = 3 * f + k;
      if (const auto row = s.planarityRow(s.cornerVertex(c)); row >= 0) {
        s.c2[std::size_t(row)] += s.alpha[c];
        s.c2[std::size_t(row) + 1] += logSinAlpha[3 * f + (k + 1) % 3] - logSinAlpha[3 * f + (k + 2) % 3];
      }
    }
  }
  double worst = 0.0;
  for (double g : s.gradAlpha) worst = std::max(worst, std::abs(g));
  for (double g : s.cTri) worst = std::max(worst, std::abs(g));
  for (double g : s.c2) worst = std::max(worst, std::abs(g));
  for (double g : s.gradAlpha) {
    if (!std::isfinite(g)) return INFINITY;
  }
  return worst;
}

double abfEnergy(const AbfSystem& s) {
  double e = 0.0;
  for (std::size_t c = 0; c < s.alpha.size(); ++c) {
    const double d = s.alpha[c] - s.phi[c];
    e += s.weight(c) * d * d;
  }
  return e;
}

void abfHessianDiagonal(const AbfSystem& s, double floor, std::vector<double>& hessian) {
  hessian.resize(3 * s.faces);
  parallelFaces(s.faces, [&](std::size_t f) {
    for (int k = 0; k < 3; ++k) {
      const std::size_t c = 3 * f + k;
      const double base = 2.0 * s.weight(c);
      const double inv2 = 1.0 + s.cotAlpha[c] * s.cotAlpha[c];  // 1 / sin²α
      double h = base;
      // d/dα (±λ cot α) = ∓λ / sin²α.
      if (const auto row = s.wheelRow(s.cornerVertex(3 * f + (k + 2) % 3)); row >= 0)
        h -= s.lambda2[std::size_t(row)] * inv2;
      if (const auto row = s.wheelRow(s.cornerVertex(3 * f + (k + 1) % 3)); row >= 0)
        h += s.lambda2[std::size_t(row)] * inv2;
      hessian[c] = floor > 0.0 ? std::max(h, floor * base) : h;
    }
  });
}

double applyAbfStep(AbfSystem& s, const std::vector<double>& dAlpha, const std::vector<double>& dLambdaTri,
                    const std::vector<double>& dLambda2, double minAngle, double scale) {
  double t = 1.0;
  for (std::size_t c = 0; c < s.alpha.size(); ++c) {
    const double next = s.alpha[c] + dAlpha[c];
    if (next < minAngle) t = std::min(t, (s.alpha[c] - minAngle) / -dAlpha[c]);
    if (next > kPi - minAngle) t = std::min(t, (kPi - minAngle - s.alpha[c]) / dAlpha[c]);
  }
  t = std::max(t, 0.0) * scale;
  for (std::size_t c = 0; c < s.alpha.size(); ++c) s.alpha[c] += t * dAlpha[c];
  for (std::size_t f = 0; f < s.faces; ++f) s.lambdaTri[f] += t * dLambdaTri[f];
  for (std::size_t i = 0; i < s.lambda2.size(); ++i) s.lambda2[i] += t * dLambda2[i];
  return t;
}

void undoAbfStep(AbfSystem& s, const std::vector<double>& dAlpha, const std::vector<double>& dLambdaTri,
                 const std::vector<double>& dLambda2, double applied) {
  for (std::size_t c = 0; c < s.alpha.size(); ++c) s.alpha[c] -= applied * dAlpha[c];
  for (std::size_t f = 0; f < s.faces; ++f) s.lambdaTri[f] -= applied * dLambdaTri[f];
  for (std::size_t i = 0; i < s.lambda2.size(); ++i) s.lambda2[i] -= applied * dLambda2[i];
}

void finishAbfResult(AbfSystem&& s, AbfResult& result) {
  result.angles = std::move(s.alpha);
  result.optimalAngles = std::move(s.phi);
  result.maxTriangleResidual = 0.0;
  for (double v : s.cTri) result.maxTriangleResidual = std::max(result.maxTriangleResidual, std::abs(v));
  result.maxVertexResidual = result.maxWheelResidual = 0.0;
  for (std::size_t i = 0; i < s.interiorVertices; ++i) {
    result.maxVertexResidual = std::max(result.maxVertexResidual, std::abs(s.c2[2 * i]));
    result.maxWheelResidual = std::max(result.maxWheelResidual, std::abs(s.c2[2 * i + 1]));
  }
}

}  // namespace unfurl::flatten::detail
