// Symmetric Dirichlet (constant-proxy descent) and ARAP (local/global) with a flip-preventing line
// search (see isometric.hpp).
//
// Per face T: its 3D triangle is laid out in a 2D frame (x0 = (0, 0), x1 = (l, 0), x2 = (x, y),
// y > 0), E_T = [x1 − x0, x2 − x0] and g1, g2 the rows of E_T⁻¹, g0 = −g1 − g2 (the gradients of
// the barycentric coordinates). The Jacobian of the map to uv is J = Σ_i U_i g_iᵀ, so a function
// f(J) has ∂f/∂U_i = (∂f/∂J) g_i, and Σ_T A_T ‖J_T‖² = Uᵀ K U per coordinate with
// K_ij = Σ_T A_T g_i · g_j (the cotangent Laplacian). One vertex is pinned (its row and column are
// eliminated), which makes K SPD for a connected mesh; it is factored once.
//
// Symmetric Dirichlet: f = ‖J‖² (1 + det⁻²) (2×2: ‖J⁻¹‖ = ‖J‖ / det). The step solves
// 2 K d = −∇E (two right-hand sides); ∇E·d is known from the right-hand side. det J > 0 is the
// signed area's sign, and f → ∞ as det → 0⁺: the line search never reaches a flip.
//
// ARAP: the rotation closest to J = [[a, b], [c, d]] maximizes tr(Rᵀ J) = cos θ (a + d) +
// sin θ (c − b), so cos θ = (a + d)/r, sin θ = (c − b)/r, r = hypot(a + d, c − b) (no SVD), and
// ‖J − R‖² = ‖J‖² − 2r + 2. Global step: K U* = B, B_j = Σ_T A_T R_T g_j; d = U* − U. Since R
// was optimal for U, the surrogate S(t) = Σ A ‖J(U + t d) − R‖² is a convex quadratic with
// S(0) = E(0), minimal at t = 1, and E(t) ≤ S(t) < E(0) for t ∈ (0, 1]; the slope is
// ∇E·d = −2 dᵀ K d (envelope theorem).
//
// Flips: the signed area 2A(t) = (e1 + t d1) × (e2 + t d2) = c + b t + a t² is positive at t = 0;
// the smallest positive root over all faces bounds the step. Trial points with a non-positive
// signed area anywhere have energy +inf, so they are never accepted.
//
// Determinism: per-face work is independent; per-vertex right-hand sides sum their incident faces
// in increasing face order; energies and bounds are reduced over fixed chunks, combined in chunk
// order. So the result is bit-identical for any thread count.

#include "unfurl/flatten/isometric.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <Eigen/SparseCore>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>
#include <string>
#include <vector>

#include "sparse_cholesky.hpp"
#include "symmetric_dirichlet.hpp"
#include "unfurl/core/error.hpp"
#include "unfurl/segment/topology.hpp"

namespace unfurl::flatten {
namespace {

using Clock = std::chrono::steady_clock;
using segment::Face;
using segment::Mesh;

constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();
/// Faces / vertices per parallel task. Reductions use chunks of exactly kChunk faces, so their
/// summation order does not depend on the scheduler.
constexpr std::size_t kChunk = 8192;
constexpr std::size_t kVertexGrain = 4096;

double secondsSince(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

using detail::FaceFrame;
using Jacobian = detail::Jacobian2;
using detail::jacobian;

/// ‖J − R‖², R the rotation closest to J: ‖J‖² − 2r + 2 with r = hypot(a + d, c − b); as
/// ‖J‖² = (r² + s²) / 2, s² = (a − d)² + (b + c)², this is (r − 2)² / 2 + s² / 2 (no cancellation).
double arapEnergy(const Jacobian& j) {
  const double r = std::hypot(j.a + j.d, j.c - j.b);
  const double s2 = (j.a - j.d) * (j.a - j.d) + (j.b + j.c) * (j.b + j.c);
  return 0.5 * (r - 2.0) * (r - 2.0) + 0.5 * s2;
}

std::string faceName(std::size_t f) { return "face " + std::to_string(f); }

}  // namespace

IsometricResult flattenIsometric(const Mesh& mesh, const std::vector<Vec2d>& initialUv,
                                 const IsometricOptions& options) {
  const auto start = Clock::now();
  const std::size_t n = mesh.vertexCount(), faceCount = mesh.faceCount();
  const Progress& progress = options.progress;
  if (faceCount == 0) throw InvalidInputError("isometric: the mesh has no faces");
  if (initialUv.size() != n) {
    throw InvalidInputError("isometric: the initial map has " + std::to_string(initialUv.size()) +
                            " uv, but the mesh has " + std::to_string(n) + " vertices");
  }
  if (n >= std::size_t(kNone) || 3 * faceCount >= std::size_t(kNone)) {
    throw InvalidInputError("isometric: too many vertices or faces for 32-bit indices");
  }
  if (!(options.maxIterations >= 0) || !(options.flipStepFraction > 0.0 && options.flipStepFraction < 1.0) ||
      !(options.backtrackFactor > 0.0 && options.backtrackFactor < 1.0) || options.maxBacktracks < 0 ||
      !(options.exponent >= 1.0 && options.exponent <= 1e3)) {
    throw InvalidInputError(
        "isometric: invalid options (need maxIterations >= 0, flipStepFraction and backtrackFactor in (0, 1), "
        "maxBacktracks >= 0, exponent in [1, 1000])");
  }
  for (std::size_t f = 0; f < faceCount; ++f) {
    for (const std::uint32_t v : mesh.faces[f]) {
      if (v >= n) {
        throw InvalidInputError("isometric: " + faceName(f) + " references vertex " + std::to_string(v) +
                                ", but the mesh has " + std::to_string(n) + " vertices");
      }
    }
  }
  std::vector<char> referenced(n, 0);
  for (const Face& face : mesh.faces) {
    for (const std::uint32_t v : face) referenced[v] = 1;
  }
  for (std::size_t v = 0; v < n; ++v) {
    if (!referenced[v]) continue;
    const Vec3d p = mesh.positions[v];
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) {
      throw InvalidInputError("isometric: vertex " + std::to_string(v) + " has a non-finite position");
    }
    if (!std::isfinite(initialUv[v].x) || !std::isfinite(initialUv[v].y)) {
      throw InvalidInputError("isometric: vertex " + std::to_string(v) + " has a non-finite initial uv");
    }
  }

  const std::vector<PointConstraint>& constraints = options.constraints;
  for (std::size_t c = 0; c < constraints.size(); ++c) {
    const PointConstraint& pc = constraints[c];
    const bool finite = std::isfinite(pc.uv.x) && std::isfinite(pc.uv.y) && std::isfinite(pc.weight) &&
                        std::isfinite(pc.bary[0]) && std::isfinite(pc.bary[1]) && std::isfinite(pc.bary[2]);
    if (pc.face >= faceCount || !finite || pc.weight < 0.0) {
      throw InvalidInputError("isometric: constraint " + std::to_string(c) + " needs a face below " +
                              std::to_string(faceCount) + ", finite barycentrics and uv and a weight >= 0");
    }
  }

  // Connectivity (a single pin fixes the gauge of one component only).
  if (const std::size_t components = segment::faceComponents(mesh); components != 1) {
    throw TopologyError("isometric: the mesh has " + std::to_string(components) +
                        " connected components; flatten each one separately");
  }

  const std::vector<FaceFrame> frames = detail::faceFrames(mesh);
  double totalArea = 0.0;
  for (const FaceFrame& fr : frames) totalArea += fr.area;
  if (!(totalArea > 0.0) || !std::isfinite(totalArea)) throw InvalidInputError("isometric: the mesh has zero area");
  const double minArea = options.degenerateAreaFraction * totalArea / double(faceCount);
  for (std::size_t f = 0; f < faceCount; ++f) {
    if (!(frames[f].area > minArea)) {
      throw InvalidInputError("isometric: " + faceName(f) + " is degenerate (3D area " +
                              std::to_string(frames[f].area) + ")");
    }
  }
  const auto signedArea2 = [&mesh](const std::vector<Vec2d>& uv, std::size_t f) {
    const Face& face = mesh.faces[f];
    return cross(uv[face[1]] - uv[face[0]], uv[face[2]] - uv[face[0]]);
  };
  for (std::size_t f = 0; f < faceCount; ++f) {
    if (!(signedArea2(initialUv, f) > 0.0)) {
      throw InvalidInputError("isometric: the initial map is not flip-free: " + faceName(f) + " has signed uv area " +
                              std::to_string(0.5 * signedArea2(initialUv, f)) + " (must be > 0)");
    }
  }
  progress.report(0.0, "isometric: setup");

  // Vertex → incident corners, in increasing face order.
  std::vector<std::uint32_t> offsets(n + 1, 0), corners(3 * faceCount);
  for (const Face& face : mesh.faces) {
    for (const std::uint32_t v : face) ++offsets[v + 1];
  }
  for (std::size_t v = 0; v < n; ++v) offsets[v + 1] += offsets[v];
  {
    std::vector<std::uint32_t> fill(offsets.begin(), offsets.end() - 1);
    for (std::size_t f = 0; f < faceCount; ++f) {
      for (int k = 0; k < 3; ++k) corners[fill[mesh.faces[f][k]]++] = static_cast<std::uint32_t>(3 * f + k);
    }
  }

  // Unknowns: referenced vertices except the pin (none with constraints: they fix the gauge).
  const std::uint32_t pin = constraints.empty() ? mesh.faces[0][0] : kNone;
  std::vector<std::uint32_t> index(n, kNone);
  std::vector<std::uint32_t> unknownVertex;
  for (std::size_t v = 0; v < n; ++v) {
    if (referenced[v] && v != pin) {
      index[v] = static_cast<std::uint32_t>(unknownVertex.size());
      unknownVertex.push_back(static_cast<std::uint32_t>(v));
    }
  }
  const std::size_t m = unknownVertex.size();

  const auto gradient = [&frames](std::size_t f, int k) -> Vec2d { return frames[f].g[k]; };

  IsometricResult result;
  result.uv = initialUv;
  std::vector<Vec2d>& uv = result.uv;

  // Vertex → incident constraint corners (3 c + k), in increasing constraint order.
  std::vector<std::uint32_t> constraintOffsets(n + 1, 0), constraintCorners(3 * constraints.size());
  for (const PointConstraint& pc : constraints) {
    for (const std::uint32_t v : mesh.faces[pc.face]) ++constraintOffsets[v + 1];
  }
  for (std::size_t v = 0; v < n; ++v) constraintOffsets[v + 1] += constraintOffsets[v];
  {
    std::vector<std::uint32_t> fill(constraintOffsets.begin(), constraintOffsets.end() - 1);
    for (std::size_t c = 0; c < constraints.size(); ++c) {
      for (int k = 0; k < 3; ++k)
        constraintCorners[fill[mesh.faces[constraints[c].face][k]]++] = std::uint32_t(3 * c + k);
    }
  }
  // Σ_k b_k u_k − target of constraint c at base + t dir.
  const auto residual = [&](std::size_t c, const std::vector<Vec2d>& base, const std::vector<Vec2d>* dir, double t) {
    const PointConstraint& pc = constraints[c];
    const Face& face = mesh.faces[pc.face];
    Vec2d r = Vec2d{0.0, 0.0} - pc.uv;
    for (int k = 0; k < 3; ++k)
      r += pc.bary[std::size_t(k)] * (dir ? base[face[k]] + t * (*dir)[face[k]] : base[face[k]]);
    return r;
  };
  const auto constraintSum = [&](const std::vector<Vec2d>& base, const std::vector<Vec2d>* dir, double t) {
    double sum = 0.0;
    for (std::size_t c = 0; c < constraints.size(); ++c) {
      const Vec2d r = residual(c, base, dir, t);
      sum += constraints[c].weight * dot(r, r);
    }
    return sum;
  };

  // K (lower triangle, free unknowns), column by column in face order: deterministic; and C (the
  // constraints' Σ w b bᵀ, on K's pattern: a constraint couples the corners of one face).
  detail::SparseCholesky cholesky;
  Eigen::SparseMatrix<double> kLower, cLower;
  double factoredScale = 1.0;  // the matrix factored is K + C / factoredScale
  if (m > 0) {
    std::vector<Eigen::Triplet<double>> triplets;
    triplets.reserve(6 * faceCount);
    for (std::size_t f = 0; f < faceCount; ++f) {
      const Face& face = mesh.faces[f];
      const Vec2d g[3] = {gradient(f, 0), gradient(f, 1), gradient(f, 2)};
      for (int i = 0; i < 3; ++i) {
        const std::uint32_t ri = index[face[i]];
        if (ri == kNone) continue;
        for (int j = 0; j < 3; ++j) {
          const std::uint32_t rj = index[face[j]];
          if (rj == kNone || rj > ri) continue;
          triplets.emplace_back(int(ri), int(rj), frames[f].area * dot(g[i], g[j]));
        }
      }
    }
    const auto size = static_cast<Eigen::Index>(m);
    kLower.resize(size, size);
    kLower.setFromTriplets(triplets.begin(), triplets.end());
    triplets.clear();
    for (const PointConstraint& pc : constraints) {
      const Face& face = mesh.faces[pc.face];
      for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) {
          const std::uint32_t ri = index[face[i]], rj = index[face[j]];
          if (rj > ri) continue;
          triplets.emplace_back(int(ri), int(rj), pc.weight * pc.bary[std::size_t(i)] * pc.bary[std::size_t(j)]);
        }
      }
    }
    cLower.resize(size, size);
    cLower.setFromTriplets(triplets.begin(), triplets.end());
    triplets.clear();
    triplets.shrink_to_fit();
    const auto t0 = Clock::now();
    const Eigen::SparseMatrix<double> lower = kLower + cLower;
    cholesky.analyze(lower);
    cholesky.factorize(lower);
    result.factorSeconds = secondsSince(t0);
  }
  progress.report(0.05, "isometric: factorized");

  const bool arap = options.energy == IsometricEnergy::Arap;
  const double exponent = options.exponent;
  // Per-face energy (+inf for a non-positive signed area) at uv + t d.
  const auto energyAt = [&](const std::vector<Vec2d>& base, const std::vector<Vec2d>* dir, double t) {
    const double sum = detail::deterministicSum(faceCount, kChunk, [&](std::size_t f) {
      const Face& face = mesh.faces[f];
      Vec2d u[3];
      for (int k = 0; k < 3; ++k) u[k] = dir ? base[face[k]] + t * (*dir)[face[k]] : base[face[k]];
      if (!(cross(u[1] - u[0], u[2] - u[0]) > 0.0)) return std::numeric_limits<double>::infinity();
      const Jacobian j = jacobian(frames[f], u[0], u[1], u[2]);
      if (arap) return frames[f].area * arapEnergy(j);
      const double e = detail::symmetricDirichletExcess(j);
      return frames[f].area * (exponent == 1.0 ? e : std::pow(e, exponent));
    });
    return (sum + constraintSum(base, dir, t)) / totalArea;
  };

  // E^(1/p) ≤ tolerance (E^(1/p) is the L^p mean of the per-face energies: comparable for any p).
  const double absoluteTolerance =
      arap || exponent == 1.0 ? options.absoluteEnergyTolerance : std::pow(options.absoluteEnergyTolerance, exponent);
  const auto smallEnough = [absoluteTolerance](double e) { return e <= absoluteTolerance; };
  double energy = energyAt(uv, nullptr, 0.0);
  result.initialEnergy = energy;
  // ARAP: (cos θ, sin θ) of R_T; symmetric Dirichlet: w ∂e/∂J (4) and w = p e^(p−1) per face.
  std::vector<double> perFace((arap ? 2 : 5) * faceCount);
  std::vector<Vec2d> direction(n, Vec2d{0.0, 0.0});
  Eigen::MatrixXd rhs(Eigen::Index(m), 2);
  const int maxIterations = options.maxIterations;

  const auto flipBound = [&](const std::vector<Vec2d>& x, const std::vector<Vec2d>& dir) {
    return detail::flipFreeStepBound(mesh.faces, x, dir, kChunk);
  };

  enum class Step { Accepted, Stationary, Stalled };
  double stepLength = 0.0, stepEnergy = 0.0;
  // One descent step from x (energy ex): direction, flip bound, line search. On success
  // stepLength / stepEnergy hold the accepted t and E(x + t d).
  const auto descend = [&](const std::vector<Vec2d>& x, double ex) -> Step {
    // Per-face step: rotations (ARAP) or energy gradients (symmetric Dirichlet).
    tbb::parallel_for(
        tbb::blocked_range<std::size_t>(0, faceCount, kChunk), [&](const tbb::blocked_range<std::size_t>& r) {
          for (std::size_t f = r.begin(); f != r.end(); ++f) {
            const Face& face = mesh.faces[f];
            const Jacobian j = jacobian(frames[f], x[face[0]], x[face[1]], x[face[2]]);
            if (arap) {
              const double p = j.a + j.d, q = j.c - j.b, h = std::hypot(p, q);
              perFace[2 * f] = h > 0.0 ? p / h : 1.0;
              perFace[2 * f + 1] = h > 0.0 ? q / h : 0.0;
            } else {
              const Jacobian g = detail::symmetricDirichletGradient(j);
              // d(e^p) = p e^(p−1) de
              const double w =
                  exponent == 1.0 ? 1.0 : exponent * std::pow(detail::symmetricDirichletExcess(j), exponent - 1.0);
              double* out = &perFace[5 * f];
              out[0] = w * g.a, out[1] = w * g.b, out[2] = w * g.c, out[3] = w * g.d, out[4] = w;
            }
          }
        });
    progress.check();
    // Symmetric Dirichlet with an exponent p ≠ 1: the proxy 2K is scaled by the area-weighted mean
    // of p e^(p−1) (the Hessian of e^p is p e^(p−1) times that of e near an isometry).
    const double proxyScale =
        arap || exponent == 1.0 ? 1.0 : detail::deterministicSum(faceCount, kChunk, [&](std::size_t f) {
                                          return frames[f].area * perFace[5 * f + 4];
                                        }) / totalArea;
    if (!(proxyScale > 0.0) || !std::isfinite(proxyScale)) return Step::Stationary;
    // With constraints the proxy is proxyScale K + C, factored as K + C / scale: refactored when the
    // scale moved by more than 1 %. The scale is floored (near an isometry p e^(p−1) → 0 and C / scale
    // would swamp K in floating point); any SPD proxy gives a descent direction.
    const double scale = std::max(proxyScale, 1e-4);
    if (!constraints.empty() && std::abs(scale - factoredScale) > 0.01 * factoredScale) {
      const auto tf = Clock::now();
      cholesky.factorize(Eigen::SparseMatrix<double>(kLower + cLower * (1.0 / scale)));
      factoredScale = scale;
      result.factorSeconds += secondsSince(tf);
    }
    std::vector<Vec2d> residuals(constraints.size());
    for (std::size_t c = 0; c < constraints.size(); ++c) residuals[c] = residual(c, x, nullptr, 0.0);
    // Right-hand side, per unknown in increasing face order. ARAP: B_j = Σ_T A_T R_T g_j minus the
    // pin's column K_{j,pin} U_pin (the solution is the target U*). Symmetric Dirichlet:
    // −½ ∂E/∂U_j = −½ Σ_T A_T (∂f/∂J) g_j (the solution is the step d).
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, m, kVertexGrain),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                        for (std::size_t row = r.begin(); row != r.end(); ++row) {
                          const std::uint32_t v = unknownVertex[row];
                          double bx = 0.0, by = 0.0;
                          for (std::uint32_t c = offsets[v]; c < offsets[v + 1]; ++c) {
                            const std::size_t f = corners[c] / 3;
                            const int k = static_cast<int>(corners[c] % 3);
                            const Vec2d g = gradient(f, k);
                            const double a = frames[f].area;
                            if (arap) {
                              const double cs = perFace[2 * f], sn = perFace[2 * f + 1];
                              bx += a * (cs * g.x - sn * g.y);
                              by += a * (sn * g.x + cs * g.y);
                              const Face& face = mesh.faces[f];
                              for (int i = 0; i < 3; ++i) {
                                if (face[i] != pin) continue;
                                const double kij = a * dot(gradient(f, i), g);
                                bx -= kij * x[pin].x;
                                by -= kij * x[pin].y;
                              }
                            } else {
                              const double* d = &perFace[5 * f];
                              bx -= 0.5 * a * (d[0] * g.x + d[1] * g.y);
                              by -= 0.5 * a * (d[2] * g.x + d[3] * g.y);
                            }
                          }
                          // Constraints. ARAP: + Σ_c w b_v target_c; symmetric Dirichlet: −½ ∂/∂U_v of
                          // Σ w |r|², i.e. − Σ_c w b_v r_c.
                          for (std::uint32_t c = constraintOffsets[v]; c < constraintOffsets[v + 1]; ++c) {
                            const PointConstraint& pc = constraints[constraintCorners[c] / 3];
                            const double wb = pc.weight * pc.bary[constraintCorners[c] % 3];
                            const Vec2d r = arap ? pc.uv : Vec2d{0.0, 0.0} - residuals[constraintCorners[c] / 3];
                            bx += wb * r.x;
                            by += wb * r.y;
                          }
                          rhs(Eigen::Index(row), 0) = bx / proxyScale;
                          rhs(Eigen::Index(row), 1) = by / proxyScale;
                        }
                      });
    progress.check();
    const auto ts = Clock::now();
    const Eigen::MatrixXd solution = cholesky.solve(rhs);
    result.solveSeconds += secondsSince(ts);
    double gradDotD = 0.0;  // ∇E_raw · d (symmetric Dirichlet), summed in unknown order
    for (std::size_t row = 0; row < m; ++row) {
      const std::uint32_t v = unknownVertex[row];
      const Vec2d s{solution(Eigen::Index(row), 0), solution(Eigen::Index(row), 1)};
      direction[v] = arap ? s - x[v] : s;
      if (!arap) gradDotD -= 2.0 * proxyScale * (rhs(Eigen::Index(row), 0) * s.x + rhs(Eigen::Index(row), 1) * s.y);
    }

    const double maxStep = flipBound(x, direction);
    // dᵀ (K + C) d: C's part is Σ w |Σ b d|², the constraint residual of the direction alone.
    double dCd = 0.0;
    for (std::size_t c = 0; c < constraints.size(); ++c) {
      const Face& face = mesh.faces[constraints[c].face];
      Vec2d r{0.0, 0.0};
      for (int k = 0; k < 3; ++k) r += constraints[c].bary[std::size_t(k)] * direction[face[k]];
      dCd += constraints[c].weight * dot(r, r);
    }
    const double dKd = dCd + detail::deterministicSum(faceCount, kChunk, [&](std::size_t f) {
                         const Face& face = mesh.faces[f];
                         const Jacobian j =
                             jacobian(frames[f], direction[face[0]], direction[face[1]], direction[face[2]]);
                         return frames[f].area * (j.a * j.a + j.b * j.b + j.c * j.c + j.d * j.d);
                       });
    // ARAP: ∇E·d = −2 dᵀ (K + C) d (envelope theorem); symmetric Dirichlet: from the right-hand side.
    const double slope = (arap ? -2.0 * dKd : gradDotD) / totalArea;
    if (!(dKd > 0.0) || !(slope < 0.0)) return Step::Stationary;  // no descent (up to rounding)

    double t = std::min(1.0, options.flipStepFraction * maxStep);
    if (t < 1.0) ++result.flipLimitedSteps;
    double trialEnergy = energyAt(x, &direction, t);
    int backtracks = 0;
    while (!(trialEnergy <= ex + options.armijoConstant * t * slope) && backtracks < options.maxBacktracks) {
      t *= options.backtrackFactor;
      ++backtracks;
      trialEnergy = energyAt(x, &direction, t);
      progress.check();
    }
    result.backtracks += std::size_t(backtracks);
    if (!(trialEnergy <= ex + options.armijoConstant * t * slope)) return Step::Stalled;
    stepLength = t;
    stepEnergy = trialEnergy;
    return Step::Accepted;
  };

  // Momentum (Kovalsky et al.'s acceleration): the step starts from y = U_k + θ (U_k − U_{k−1}),
  // θ = min(momentum, flipStepFraction × flip bound), and is kept only if it ends below E(U_k);
  // otherwise the iteration is redone from U_k without momentum (so E never increases).
  const bool useMomentum = !arap && options.momentum > 0.0;
  std::vector<Vec2d> previousUv, extrapolated, momentumDirection;
  if (useMomentum) {
    extrapolated.assign(n, Vec2d{0.0, 0.0});
    momentumDirection.assign(n, Vec2d{0.0, 0.0});
  }

  for (int iteration = 1; iteration <= maxIterations && m > 0; ++iteration) {
    progress.report(0.05 + 0.95 * double(iteration - 1) / double(maxIterations), "isometric: iterating");
    if (smallEnough(energy)) {
      result.converged = true;
      break;
    }
    const std::vector<Vec2d>* base = &uv;
    double baseEnergy = energy;
    if (useMomentum && !previousUv.empty()) {
      for (std::size_t v = 0; v < n; ++v) momentumDirection[v] = uv[v] - previousUv[v];
      const double theta = std::min(options.momentum, options.flipStepFraction * flipBound(uv, momentumDirection));
      for (std::size_t v = 0; v < n; ++v) extrapolated[v] = uv[v] + theta * momentumDirection[v];
      const double e = energyAt(extrapolated, nullptr, 0.0);
      if (std::isfinite(e)) {
        base = &extrapolated;
        baseEnergy = e;
      }
    }
    Step step = descend(*base, baseEnergy);
    if (base != &uv && (step != Step::Accepted || !(stepEnergy < energy))) {
      ++result.momentumRestarts;
      base = &uv;
      step = descend(uv, energy);
    }
    if (step == Step::Stationary) {
      result.converged = true;
      break;
    }
    if (step == Step::Stalled) {
      result.lineSearchStalled = true;
      break;
    }
    if (useMomentum) previousUv = uv;
    for (std::size_t v = 0; v < n; ++v) uv[v] = (*base)[v] + stepLength * direction[v];
    const double previous = energy;
    energy = stepEnergy;
    result.iterations = iteration;
    result.energyHistory.push_back(energy);
    if (options.onIteration) options.onIteration(iteration, uv);
    if (previous - energy < options.relativeEnergyTolerance * previous || smallEnough(energy)) {
      result.converged = true;
      break;
    }
  }
  result.energy = energy;
  if (!constraints.empty()) {
    double weights = 0.0;
    for (const PointConstraint& pc : constraints) weights += pc.weight;
    const double sum = constraintSum(uv, nullptr, 0.0);
    result.constraintEnergy = sum / totalArea;
    result.constraintRms = weights > 0.0 ? std::sqrt(sum / weights) : 0.0;
  }
  double minSigned = std::numeric_limits<double>::infinity();
  for (std::size_t f = 0; f < faceCount; ++f) minSigned = std::min(minSigned, 0.5 * signedArea2(uv, f));
  result.minSignedArea = minSigned;
  progress.report(1.0, "isometric: done");
  result.seconds = secondsSince(start);
  return result;
}

}  // namespace unfurl::flatten
