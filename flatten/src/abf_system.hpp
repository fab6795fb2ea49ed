#pragma once
// Internal: the Lagrange-Newton system shared by ABF and ABF++ (see abf.hpp for the formulation).
//
// Corner c = 3f + k is corner k of face f, at vertex faces[f][k]. For a face (v0, v1, v2), corner i
// is the "next" corner of the wheel at v(i−1) and the "prev" corner of the wheel at v(i+1), so
// the wheel constraint at an interior vertex u is Σ log sin α_next − Σ log sin α_prev = 0 (the sine
// rule around u), and ∂C_wheel(u)/∂α_c = ±cot α_c.
//
// Multiplier layout: λ_tri (one per face); λ2 interleaved per interior vertex i: 2i = vertex sum
// (planarity), 2i + 1 = wheel (length).

#include <cstdint>
#include <vector>

#include "unfurl/flatten/abf.hpp"
#include "unfurl/segment/mesh.hpp"

namespace unfurl::flatten::detail {

struct AbfSystem {
  std::size_t faces = 0;
  std::size_t interiorVertices = 0;
  std::vector<std::int32_t> interiorIndex;                ///< per vertex: index among interior vertices, or −1
  const std::vector<segment::Face>* meshFaces = nullptr;  ///< the mesh's (the system lives while it does)
  std::vector<double> phi;                                ///< optimal angles, per corner
  bool optimalAngleWeights = true;                        ///< AbfOptions::optimalAngleWeights: w = 1/φ², else 1

  // Iterate.
  std::vector<double> alpha;      ///< per corner
  std::vector<double> lambdaTri;  ///< per face
  std::vector<double> lambda2;    ///< 2 per interior vertex

  // Residuals of the current iterate (evaluate()).
  std::vector<double> gradAlpha;  ///< ∂L/∂α per corner
  std::vector<double> cTri;       ///< per face: Σ α − π
  std::vector<double> c2;         ///< per interior vertex: 2i = Σ α − 2π, 2i+1 = wheel
  std::vector<double> cotAlpha;   ///< per corner
  // Large meshes: every per-corner array is 24 bytes a face (240 MB at 10 M faces), so what is
  // cheap to recompute or look up (the weights, log sin α, the corners' vertices) is not kept.

  /// The vertex of corner c.
  std::uint32_t cornerVertex(std::size_t c) const { return (*meshFaces)[c / 3][c % 3]; }
  /// Energy weight w of corner c.
  double weight(std::size_t c) const { return optimalAngleWeights ? 1.0 / (phi[c] * phi[c]) : 1.0; }

  /// Interior row index of the planarity / wheel constraint of vertex v, or −1.
  std::int64_t planarityRow(std::uint32_t v) const {
    return interiorIndex[v] < 0 ? -1 : 2 * std::int64_t(interiorIndex[v]);
  }
  std::int64_t wheelRow(std::uint32_t v) const {
    return interiorIndex[v] < 0 ? -1 : 2 * std::int64_t(interiorIndex[v]) + 1;
  }
};

/// Seconds spent per phase of the Newton steps; a solve step adds its assembly, analysis,
/// factorization, solve and back-substitution, the loop the rest.
using AbfTimings = AbfPhaseSeconds;

/// Topology (interior vertices: every incident edge has two faces), 3D angles, optimal angles φ
/// and weights; α = φ, multipliers 0. \throw InvalidInputError for a degenerate corner angle.
AbfSystem buildAbfSystem(const segment::Mesh& mesh, const AbfOptions& options);

/// Fills gradAlpha, cTri, c2, cotAlpha for the current iterate (TBB parallel,
/// deterministic). Returns ‖(gradAlpha, cTri, c2)‖∞.
double evaluateAbf(AbfSystem& system);

/// E(α) = Σ w (α − φ)² (serial, deterministic).
double abfEnergy(const AbfSystem& system);

/// Diagonal of the Hessian of the Lagrangian w.r.t. α at the current iterate: 2w plus the wheel
/// terms ∓λ_wheel / sin²α (exact: the Lagrangian is separable in α). With floor > 0 every entry
/// is kept ≥ 2w·floor (a positive definite approximation); floor = 0 gives the exact diagonal.
void abfHessianDiagonal(const AbfSystem& system, double floor, std::vector<double>& hessian);

/// Applies scale · t · (δα, δλ_tri, δλ2), t ≤ 1 the largest factor that keeps every angle in
/// [minAngle, π − minAngle]; returns scale · t.
double applyAbfStep(AbfSystem& system, const std::vector<double>& dAlpha, const std::vector<double>& dLambdaTri,
                    const std::vector<double>& dLambda2, double minAngle, double scale);

/// Takes back a step applyAbfStep applied with factor `applied`.
void undoAbfStep(AbfSystem& system, const std::vector<double>& dAlpha, const std::vector<double>& dLambdaTri,
                 const std::vector<double>& dLambda2, double applied);

/// Runs the Newton loop shared by ABF and ABF++; `solveStep` computes (δα, δλ_tri, δλ2) from the
/// evaluated system and the Hessian diagonal, adding its phases to the timings; with its last
/// argument true it solves with the previous factorization (a chord step; only asked when
/// `chordCapable`, i.e. ABF++ with AbfOptions::chordSteps).
template <typename SolveStep>
AbfResult runAbfNewton(const segment::Mesh& mesh, const AbfOptions& options, const char* stage, bool chordCapable,
                       SolveStep&& solveStep);

/// Final bookkeeping: constraint residual maxima, angles and φ (moved out of the system: large).
void finishAbfResult(AbfSystem&& system, AbfResult& result);

}  // namespace unfurl::flatten::detail

#include "abf_newton.inl"
