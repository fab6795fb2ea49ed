#pragma once
// Scalable Locally Injective Mappings (Rabinovich, Poranne, Panozzo, Sorkine-Hornung 2017) for the
// symmetric Dirichlet energy: a flip-free map is improved by reweighted local/global iterations.
//
// Notation as in isometric.hpp: J_T the 2×2 Jacobian of face T's map (from its isometric 2D
// layout to uv), σ1 ≥ σ2 > 0 its singular values, A_T its 3D area. The energy is the symmetric
// Dirichlet excess per unit 3D area
//     E = Σ_T A_T (‖J_T‖² + ‖J_T⁻¹‖² − 4) / Σ_T A_T = Σ_T A_T Σ_i (σ_i − 1/σ_i)² / Σ_T A_T  (≥ 0),
// 0 exactly for an isometry.
//
// One iteration:
//  - local step (per face, in parallel): SVD J = U Σ Vᵀ, closest rotation R = U Vᵀ and the weight
//    W = U diag(w1, w2) Uᵀ with w_i² = (∂e/∂σ_i) / (2 (σ_i − 1)) = (σ_i + 1)(σ_i² + 1) / σ_i³
//    (e = σ² + σ⁻² per singular value; the closed form has no singularity at σ = 1). The proxy
//    Σ A ‖W (J − R)‖² then has the true energy's gradient at the current map.
//  - global step: the uv minimizing the proxy, a sparse SPD system K U = b (2 unknowns per vertex,
//    coupled by W) on a fixed pattern: analyzed once, refactored numerically (CHOLMOD) every
//    `factorizationReuse` iterations; the step is d = −K⁻¹ (K U − b), the proxy's minimizer minus
//    U. Between refactorizations K U − b is still the current gradient (up to the factor 2) while
//    K⁻¹ is the kept one: a descent direction preconditioned by weights a few iterations old.
//    Measured (the shared disk meshes, the scroll sheets): reuse 4 reaches SLIM's energy and L2 to
//    ~1e-6 with the same or a few more iterations, at 1/4 of the factorizations (lion head 2.4 →
//    0.9 s, three peaks 0.49 → 0.18 s, the 1 M-face sheet's iterations ≈ 64 → 16 s); never refactoring
//    stalls on strongly curved meshes. One vertex keeps its position (the translation gauge).
//  - line search along d = U* − U: the largest step keeping every triangle's signed area positive
//    (per face a quadratic in t: its smallest positive root) times `flipStepFraction`, capped at
//    1, then backtracking by `backtrackFactor` until the Armijo condition on the true energy
//    E(U + t d) ≤ E(U) + armijoConstant · t · ∇E·d holds. So every iterate is flip-free and
//    lowers E.
//
// Projected Newton in the tail: SLIM's steps make fast progress from a poor start but slow to a
// crawl near the minimum on strongly curved meshes (igl's camel: 500 iterations from E 0.222 to
// 0.0894, still falling). Once E_SD's mean relative decrease over the window falls below
// newtonSwitchTolerance, each iteration instead solves H d = −∇E, H = Σ_T A_T Bᵀ P(∇²f_T) B on the
// same pattern (B: ∂J/∂uv of the face; P: the 4 × 4 Hessian of f = ‖J‖² (1 + det⁻²) with its
// negative eigenvalues set to 0, so H is semidefinite and d a descent direction), damped by
// newtonRegularization, with the same flip-free line search; a factorization serves
// factorizationReuse iterations, as SLIM's do. The pinned vertex (the translation gauge) has only
// a few faces, which alone would resist a Newton step that moves the rest of the map against it, so
// the step is the whole system's, the pin's 2 × 2 Schur complement included, shifted to keep the pin
// in place (a translation). Every iterate stays flip-free and lowers E.
//
// Stopping rule: after an accepted step, converged when the full symmetric Dirichlet energy
// E_SD = E + 4 (mean ‖J‖² + ‖J⁻¹‖², the energy SLIM papers and libigl report, ≥ 4) fell by less
// than relativeEnergyTolerance relatively per iteration, on average over the last
// relativeEnergyWindow iterations: (E_{k−w} − E_k) / (E_{k−w} + 4) < w · tolerance (E_{k−w} the
// initial energy when k = w); or when E < absoluteEnergyTolerance (also checked before the first
// step). Relative to E_SD rather than to the excess E: nearly developable meshes (E ~ 1e-5) would
// otherwise iterate for nothing. Over a window: one short (backtracked) step alone does not end a
// run whose energy still falls. `converged` is true exactly when one of those held (or the proxy
// step was no descent direction: a stationary point up to
// rounding); `stop` says which rule ended the run.
//
// Determinism: per-face work is independent, sums are reduced over fixed chunks in chunk order and
// the matrix is accumulated face by face in face order: bit-identical results for any thread count.

#include <cstddef>
#include <functional>
#include <vector>

#include "unfurl/core/math.hpp"
#include "unfurl/core/progress.hpp"
#include "unfurl/segment/mesh.hpp"

namespace unfurl::flatten {

struct SlimOptions {
  int maxIterations = 500;  ///< local/global iterations at most
  /// Converged when E_SD fell by less than this relatively per iteration over the last
  /// relativeEnergyWindow iterations (see the stopping rule above).
  double relativeEnergyTolerance = 1e-7;
  int relativeEnergyWindow = 3;            ///< iterations the relative decrease is averaged over (≥ 1)
  double absoluteEnergyTolerance = 1e-14;  ///< converged when E (the excess, ≥ 0) is below this
  /// Iterations one factorization of the global step's matrix serves (≥ 1). 1: SLIM as published
  /// (refactored every iteration); k > 1: refactored every k-th iteration, the iterations between
  /// step along −K⁻¹ ∇E with the kept factorization (see above): a back-substitution instead of a
  /// factorization for a little less progress per iteration.
  int factorizationReuse = 4;
  /// Projected Newton in SLIM's slow tail: once E_SD's mean relative decrease over the window
  /// falls below this (but not below relativeEnergyTolerance), every further iteration takes a
  /// projected Newton step instead (see above). 0: SLIM steps only.
  double newtonSwitchTolerance = 1e-4;
  /// The Newton system's damping: this × the mean of its diagonal is added to the diagonal (the
  /// per-face projected Hessians sum to a matrix that is only semidefinite along the rotation).
  /// Multiplied by 1000 and retried, up to 3 times, if the factorization still fails.
  double newtonRegularization = 1e-8;
  double flipStepFraction = 0.9;  ///< first trial step = min(1, this × largest flip-free step)
  double armijoConstant = 1e-4;   ///< sufficient decrease: E(t) ≤ E(0) + c t ∇E·d
  double backtrackFactor = 0.5;   ///< step multiplier per backtracking step
  int maxBacktracks = 50;         ///< the line search gives up after this many (stop = LineSearchStalled)
  /// Faces whose 3D area is below this fraction of the mean face area are degenerate (refused).
  double degenerateAreaFraction = 1e-12;
  /// Called after every accepted iteration with its number (1-based) and the map (flip-free).
  std::function<void(int iteration, const std::vector<Vec2d>& uv)> onIteration;
  Progress progress;
};

enum class SlimStop {
  RelativeEnergy,     ///< E_SD's mean relative decrease over the window < relativeEnergyTolerance (converged)
  AbsoluteEnergy,     ///< E < absoluteEnergyTolerance (converged)
  Stationary,         ///< the proxy step is not a descent direction (converged up to rounding)
  MaxIterations,      ///< not converged
  LineSearchStalled,  ///< no step satisfied the Armijo condition (not converged)
};
/// "relative-energy", "absolute-energy", "stationary", "max-iterations", "line-search-stalled".
const char* slimStopName(SlimStop stop) noexcept;

struct SlimResult {
  std::vector<Vec2d> uv;                     ///< per vertex (unreferenced vertices keep their initial uv)
  int iterations = 0;                        ///< accepted iterations
  double initialEnergy = 0.0, energy = 0.0;  ///< E before / after
  std::vector<double> energyHistory;         ///< E after each accepted iteration
  bool converged = false;                    ///< stop is RelativeEnergy, AbsoluteEnergy or Stationary
  SlimStop stop = SlimStop::MaxIterations;
  std::size_t flipLimitedSteps = 0;  ///< iterations whose first trial step was cut by the flip bound
  std::size_t backtracks = 0;        ///< backtracking steps, summed
  int factorizations = 0;            ///< numeric factorizations of the global step's or Newton matrix
  int newtonIterations = 0;          ///< accepted iterations that took a projected Newton step
  double minSignedArea = 0.0;        ///< smallest signed uv face area of the result (> 0)
  double seconds = 0.0, localSeconds = 0.0, factorSeconds = 0.0, solveSeconds = 0.0, lineSearchSeconds = 0.0;
};

/// Improves `initialUv` (one per vertex, flip-free) by SLIM iterations. \pre one connected component.
/// \throw InvalidInputError for a uv size mismatch, invalid options, non-finite positions or uv,
///        degenerate 3D faces or a flipped initial face (naming it); TopologyError if the faces are
///        not connected; SolverError if a factorization fails; CancelledError.
SlimResult flattenSlim(const segment::Mesh& mesh, const std::vector<Vec2d>& initialUv, const SlimOptions& options = {});

/// E (the symmetric Dirichlet excess per unit 3D area, above) of a map; +inf if any face has a
/// non-positive signed uv area. With `optimalScale`, the factor s minimizing E(s · uv)
/// (s⁴ = Σ A ‖J⁻¹‖² / Σ A ‖J‖²) is stored there and E is that of the scaled map.
double symmetricDirichletEnergy(const segment::Mesh& mesh, const std::vector<Vec2d>& uv,
                                double* optimalScale = nullptr);

}  // namespace unfurl::flatten
