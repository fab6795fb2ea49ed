#pragma once
// Isometric improvement of a flip-free parameterization. Every iterate stays flip-free (a
// flip-preventing line search, Smith & Schaefer 2015) and the energy never increases.
//
// Notation: J_T is the 2×2 Jacobian of the affine map from face T (laid out isometrically in its
// own 2D frame) to its uv triangle, σ1 ≥ σ2 > 0 its singular values, A_T the 3D area. Energies are
// measured per unit 3D area (Σ_T A_T e(J_T) / Σ_T A_T), are ≥ 0 and are 0 exactly for an isometry:
//  - SymmetricDirichlet (default): e = ‖J‖² + ‖J⁻¹‖² − 4 = Σ (σ_i − 1/σ_i)². It grows without
//    bound as a triangle collapses, so it bounds the L∞ stretch (Sander's Γ = 1/σ2) as well as the
//    L2 stretch. Minimized with the constant quadratic proxy of Kovalsky et al. 2016 ("AQP", the
//    first-order form): the step d solves 2 K d = −∇E, K_ij = Σ_T A_T g_i · g_j the cotangent
//    Laplacian (the Hessian of the Dirichlet part Σ A ‖J‖²), the same as in SLIM but with the
//    rest-pose weights, so K is factored once (CHOLMOD) and each iteration is one solve with two
//    right-hand sides.
//  - Arap: e = ‖J − R‖², R the rotation closest to J, minimized by local/global iterations (Liu,
//    Zhang, Xu, Gotsman, Gortler 2008): local step R_T in closed form, global step the uv
//    minimizing Σ A_T ‖J_T − R_T‖² (K U = B, the same constant K). Cheaper per unit of progress,
//    but ARAP's energy stays finite as a triangle collapses, so it may create almost-degenerate
//    triangles (huge L∞ stretch) on strongly curved meshes.
//
// Line search: from the current uv U along d (ARAP: d = U* − U), the largest flip-free step
// t_max (each face's signed area is a quadratic in t: its smallest positive root), then
// t = min(1, flipStepFraction × t_max), multiplied by backtrackFactor until the Armijo condition
// E(U + t d) ≤ E(U) + armijoConstant · t · ∇E·d holds.
//
// Gauge: one vertex (the first corner of face 0) keeps its initial position; the energy fixes
// rotation and scale (the result is not area-normalized: use normalizeUvMap when needed).
//
// Soft point constraints (e.g. a segment's overlap held to its neighbour's layout): each adds
// w |Σ_k b_k u_k − target|² / A_total to the energy (b: barycentrics of a point in a face). The
// proxy matrix becomes K + C (C = Σ w b bᵀ, the constraints' exact Hessian; refactored per
// iteration when the symmetric Dirichlet exponent p ≠ 1 rescales K; that scale is floored at 1e-4,
// where e^p is so flat that p = 1 or ARAP converge much faster), and no vertex is pinned: the
// constraints fix the gauge.

#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <vector>

#include "unfurl/core/math.hpp"
#include "unfurl/core/progress.hpp"
#include "unfurl/segment/mesh.hpp"

namespace unfurl::flatten {

enum class IsometricEnergy { SymmetricDirichlet, Arap };

/// A soft constraint: the point with barycentrics `bary` in `face` (corner order) should map to
/// `uv`; its energy term is weight · |residual|² / (total 3D area). A weight of w · a, with a the
/// 3D area the point stands for, makes w the penalty per unit area (1/voxel²).
struct PointConstraint {
  std::uint32_t face = 0;
  std::array<double, 3> bary{};
  Vec2d uv;
  double weight = 1.0;
};

struct IsometricOptions {
  IsometricEnergy energy = IsometricEnergy::SymmetricDirichlet;
  /// SymmetricDirichlet only: each face's energy is raised to this power p (≥ 1) before summing,
  /// Σ A e^p / Σ A. Larger p weighs the most distorted faces more, towards minimizing the L∞
  /// stretch: p = 1 gives the lowest L2 stretch on strongly curved meshes but may raise L∞ above
  /// ABF++'s on nearly developable ones; p = 3 lowered both on every test mesh (see the issue).
  double exponent = 3.0;
  int maxIterations = 50;                 ///< local/global iterations at most
  double relativeEnergyTolerance = 1e-9;  ///< converged when (E_prev − E) / E_prev is below this
  /// Converged when E^(1/p) (p = exponent; 1 for Arap) is below this.
  double absoluteEnergyTolerance = 1e-14;
  /// SymmetricDirichlet only: momentum θ of the accelerated iteration (Kovalsky, Galun, Lipman
  /// 2016): each step starts from U_k + θ (U_k − U_{k−1}) (θ cut by the flip bound) and is kept
  /// only if it lowers E below E(U_k); otherwise it is redone without momentum. 0 disables it.
  double momentum = 0.0;
  /// Fraction of the largest flip-free step taken as the first trial step (Smith & Schaefer: 0.8).
  double flipStepFraction = 0.8;
  double armijoConstant = 1e-4;  ///< sufficient decrease: E(t) ≤ E(0) + c t ∇E·d
  double backtrackFactor = 0.5;  ///< step multiplier per backtracking step
  int maxBacktracks = 40;        ///< the line search gives up after this many (the run stops)
  /// Faces whose 3D area is below this fraction of the mean face area are degenerate (refused).
  double degenerateAreaFraction = 1e-12;
  /// Soft point constraints (see above); empty: none, one vertex pinned instead.
  std::vector<PointConstraint> constraints;
  /// Called after every iteration with its number (1-based) and the accepted uv (flip-free).
  std::function<void(int iteration, const std::vector<Vec2d>& uv)> onIteration;
  Progress progress;
};

struct IsometricResult {
  std::vector<Vec2d> uv;                     ///< per vertex (unreferenced vertices keep their initial uv)
  int iterations = 0;                        ///< iterations that moved the map (accepted line-search steps)
  double initialEnergy = 0.0, energy = 0.0;  ///< E (the chosen energy, per unit 3D area), before / after
  /// The constraints' part of `energy` (Σ w |residual|² / A_total) and their RMS residual
  /// (uv units, weighted by w) at the result; 0 without constraints.
  double constraintEnergy = 0.0, constraintRms = 0.0;
  /// True when the relative (or absolute) energy tolerance was met; false when maxIterations
  /// ran out or the line search stalled (lineSearchStalled).
  bool converged = false;
  bool lineSearchStalled = false;
  std::vector<double> energyHistory;  ///< E after each accepted iteration
  /// Iterations whose first trial step was cut by the flip bound (t_max · fraction < 1), and the
  /// total number of backtracking halvings.
  std::size_t flipLimitedSteps = 0, backtracks = 0;
  std::size_t momentumRestarts = 0;  ///< iterations redone without momentum
  double minSignedArea = 0.0;        ///< smallest signed uv face area of the result (> 0)
  double seconds = 0.0, factorSeconds = 0.0, solveSeconds = 0.0;
};

/// Improves `initialUv` (one per vertex, flip-free: every face's signed uv area > 0, e.g. from
/// flatten() or lscm()). \pre one connected component.
/// \throw InvalidInputError for a uv size mismatch, non-finite positions or uv, degenerate 3D
///        faces, a flipped/degenerate initial uv face (naming the first one), or a constraint with
///        a face out of range, non-finite values or a negative weight (naming it); TopologyError if
///        the faces are not connected; SolverError if the factorization fails; CancelledError.
IsometricResult flattenIsometric(const segment::Mesh& mesh, const std::vector<Vec2d>& initialUv,
                                 const IsometricOptions& options = {});

}  // namespace unfurl::flatten
