#pragma once
// Angle Based Flattening: ABF (Sheffer & de Sturler 2001) and ABF++ (Sheffer, Lévy, Mogilnitsky,
// Bogomyakov 2005). These solve for the corner angles only; positions come from the angle-based
// LSCM reconstruction (lscm.hpp), kept apart as in OpenABF.
//
// Unknowns: the 3 corner angles α of every face. Energy E(α) = Σ w (α − φ)², φ the optimal angles
// (3D angles scaled at interior vertices to sum to 2π), w = φ⁻² (optimal-angle weights) or 1.
// Constraints: triangle sums (π), interior vertex sums (2π), and the wheel/length condition at
// interior vertices, Σ log sin α_next − Σ log sin α_prev = 0. Lagrange-Newton iterations.

#include <vector>

#include "unfurl/core/progress.hpp"
#include "unfurl/segment/mesh.hpp"

namespace unfurl::flatten {

struct AbfOptions {
  int maxIterations = 30;            ///< Newton iterations at most
  double gradientTolerance = 1e-10;  ///< stop when ‖∇L‖∞ (all equations) is below this
  bool optimalAngleWeights = true;   ///< w = φ⁻² (ABF); false: w = 1
  double minAngle = 1e-5;            ///< angles are kept in [minAngle, π − minAngle] (radians)
  /// Newton steps use the Hessian diagonal 2w ∓ λ_wheel/sin²α kept ≥ hessianFloor × 2w (positive
  /// definite, robust, linear convergence). Once ‖∇L‖∞ < exactHessianBelow, the exact diagonal
  /// is tried first (quadratic convergence), kept only if it lowers the residual.
  double hessianFloor = 0.1;
  bool exactHessian = true;
  double exactHessianBelow = 1e-2;
  /// ABF++, in the exact-Hessian phase: first try a chord step — the new Newton system solved with
  /// the previous iteration's factorization (two back-substitutions instead of a factorization) —
  /// and keep it when it lowers ‖∇L‖∞ by at least the factor chordReduction; otherwise the step is
  /// taken back and the system factored afresh. Near the solution the reduced matrix barely
  /// changes (1 M-face sheet: ‖∇L‖∞ 5.8e-7 after the first iteration, 5.9e-14 after a fresh second
  /// one), so the chord steps cost one factorization less.
  bool chordSteps = true;
  double chordReduction = 0.1;
  Progress progress;
};

/// Where ABF/ABF++'s time went (seconds, summed over Newton iterations; the rest of
/// AbfResult::seconds is bookkeeping).
struct AbfPhaseSeconds {
  double setup = 0.0;             ///< topology, 3D and optimal angles, weights (once)
  double assembly = 0.0;          ///< the Newton systems (ABF++: the reduced SPD matrix and right-hand side)
  double analysis = 0.0;          ///< symbolic analysis and fill-reducing ordering (once per pattern)
  double factorization = 0.0;     ///< numeric factorizations
  double solve = 0.0;             ///< forward/back substitutions with the factors
  double backSubstitution = 0.0;  ///< ABF++: δα and δλ_tri from δλ2, face by face
  double evaluation = 0.0;        ///< residuals, Hessian diagonals, steps (and undone steps), energies
  /// Newton systems assembled and solved, rejected exact-Hessian and chord steps included:
  /// `iterations` or more.
  int systems = 0;
  int chordSystems = 0;  ///< of those, ABF++ chord steps solved with an earlier factorization

  AbfPhaseSeconds& operator+=(const AbfPhaseSeconds& o) {
    setup += o.setup, assembly += o.assembly, analysis += o.analysis, factorization += o.factorization;
    solve += o.solve, backSubstitution += o.backSubstitution, evaluation += o.evaluation, systems += o.systems;
    chordSystems += o.chordSystems;
    return *this;
  }
};

struct AbfResult {
  std::vector<double> angles;         ///< 3 per face (radians), in each face's corner order
  std::vector<double> optimalAngles;  ///< φ, 3 per face
  int iterations = 0;
  double gradientNorm = 0.0;  ///< ‖∇L‖∞ at the end
  double energy = 0.0;        ///< E(α) at the end (with the chosen weights)
  bool converged = false;
  std::vector<double> energyHistory;    ///< E after each iteration
  std::vector<double> gradientHistory;  ///< ‖∇L‖∞ after each iteration
  double seconds = 0.0;
  /// Time spent assembling the Newton systems and factoring/solving them (analysis, factorization
  /// and solves), summed over iterations.
  double assemblySeconds = 0.0, factorizationSeconds = 0.0;
  AbfPhaseSeconds phases;  ///< the finer split of `seconds`
  /// Largest violation of each constraint family at the end (radians / log-ratio).
  double maxTriangleResidual = 0.0, maxVertexResidual = 0.0, maxWheelResidual = 0.0;
};

/// ABF: Newton on the full KKT system (angles + all multipliers), sparse LU.
/// \pre a single disk-like component without degenerate faces. \throw SolverError on a singular system.
AbfResult solveAnglesAbf(const segment::Mesh& mesh, const AbfOptions& options = {});

/// ABF++: the same iterations with the Newton system reduced to the SPD system over the interior
/// vertex constraints (2 per interior vertex), factored with CHOLMOD; the symbolic analysis is
/// computed once and reused by every iteration.
AbfResult solveAnglesAbfPlusPlus(const segment::Mesh& mesh, const AbfOptions& options = {});

}  // namespace unfurl::flatten
