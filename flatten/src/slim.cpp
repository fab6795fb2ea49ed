// SLIM for the symmetric Dirichlet energy (see slim.hpp).
//
// Per face T: the 3D triangle in a 2D frame (x0 = (0, 0), x1 = (l, 0), x2 = (x, y), y > 0), g1, g2
// the rows of [x1 − x0, x2 − x0]⁻¹ and g0 = −g1 − g2 (the barycentric gradients), so the Jacobian
// of the map is J = Σ_i U_i g_iᵀ (U_i the corner's uv as a column).
//
// Local step. J = [[a, b], [c, d]]: with Q = |(a + d, c − b)| / 2 and S = |(a − d, c + b)| / 2,
// σ1 = Q + S and σ2 = det J / σ1 (no cancellation); the closest rotation has cos θ = (a + d) / 2Q,
// sin θ = (c − b) / 2Q; the left singular vector u1 of σ1 is the principal eigenvector of J Jᵀ,
// at the angle φ = atan2(2 (ac + bd), a² + b² − c² − d²) / 2. M = W² = w2² I + (w1² − w2²) u1 u1ᵀ
// (when σ1 = σ2, w1 = w2 and φ does not matter).
//
// Global step. The proxy Σ_T A_T Σ_c (J_c − R_c)ᵀ M_T (J_c − R_c) (c: the columns) is minimal where
// Σ_j [Σ_T A_T (g_i · g_j) M_T] U_j = Σ_T A_T M_T R_T g_i for every free vertex i: 2×2 blocks
// per vertex pair of a face, unknowns interleaved (u_i, v_i). The pinned vertex's column moves to
// the right-hand side.
//
// Gradient of the true energy for the Armijo slope: f(J) = ‖J‖² (1 + det⁻²) has
// ∂f/∂J = 2 J (1 + det⁻²) − 2 ‖J‖² det⁻³ cof J, and ∇E·d = Σ_T A_T ⟨∂f/∂J_T, J_T(d)⟩ / Σ A.

#include "unfurl/flatten/slim.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <Eigen/Dense>
#include <Eigen/SparseCore>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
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
/// Faces per parallel task; reductions use chunks of exactly this many faces (fixed order).
constexpr std::size_t kChunk = 4096;

/// A face's lower-triangle entries (see the pattern in flattenSlim): (i, i, a ≥ b) at 3 i + a + b,
/// and for corners i ≠ j the one of (i, j) and (j, i) whose row vertex comes later in the unknowns
/// at 9 + 4 (i + j − 1) + 2 a + b (i + j − 1 numbers the three corner pairs).
constexpr int kFaceSlots = 21;
constexpr int faceSlot(int i, int j, int a, int b) { return i == j ? 3 * i + a + b : 9 + 4 * (i + j - 1) + 2 * a + b; }
/// Whether the entry (row 2 ri + a, column 2 rj + b) of two free vertices' block is in the lower
/// triangle, i.e. has a slot.
constexpr bool lowerEntry(std::uint32_t ri, int a, std::uint32_t rj, int b) {
  return 2 * std::uint64_t(ri) + std::uint64_t(a) >= 2 * std::uint64_t(rj) + std::uint64_t(b);
}
constexpr double kInf = std::numeric_limits<double>::infinity();

double secondsSince(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

using Frame = detail::FaceFrame;
using Jac = detail::Jacobian2;
using detail::faceFrames;
using detail::jacobian;

/// The local step's per-face output: M = W² (symmetric: m00, m01, m11) and R (cos, sin).
struct LocalStep {
  double m00, m01, m11, cs, sn;
};

LocalStep localStep(const Jac& j) {
  const double p = j.a + j.d, q = j.c - j.b;
  const double twoQ = std::hypot(p, q), twoS = std::hypot(j.a - j.d, j.c + j.b);
  const double s1 = 0.5 * (twoQ + twoS), s2 = (j.a * j.d - j.b * j.c) / s1;
  const auto weight2 = [](double s) { return (s + 1.0) * (s * s + 1.0) / (s * s * s); };
  const double w1 = weight2(s1), w2 = weight2(s2);
  const double phi = 0.5 * std::atan2(2.0 * (j.a * j.c + j.b * j.d), j.a * j.a + j.b * j.b - j.c * j.c - j.d * j.d);
  const double ux = std::cos(phi), uy = std::sin(phi), dw = w1 - w2;
  return {w2 + dw * ux * ux, dw * ux * uy, w2 + dw * uy * uy, p / twoQ, q / twoQ};
}

std::string faceName(std::size_t f) { return "face " + std::to_string(f); }

}  // namespace

const char* slimStopName(SlimStop stop) noexcept {
  switch (stop) {
    case SlimStop::RelativeEnergy: return "relative-energy";
    case SlimStop::AbsoluteEnergy: return "absolute-energy";
    case SlimStop::Stationary: return "stationary";
    case SlimStop::MaxIterations: return "max-iterations";
    case SlimStop::LineSearchStalled: return "line-search-stalled";
  }
  return "unknown";
}

SlimResult flattenSlim(const Mesh& mesh, const std::vector<Vec2d>& initialUv, const SlimOptions& options) {
  const auto start = Clock::now();
  const std::size_t n = mesh.vertexCount(), faceCount = mesh.faceCount();
  const Progress& progress = options.progress;
  if (faceCount == 0) throw InvalidInputError("slim: the mesh has no faces");
  if (initialUv.size() != n) {
    throw InvalidInputError("slim: the initial map has " + std::to_string(initialUv.size()) + " uv, but the mesh has " +
                            std::to_string(n) + " vertices");
  }
  if (2 * n >= std::size_t(std::numeric_limits<int>::max()) / 8) {
    throw InvalidInputError("slim: too many vertices for 32-bit sparse indices");
  }
  if (!(options.maxIterations >= 0) || !(options.flipStepFraction > 0.0 && options.flipStepFraction < 1.0) ||
      !(options.backtrackFactor > 0.0 && options.backtrackFactor < 1.0) || options.maxBacktracks < 0 ||
      !(options.relativeEnergyTolerance >= 0.0) || options.relativeEnergyWindow < 1 || options.factorizationReuse < 1 ||
      !(options.absoluteEnergyTolerance >= 0.0) || !(options.armijoConstant >= 0.0 && options.armijoConstant < 1.0) ||
      !(options.newtonSwitchTolerance >= 0.0) || !(options.newtonRegularization > 0.0)) {
    throw InvalidInputError(
        "slim: invalid options (need maxIterations >= 0, flipStepFraction and backtrackFactor in (0, 1), "
        "maxBacktracks >= 0, tolerances >= 0, relativeEnergyWindow >= 1, factorizationReuse >= 1, armijoConstant in "
        "[0, 1), newtonRegularization > 0)");
  }
  std::vector<char> referenced(n, 0);
  for (std::size_t f = 0; f < faceCount; ++f) {
    for (const std::uint32_t v : mesh.faces[f]) {
      if (v >= n) {
        throw InvalidInputError("slim: " + faceName(f) + " references vertex " + std::to_string(v) +
                                ", but the mesh has " + std::to_string(n) + " vertices");
      }
      referenced[v] = 1;
    }
  }
  for (std::size_t v = 0; v < n; ++v) {
    if (!referenced[v]) continue;
    const Vec3d p = mesh.positions[v];
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) {
      throw InvalidInputError("slim: vertex " + std::to_string(v) + " has a non-finite position");
    }
    if (!std::isfinite(initialUv[v].x) || !std::isfinite(initialUv[v].y)) {
      throw InvalidInputError("slim: vertex " + std::to_string(v) + " has a non-finite initial uv");
    }
  }
  if (const std::size_t components = segment::faceComponents(mesh); components != 1) {
    throw TopologyError("slim: the mesh has " + std::to_string(components) +
                        " connected components; flatten each one separately");
  }
  const std::vector<Frame> frames = faceFrames(mesh);
  double totalArea = 0.0;
  for (const Frame& fr : frames) totalArea += fr.area;
  if (!(totalArea > 0.0) || !std::isfinite(totalArea)) throw InvalidInputError("slim: the mesh has zero area");
  const double minArea = options.degenerateAreaFraction * totalArea / double(faceCount);
  const auto signedArea2 = [&mesh](const std::vector<Vec2d>& uv, std::size_t f) {
    const Face& face = mesh.faces[f];
    return cross(uv[face[1]] - uv[face[0]], uv[face[2]] - uv[face[0]]);
  };
  for (std::size_t f = 0; f < faceCount; ++f) {
    if (!(frames[f].area > minArea)) {
      throw InvalidInputError("slim: " + faceName(f) + " is degenerate (3D area " + std::to_string(frames[f].area) +
                              ")");
    }
    if (!(signedArea2(initialUv, f) > 0.0)) {
      throw InvalidInputError("slim: the initial map is not flip-free: " + faceName(f) + " has signed uv area " +
                              std::to_string(0.5 * signedArea2(initialUv, f)) + " (must be > 0)");
    }
  }
  progress.report(0.0, "slim: setup");

  // Unknowns: 2 per referenced vertex but the pin (the translation gauge), interleaved (u, v).
  const std::uint32_t pin = mesh.faces[0][0];
  std::vector<std::uint32_t> index(n, kNone);
  std::vector<std::uint32_t> unknownVertex;
  for (std::size_t v = 0; v < n; ++v) {
    if (referenced[v] && v != pin) {
      index[v] = std::uint32_t(unknownVertex.size());
      unknownVertex.push_back(std::uint32_t(v));
    }
  }
  const std::size_t m = unknownVertex.size();
  const auto size = Eigen::Index(2 * m);

  // The fixed pattern (lower triangle) and, per face, the value slot of each entry of its 6 × 6
  // block (corner i, corner j, component a, component b) in the lower triangle: row 2 r_i + a ≥
  // column 2 r_j + b, both corners free. 21 slots a face (faceSlot; −1 where a corner is the pin):
  // 4 bytes × 21 × 10 M faces = 0.84 GB at the largest sheets (36 slots took 1.44 GB).
  Eigen::SparseMatrix<double> lower(size, size);
  std::vector<int> slots(kFaceSlots * faceCount, -1);
  {
    std::vector<Eigen::Triplet<double>> triplets;
    triplets.reserve(21 * faceCount);
    const auto forEachEntry = [&](std::size_t f, const auto& visit) {
      const Face& face = mesh.faces[f];
      for (int i = 0; i < 3; ++i) {
        const std::uint32_t ri = index[face[i]];
        if (ri == kNone) continue;
        for (int j = 0; j < 3; ++j) {
          const std::uint32_t rj = index[face[j]];
          if (rj == kNone) continue;
          for (int a = 0; a < 2; ++a) {
            for (int b = 0; b < 2; ++b) {
              const int row = int(2 * ri) + a, col = int(2 * rj) + b;
              if (lowerEntry(ri, a, rj, b)) visit(faceSlot(i, j, a, b), row, col);
            }
          }
        }
      }
    };
    for (std::size_t f = 0; f < faceCount; ++f) {
      forEachEntry(f, [&](int, int row, int col) { triplets.emplace_back(row, col, 1.0); });
    }
    lower.setFromTriplets(triplets.begin(), triplets.end());
    lower.makeCompressed();
    const int* outer = lower.outerIndexPtr();
    const int* inner = lower.innerIndexPtr();
    for (std::size_t f = 0; f < faceCount; ++f) {
      forEachEntry(f, [&](int k, int row, int col) {
        const int* p = std::lower_bound(inner + outer[col], inner + outer[col + 1], row);
        slots[kFaceSlots * f + std::size_t(k)] = int(p - inner);
      });
    }
  }

  SlimResult result;
  result.uv = initialUv;
  std::vector<Vec2d>& uv = result.uv;
  const auto jacobianAt = [&](const std::vector<Vec2d>& x, std::size_t f) {
    const Face& face = mesh.faces[f];
    return jacobian(frames[f], x[face[0]], x[face[1]], x[face[2]]);
  };
  // E at x + t d (+inf when a signed area is not positive).
  const auto energyAt = [&](const std::vector<Vec2d>& x, const std::vector<Vec2d>* dir, double t) {
    return detail::deterministicSum(faceCount, kChunk,
                                    [&](std::size_t f) {
                                      const Face& face = mesh.faces[f];
                                      Vec2d u[3];
                                      for (int k = 0; k < 3; ++k)
                                        u[k] = dir ? x[face[k]] + t * (*dir)[face[k]] : x[face[k]];
                                      if (!(cross(u[1] - u[0], u[2] - u[0]) > 0.0)) return kInf;
                                      return frames[f].area *
                                             detail::symmetricDirichletExcess(jacobian(frames[f], u[0], u[1], u[2]));
                                    }) /
           totalArea;
  };
  const auto flipBound = [&](const std::vector<Vec2d>& x, const std::vector<Vec2d>& dir) {
    return detail::flipFreeStepBound(mesh.faces, x, dir, kChunk);
  };

  double energy = energyAt(uv, nullptr, 0.0);
  result.initialEnergy = energy;
  std::vector<LocalStep> local(faceCount);
  std::vector<Vec2d> direction(n, Vec2d{0.0, 0.0});
  Eigen::VectorXd rhs(size), current(size);
  detail::SparseCholesky cholesky;
  bool newton = false;  // SLIM steps until the tail (see slim.hpp), projected Newton steps after
  int newtonStart = 0;  // the first Newton iteration

  // The Newton system: H (lower, the same slots) and ∇E (rhs, unscaled by the total area) over the
  // free unknowns, and the pin's parts: its gradient, its 2 × 2 block and its coupling to the free
  // unknowns (see the step below). Faces go in blocks: their gradients and projected Hessians in
  // parallel, then added face by face in face order (the same sums on any thread count).
  constexpr std::size_t kNewtonBlock = 16 * kChunk;
  std::vector<std::array<double, 16>> blockHessian;  // allocated when the first Newton step comes
  std::vector<detail::Jacobian2> blockGradient;
  Eigen::Vector2d pinGradient = Eigen::Vector2d::Zero();
  Eigen::Matrix2d pinBlock = Eigen::Matrix2d::Zero();
  std::vector<Eigen::Triplet<double>> pinCouplingEntries;
  const auto assembleNewton = [&](bool withHessian) {
    blockGradient.resize(std::min(faceCount, kNewtonBlock));
    if (withHessian) blockHessian.resize(std::min(faceCount, kNewtonBlock));
    double* values = lower.valuePtr();
    if (withHessian) {
      std::fill(values, values + lower.nonZeros(), 0.0);
      pinBlock.setZero();
      pinCouplingEntries.clear();
    }
    rhs.setZero();
    pinGradient.setZero();
    for (std::size_t first = 0; first < faceCount; first += kNewtonBlock) {
      const std::size_t last = std::min(faceCount, first + kNewtonBlock);
      tbb::parallel_for(tbb::blocked_range<std::size_t>(first, last, kChunk),
                        [&](const tbb::blocked_range<std::size_t>& r) {
                          for (std::size_t f = r.begin(); f != r.end(); ++f) {
                            const Jac j = jacobianAt(uv, f);
                            blockGradient[f - first] = detail::symmetricDirichletGradient(j);
                            if (withHessian) detail::symmetricDirichletHessianPsd(j, blockHessian[f - first].data());
                          }
                        });
      for (std::size_t f = first; f < last; ++f) {
        const Face& face = mesh.faces[f];
        const Frame& fr = frames[f];
        const double* h = withHessian ? blockHessian[f - first].data() : nullptr;
        const Jac& g = blockGradient[f - first];
        const int* slot = &slots[kFaceSlots * f];
        // ∂(a, b, c, d)/∂u_i = (g_i.x, g_i.y, 0, 0), ∂/∂v_i = (0, 0, g_i.x, g_i.y).
        for (int i = 0; i < 3; ++i) {
          const std::uint32_t ri = index[face[i]];
          const Vec2d gi = fr.g[i];
          const Eigen::Vector2d gradient{fr.area * (g.a * gi.x + g.b * gi.y), fr.area * (g.c * gi.x + g.d * gi.y)};
          if (ri == kNone) {
            pinGradient += gradient;
          } else {
            rhs[Eigen::Index(2 * ri)] += gradient[0];
            rhs[Eigen::Index(2 * ri + 1)] += gradient[1];
          }
          for (int jj = 0; jj < 3 && withHessian; ++jj) {
            const std::uint32_t rj = index[face[jj]];
            if (ri == kNone && rj != kNone) continue;  // the coupling is kept once, as (free, pin)
            const Vec2d gj = fr.g[jj];
            for (int a = 0; a < 2; ++a) {
              for (int b = 0; b < 2; ++b) {
                // Bᵀ P B for rows (2a, 2a + 1) and columns (2b, 2b + 1) of P.
                const double* ra = h + 8 * a;
                const double v = fr.area * (gi.x * (ra[2 * b] * gj.x + ra[2 * b + 1] * gj.y) +
                                            gi.y * (ra[4 + 2 * b] * gj.x + ra[4 + 2 * b + 1] * gj.y));
                if (ri == kNone) {
                  pinBlock(a, b) += v;
                } else if (rj == kNone) {
                  pinCouplingEntries.emplace_back(int(2 * ri) + a, b, v);
                } else if (lowerEntry(ri, a, rj, b)) {
                  values[slot[faceSlot(i, jj, a, b)]] += v;
                }
              }
            }
          }
        }
      }
    }
  };
  // Factors H + μ I, μ = newtonRegularization × mean diagonal (× 1000 per failed attempt).
  // Per factorization: H_fp, (H_ff + μ I)⁻¹ H_fp and the pin's Schur complement.
  Eigen::SparseMatrix<double> pinCoupling;
  Eigen::MatrixXd pinResponse;
  Eigen::LDLT<Eigen::Matrix2d> pinSchur;
  const auto factorNewton = [&]() {
    const int* outer = lower.outerIndexPtr();
    double* values = lower.valuePtr();
    double trace = 0.0;
    for (Eigen::Index col = 0; col < size; ++col) trace += values[outer[col]];  // diagonal first
    double mu = options.newtonRegularization * std::max(trace / double(size), 1e-300);
    for (int attempt = 0;; ++attempt) {
      for (Eigen::Index col = 0; col < size; ++col) values[outer[col]] += mu;
      try {
        cholesky.factorize(lower);
        ++result.factorizations;
        pinCoupling.resize(size, 2);
        pinCoupling.setFromTriplets(pinCouplingEntries.begin(), pinCouplingEntries.end());
        pinResponse = cholesky.solve(Eigen::MatrixXd(pinCoupling));
        pinSchur.compute(pinBlock + mu * Eigen::Matrix2d::Identity() - pinCoupling.transpose() * pinResponse);
        return;
      } catch (const SolverError&) {
        if (attempt == 3) throw;
      }
      for (Eigen::Index col = 0; col < size; ++col) values[outer[col]] -= mu;
      mu *= 1000.0;
    }
  };
  bool stopped = false;
  if (energy < options.absoluteEnergyTolerance) {
    result.stop = SlimStop::AbsoluteEnergy;
    stopped = true;
  }
  if (m == 0 && !stopped) {
    result.stop = SlimStop::Stationary;
    stopped = true;
  }
  for (int iteration = 1; iteration <= options.maxIterations && !stopped; ++iteration) {
    progress.report(0.05 + 0.95 * double(iteration - 1) / double(options.maxIterations),
                    newton ? "slim: newton steps" : "slim: iterating");
    auto t0 = Clock::now();
    // A factorization serves factorizationReuse iterations, SLIM's as well as Newton's (counted
    // from the first Newton step); between, the kept one preconditions the current gradient.
    const bool refactor = (iteration - (newton ? newtonStart : 1)) % options.factorizationReuse == 0;
    if (newton) {
      assembleNewton(refactor);
    } else {
      // Local step.
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, faceCount, kChunk),
                        [&](const tbb::blocked_range<std::size_t>& r) {
                          for (std::size_t f = r.begin(); f != r.end(); ++f) local[f] = localStep(jacobianAt(uv, f));
                        });
      // Global step: values and right-hand side, face by face (fixed order).
      double* values = lower.valuePtr();
      std::fill(values, values + lower.nonZeros(), 0.0);
      rhs.setZero();
      for (std::size_t f = 0; f < faceCount; ++f) {
        const Face& face = mesh.faces[f];
        const Frame& fr = frames[f];
        const LocalStep& ls = local[f];
        const double mm[2][2] = {{ls.m00, ls.m01}, {ls.m01, ls.m11}};
        const int* slot = &slots[kFaceSlots * f];
        for (int i = 0; i < 3; ++i) {
          const std::uint32_t ri = index[face[i]];
          if (ri == kNone) continue;
          // A M R g_i
          const Vec2d g = fr.g[i];
          const Vec2d rg{ls.cs * g.x - ls.sn * g.y, ls.sn * g.x + ls.cs * g.y};
          double bx = fr.area * (mm[0][0] * rg.x + mm[0][1] * rg.y);
          double by = fr.area * (mm[1][0] * rg.x + mm[1][1] * rg.y);
          for (int j = 0; j < 3; ++j) {
            const double k = fr.area * dot(g, fr.g[j]);
            if (index[face[j]] == kNone) {  // the pin: its column to the right-hand side
              const Vec2d up = uv[face[j]];
              bx -= k * (mm[0][0] * up.x + mm[0][1] * up.y);
              by -= k * (mm[1][0] * up.x + mm[1][1] * up.y);
              continue;
            }
            const std::uint32_t rj = index[face[j]];
            for (int a = 0; a < 2; ++a) {
              for (int b = 0; b < 2; ++b) {
                if (lowerEntry(ri, a, rj, b)) {
                  values[slot[faceSlot(i, j, a, b)]] += k * mm[a][b];
                }
              }
            }
          }
          rhs[Eigen::Index(2 * ri)] += bx;
          rhs[Eigen::Index(2 * ri + 1)] += by;
        }
      }
    }
    result.localSeconds += secondsSince(t0);
    progress.check();
    // The step d = −K⁻¹ (K u − b): with K just factored it is the proxy's minimizer minus u (SLIM's
    // step); with a factorization kept from an earlier iteration (factorizationReuse > 1), K u − b
    // is still the current gradient (up to the factor 2), so d is a descent direction
    // preconditioned by the earlier weights.
    t0 = Clock::now();
    // (u, v) per vertex: ordered by vertex; the scroll sheets take 8 iterations (SLIM alone took
    // 16-17), i.e. a few factorizations of this pattern: the count METIS's cost is judged against.
    if (!cholesky.analyzed()) {
      cholesky.analyze(lower, 2, std::max(1.0, 16.0 / options.factorizationReuse));
      // Assembled in the factor's order from now on: no permuted copy of the matrix per factorization.
      std::vector<int> newSlot;
      Eigen::SparseMatrix<double> reordered = cholesky.reorder(lower, &newSlot);
      lower.swap(reordered);
      for (int& slot : slots) {
        if (slot >= 0) slot = newSlot[std::size_t(slot)];
      }
    }
    if (refactor && newton) {
      factorNewton();
    } else if (refactor) {
      cholesky.factorize(lower);
      ++result.factorizations;
    }
    result.factorSeconds += secondsSince(t0);
    t0 = Clock::now();
    Eigen::VectorXd residual;  // SLIM: K u − b; Newton: ∇E (unscaled); the step is −K⁻¹ residual
    if (newton) {
      residual = rhs;
    } else {
      for (std::size_t row = 0; row < m; ++row) {
        const Vec2d u = uv[unknownVertex[row]];
        current[Eigen::Index(2 * row)] = u.x;
        current[Eigen::Index(2 * row + 1)] = u.y;
      }
      // K u − b, K in the factor's order.
      const std::vector<int>& position = cholesky.reorderedIndex();
      Eigen::VectorXd reordered(size);
      for (Eigen::Index i = 0; i < size; ++i) reordered[position[std::size_t(i)]] = current[i];
      const Eigen::VectorXd product = lower.selfadjointView<Eigen::Lower>() * reordered;
      residual.resize(size);
      for (Eigen::Index i = 0; i < size; ++i) residual[i] = product[position[std::size_t(i)]] - rhs[i];
    }
    Eigen::VectorXd step = cholesky.solve(residual);  // the step is −step
    if (newton) {
      // The pinned vertex fixes the translation, but only its few faces resist moving everything
      // else against it: the Newton system restricted to the free unknowns is nearly singular
      // along that translation, and its step would drag the rest of the map away from the pin,
      // distorting the pin's faces. So the step is that of the whole (damped) system, pin
      // included — its 2 × 2 Schur complement gives the pin's step d_p — shifted by −d_p (a
      // translation: the energy does not change) to keep the pin in place.
      const Eigen::Vector2d dp = pinSchur.solve(-pinGradient + pinCoupling.transpose() * step);
      step += pinResponse * dp;
      for (std::size_t row = 0; row < m; ++row) {
        step[Eigen::Index(2 * row)] += dp[0];
        step[Eigen::Index(2 * row + 1)] += dp[1];
      }
    }
    result.solveSeconds += secondsSince(t0);
    if (!step.allFinite()) throw SolverError("slim: the global step's solution is not finite");
    for (std::size_t row = 0; row < m; ++row) {
      direction[unknownVertex[row]] = Vec2d{-step[Eigen::Index(2 * row)], -step[Eigen::Index(2 * row + 1)]};
    }
    progress.check();

    // Line search.
    t0 = Clock::now();
    // ∇E·d: Newton assembled ∇E (rhs; the pin does not move); SLIM's K u − b is the proxy's.
    const double slope = newton ? -rhs.dot(step) / totalArea
                                : detail::deterministicSum(faceCount, kChunk, [&](std::size_t f) {
                                    const Jac g = detail::symmetricDirichletGradient(jacobianAt(uv, f));
                                    const Jac jd = jacobianAt(direction, f);
                                    return frames[f].area * (g.a * jd.a + g.b * jd.b + g.c * jd.c + g.d * jd.d);
                                  }) / totalArea;
    if (!(slope < 0.0)) {
      result.stop = SlimStop::Stationary;
      result.lineSearchSeconds += secondsSince(t0);
      break;
    }
    const double maxStep = flipBound(uv, direction);
    double t = std::min(1.0, options.flipStepFraction * maxStep);
    if (t < 1.0) ++result.flipLimitedSteps;
    double trial = energyAt(uv, &direction, t);
    int backtracks = 0;
    while (!(trial <= energy + options.armijoConstant * t * slope) && backtracks < options.maxBacktracks) {
      t *= options.backtrackFactor;
      ++backtracks;
      trial = energyAt(uv, &direction, t);
    }
    result.backtracks += std::size_t(backtracks);
    result.lineSearchSeconds += secondsSince(t0);
    if (!(trial <= energy + options.armijoConstant * t * slope) || !(trial < energy)) {
      result.stop = SlimStop::LineSearchStalled;
      break;
    }
    for (std::size_t v = 0; v < n; ++v) uv[v] += t * direction[v];
    energy = trial;
    result.iterations = iteration;
    if (newton) ++result.newtonIterations;
    result.energyHistory.push_back(energy);
    if (options.onIteration) options.onIteration(iteration, uv);
    if (energy < options.absoluteEnergyTolerance) {
      result.stop = SlimStop::AbsoluteEnergy;
      break;
    }
    // The mean relative decrease of E_SD = E + 4 over the last `window` iterations.
    const auto& h = result.energyHistory;
    const std::size_t window = std::size_t(options.relativeEnergyWindow);
    if (h.size() >= window) {
      const double before = h.size() == window ? result.initialEnergy : h[h.size() - window - 1];
      if (before - energy < double(window) * options.relativeEnergyTolerance * (before + 4.0)) {
        result.stop = SlimStop::RelativeEnergy;
        break;
      }
      if (!newton && before - energy < double(window) * options.newtonSwitchTolerance * (before + 4.0)) {
        newton = true;
        newtonStart = iteration + 1;
      }
    }
    if (iteration == options.maxIterations) result.stop = SlimStop::MaxIterations;
  }
  result.energy = energy;
  result.converged = result.stop == SlimStop::RelativeEnergy || result.stop == SlimStop::AbsoluteEnergy ||
                     result.stop == SlimStop::Stationary;
  double minSigned = kInf;
  for (std::size_t f = 0; f < faceCount; ++f) minSigned = std::min(minSigned, 0.5 * signedArea2(uv, f));
  result.minSignedArea = minSigned;
  progress.report(1.0, "slim: done");
  result.seconds = secondsSince(start);
  return result;
}

}  // namespace unfurl::flatten
