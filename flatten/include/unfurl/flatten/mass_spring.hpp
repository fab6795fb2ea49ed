#pragma once
// Physics-based flattening with a mass-spring cloth, in the three stages of Volume Cartographer's
// cloth model (unfurl, collide, expand/relax), simulated by our own solver (no physics engine).
//
// Model: one particle per vertex, mass = 1/3 of the areas of its faces; a spring on every edge
// (rest length = 3D length) and, optionally, a bending/shear spring across every interior edge
// between the two opposite corners (rest length = their 3D distance). The spring energy is
// E = Σ_s ½ k_s (|x_i − x_j| − L_s)².
//
// Integrator: projective dynamics (Bouaziz et al. 2014; Liu et al. 2013 for mass-spring). Every
// time step minimizes ½/h² |x − y|²_M + E(x) (+ pin penalties), y = x + h v + h² g, by local-global
// iterations: the local step projects every spring onto its rest length (in parallel, one output
// per spring), the global step solves the constant SPD system (M/h² + Σ k_s A_sᵀA_s + w P) x = rhs
// with a sparse Cholesky factorization computed once per stage. It is unconditionally stable at
// large time steps and deterministic: every parallel loop writes separate outputs and every sum is
// taken in a fixed order, so 1 and N threads give bit-identical results.
//
// Stages:
//  1. unfurl: the two ends of the sheet's intrinsic main axis (boundary vertices near the two ends
//     of its longest geodesic, found with multi-source Dijkstra sweeps and kept only where the
//     boundary runs across the distance field, since for a rolled sheet the extremes of a 3D
//     principal axis are not the sheet's ends) are pinned as small patches and pulled apart
//     rigidly along the line through their centroids, to pullFactor × their geodesic distance;
//     no gravity. Each end patch also turns about its own direction until the sheet leaves it
//     along that line; the whole turns are chosen from the sheet's measured total turning
//     (≈ 3π for a roll of 1.5 turns), so the roll is unwound instead of tightened into a kink.
//  2. collide: a frictionless plane perpendicular to the smallest principal axis of the unfurled
//     points, just below all of them; gravity toward it; particles that would cross it are put
//     back on it and lose their normal velocity (tangential velocity is kept). No pins.
//  3. expand/relax: the points are projected into the plane (2D from here on), nothing is pinned,
//     and the spring energy is minimized by the same local-global iterations with a proximal term
//     (a quasi-static time step), which makes every iteration non-increasing in E, until the
//     relative decrease falls below a tolerance or an iteration cap.
//  4. untangle (final pass, reported): faces still folded (signed area <= 0) are re-embedded
//     locally — the folded faces grown by a few vertex rings, every inner vertex moved to the
//     average of its neighbours with the region's rim fixed (Tutte's convex-combination map), the
//     rings doubled while folds remain. Mesh boundary vertices stay fixed.

#include <cstddef>
#include <vector>

#include "unfurl/core/math.hpp"
#include "unfurl/core/progress.hpp"
#include "unfurl/segment/mesh.hpp"

namespace unfurl::flatten {

struct MassSpringOptions {
  // Springs.
  double edgeStiffness = 1.0;  ///< k of the edge springs (energy units per length²)
  bool bendingSprings = true;  ///< add the springs across interior edges (resist folding, keep shear)
  double bendStiffness = 0.5;  ///< k of the bending/shear springs

  // Time integration (all stages). Masses are the 1/3-area masses divided by their mean (only
  // their ratios shape the result), so the defaults do not depend on the mesh's scale.
  double timeStep = 100.0;        ///< h; large steps are fine (implicit, stable): near quasi-static
  double damping = 0.1;           ///< velocity kept per step: v ← (1 − damping) v
  int localGlobalIterations = 4;  ///< local-global iterations per time step (stages 1 and 2)

  // Stage 1: unfurl.
  bool unfurl = true;     ///< false: skip the stage (start from the 3D shape as it is)
  int unfurlSteps = 150;  ///< time steps of the stage
  /// Fraction of unfurlSteps over which the pinned ends move from their start to their target
  /// (linearly); the rest of the steps hold them at the target so the sheet settles.
  double unfurlRampFraction = 0.6;
  /// Boundary vertices whose geodesic distance from an end's seed set is at least
  /// (1 − endBand) × the largest such distance are pinned at the opposite end.
  double endBand = 0.1;
  /// Of those, only the vertices with a boundary edge running across the distance field
  /// (|Δdistance| < endTransverseRatio × its length) are pinned: the sheet's end, not its sides.
  double endTransverseRatio = 0.5;
  /// Each end is pinned as a patch: its vertices within pinDepth mean edge lengths of it.
  double pinDepth = 3.0;
  /// Target distance between the pinned ends' centroids = pullFactor × their geodesic distance
  /// (mean edge-graph distance). Slightly above 1 so the sheet is pulled taut: the graph distance
  /// between the end sets underestimates the sheet's length a little, and any slack left in a
  /// rolled sheet settles into in-plane folds. Stages 2 and 3 release the stretch.
  double pullFactor = 1.03;
  double pinWeight = 1.0e3;  ///< penalty weight of pinned vertices, relative to edgeStiffness

  // Stage 2: collide.
  int collideSteps = 60;    ///< time steps at most
  double gravity = 1.0e-5;  ///< acceleration toward the plane (mean edge lengths per time²)
  /// The stage ends early once every particle is within collideTolerance × the mean edge length
  /// of the plane.
  double collideTolerance = 1.0e-3;

  // Stage 3: expand/relax (in plane).
  int relaxIterations = 2000;  ///< iteration cap
  /// Stop when (E_prev − E) / E_prev falls below this (or E itself below relaxAbsoluteEnergy).
  double relaxTolerance = 1.0e-6;
  /// Absolute stop: E below this × Σ k_s L_s² (the energy is then zero to rounding).
  double relaxAbsoluteEnergy = 1.0e-24;
  /// Proximal time step of the relax iterations (quasi-static; relative to timeStep). Larger is
  /// faster, smaller is more damped; any value keeps E non-increasing.
  double relaxTimeStep = 10.0;

  // Stage 4: untangle.
  bool untangle = true;       ///< false: leave folds as the relax stage ends (still counted)
  int untangleRings = 2;      ///< vertex rings grown around the folded faces in the first round
  int untangleMaxRounds = 6;  ///< rounds at most (the rings double each round)

  /// Faces with area below degenerateAreaRatio × the mean face area are refused.
  double degenerateAreaRatio = 1.0e-12;

  Progress progress;  ///< reported between time steps and iterations; cancel → CancelledError
};

/// Why the relax stage stopped.
enum class RelaxStop {
  NotRun,          ///< relaxIterations = 0 (or the start was already at zero energy: see converged)
  Tolerance,       ///< relative decrease below relaxTolerance
  AbsoluteEnergy,  ///< energy below relaxAbsoluteEnergy × Σ k L²
  Stalled,         ///< an iteration did not lower the energy (rounding at the minimum)
  IterationCap,    ///< relaxIterations reached: not converged
};
/// "not_run", "tolerance", "absolute_energy", "stalled", "iteration_cap".
const char* relaxStopName(RelaxStop stop) noexcept;

struct MassSpringResult {
  std::vector<Vec2d> uv;  ///< per vertex, in the plane's 2D coordinates (3D units), orientation kept
  int unfurlSteps = 0, collideSteps = 0, relaxIterations = 0;  ///< steps each stage ran
  double unfurlSeconds = 0.0, collideSeconds = 0.0, relaxSeconds = 0.0;
  std::size_t springs = 0, bendingSprings = 0;  ///< bendingSprings is included in springs
  std::size_t pinnedVertices = 0;               ///< pinned in the unfurl stage (both end patches)
  /// Turning (radians) of the sheet about its ends' direction between the ends before unfurling
  /// (≈ 3π for a roll of 1.5 turns); the unfurl stage takes it to 0.
  double unfurlTurning = 0.0;
  double energyAfterUnfurl = 0.0;   ///< spring energy (3D) at the end of stage 1
  double energyAfterCollide = 0.0;  ///< spring energy of the in-plane projection after stage 2
  double energy = 0.0;              ///< final spring energy (2D)
  /// RMS over edge springs of (|uv_i − uv_j| − L) / L at the end; maxEdgeError the largest |·|.
  double residual = 0.0, maxEdgeError = 0.0;
  bool converged = false;                   ///< relax stopped on its tolerance, not on its iteration cap
  RelaxStop relaxStop = RelaxStop::NotRun;  ///< why the relax stage stopped
  /// Stage 2 ended with every particle within collideTolerance of the plane (not on the step cap).
  bool collideSettled = false;
  std::size_t flippedAfterCollide = 0;     ///< folded faces of the plane projection (the relax start)
  std::size_t flippedAfterRelax = 0;       ///< folded faces when the relax stage ended (before untangling)
  int untangleRounds = 0;                  ///< re-embeddings the untangle pass ran (0: nothing folded)
  std::size_t untangledVertices = 0;       ///< vertices it moved, summed over rounds
  std::vector<double> relaxEnergyHistory;  ///< E before the first and after each relax iteration
  std::size_t flippedFaces = 0;            ///< faces with signed uv area <= 0 (folds) at the end
  bool mirrored = false;                   ///< u was negated so most of the area keeps the 3D orientation
  double seconds = 0.0;
};

/// Flattens a single connected, disk-like mesh (see flatten.hpp for topology checks).
/// \throw InvalidInputError for an empty mesh, non-finite or out-of-range data, degenerate faces,
///        unreferenced vertices or invalid options; SolverError if a factorization fails;
///        CancelledError when options.progress cancels.
MassSpringResult flattenMassSpring(const segment::Mesh& mesh, const MassSpringOptions& options = {});

}  // namespace unfurl::flatten
