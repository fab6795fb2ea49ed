#pragma once
// One entry point for every flattening method: checks the topology, flattens each connected
// component, falls back to LSCM when an angle-based method does not converge, and normalizes the
// result (area-preserving scale, orientation, main axis horizontal).

#include <cstddef>
#include <limits>
#include <string>
#include <vector>

#include "unfurl/core/progress.hpp"
#include "unfurl/flatten/abf.hpp"
#include "unfurl/flatten/isometric.hpp"
#include "unfurl/flatten/lscm.hpp"
#include "unfurl/flatten/mass_spring.hpp"
#include "unfurl/flatten/slim.hpp"
#include "unfurl/flatten/uv_map.hpp"
#include "unfurl/segment/mesh.hpp"
#include "unfurl/segment/repair.hpp"

namespace unfurl::flatten {

enum class Method {
  Abf,          ///< angle based flattening, full KKT Newton system
  AbfPlusPlus,  ///< ABF with the reduced SPD system (the default)
  Lscm,         ///< least squares conformal maps
  Mm,           ///< the seed paper's material model: a mass-spring sheet unfurled and relaxed
  Isometric,    ///< a flip-free start, then SLIM iterations (symmetric Dirichlet; lowest stretch)
};

/// Method::Isometric's flip-free start.
enum class IsometricStart {
  /// Of tutte-cotan, tutte-uniform and lscm (tutte.hpp, lscm.hpp), the flip-free one with the
  /// lowest symmetric Dirichlet energy after its best uniform scale (ties: that order).
  Auto,
  Tutte,        ///< tutte-cotan, or tutte-uniform if it folds (rounding on extreme meshes)
  Lscm,         ///< free-boundary LSCM (its pins as LscmOptions says), rescaled
  AbfPlusPlus,  ///< ABF++ with its LSCM fallback (the earlier default; costs ABF++'s time)
};
/// "auto", "tutte", "lscm", "abfpp".
const char* isometricStartName(IsometricStart start) noexcept;

/// Method::Isometric's solver.
enum class IsometricSolver {
  /// Slim up to FlattenOptions::slimMaxFaces faces (default: every mesh), ConstantProxy above.
  /// SLIM factors its 2V × 2V system every SlimOptions::factorizationReuse iterations (measured on
  /// this 2-core machine, the bumpy scroll sheet: 100 k faces 1.5 s for the SLIM iterations,
  /// 1 M faces 34 s in all, converged, L2 1.0000172 against the constant proxy's 1.000020 after
  /// its 50 iterations); the constant proxy factors a V × V Laplacian once.
  Auto,
  Slim,           ///< slim.hpp with FlattenOptions::slim
  ConstantProxy,  ///< isometric.hpp with FlattenOptions::isometric (the earlier solver)
};
/// "auto", "slim", "constant-proxy".
const char* isometricSolverName(IsometricSolver solver) noexcept;

/// "abf", "abfpp", "lscm", "mm", "isometric".
const char* methodName(Method method) noexcept;
/// \throw InvalidInputError for an unknown name (the message lists the valid ones).
Method methodFromName(const std::string& name);

struct FlattenOptions {
  Method method = Method::AbfPlusPlus;
  AbfOptions abf;                ///< for Abf and AbfPlusPlus (its progress is ignored; use `progress`)
  LscmOptions lscm;              ///< pins for Lscm and for the angle-based reconstruction (one component only)
  MassSpringOptions massSpring;  ///< for Mm (its progress is ignored; use `progress`)
  IsometricStart isometricStart = IsometricStart::Auto;
  IsometricSolver isometricSolver = IsometricSolver::Auto;
  /// IsometricSolver::Auto: SLIM up to this many faces per component, the constant proxy above.
  std::size_t slimMaxFaces = std::numeric_limits<std::size_t>::max();
  SlimOptions slim;            ///< for Isometric with the Slim solver (its progress is ignored)
  IsometricOptions isometric;  ///< for Isometric with the ConstantProxy solver (its progress is ignored)
  /// If ABF/ABF++ does not converge (or its solver fails), flatten with LSCM instead and say so
  /// in the result. An unconverged map that is already flip-free is kept (converged = false,
  /// with a note), since it is still better than LSCM's.
  bool fallbackToLscm = true;
  /// Inconsistently oriented faces are reoriented on a copy (majority kept) instead of refused.
  bool orientConsistently = true;
  NormalizeOptions normalize;
  double componentGap = 10.0;  ///< gap between packed components (UV units = voxels)
  /// Holes (every boundary loop but the longest) are filled with a virtual fan while flattening,
  /// so they cannot overlap the rest of the map; the fill is dropped from the result.
  bool fillHoles = true;
  /// Refuse components whose longest boundary loop L is too short for their area A:
  /// L²/(4πA) below this means a nearly closed surface (a pinhole) that cannot flatten sensibly.
  /// (A disk has 1, a hemisphere 0.5, a scroll segment ≈ 1.4.)
  double minBoundaryRatio = 0.01;
  /// Repair the topology first instead of refusing it (segment/repair.hpp: drop unusable and
  /// non-manifold faces, split non-manifold vertices, orient, cut Möbius-like, closed, nearly
  /// closed and higher-genus components open); every piece is flattened as its own chart. The
  /// result then maps the repaired mesh (FlattenResult::repair.mesh), not the input.
  bool repair = false;
  /// Options of the repair (its minBoundaryRatio is raised to this struct's minBoundaryRatio).
  segment::RepairOptions repairOptions;
  /// Threads of the BLAS behind CHOLMOD's factorizations and solves (OpenBLAS, MKL or BLIS, found
  /// at run time), set around each CHOLMOD call and restored after it, so an embedding
  /// application's own setting is kept. N > 0: exactly N; 1 also keeps CHOLMOD's own OpenMP loops
  /// (SuiteSparse built with OpenMP, as Debian's) on the calling thread. 0 (automatic): 1, the
  /// measured best (blas_threads.cpp: ABF++ at 1 M faces 18.4 s against 20.6 s with the BLAS's own
  /// 2 threads, 4.6 s of system time against 12.5); it never follows --threads, so --threads does
  /// not change the map.
  /// −1: leave the BLAS's own count (its environment variable or default; the behaviour before
  /// this option). Ignored with a BLAS whose threads cannot be set (the reference BLAS, ATLAS).
  /// A count reproduces its map to the bit; different counts differ by the BLAS's rounding only
  /// (OpenBLAS's threaded kernels sum in another order: tests/flatten/blas_threads_test.cpp).
  int blasThreads = 0;
  Progress progress;
};

struct FlattenResult {
  UvMap map;                            ///< one uv per vertex of the input (unreferenced vertices: (0, 0))
  Method method = Method::AbfPlusPlus;  ///< requested
  /// The method that actually produced the map: differs after a fallback, and for isometric when
  /// it was skipped (its start had flips: the start's method is reported).
  Method usedMethod = Method::AbfPlusPlus;
  /// True when usedMethod is not the requested method (a fallback to LSCM, a skipped isometric).
  bool fellBack = false;
  std::string fallbackReason;
  /// Isometric: the method of the map it started from and why it was chosen (isometricStart names
  /// the start exactly): abfpp (IsometricStart::AbfPlusPlus), lscm (an LSCM candidate, or ABF++
  /// falling back), Method::Isometric for a Tutte start; otherwise equal to usedMethod and empty.
  Method startMethod = Method::AbfPlusPlus;
  std::string startReason;
  bool converged = true;  ///< the method's own convergence (LSCM: false only for an unconverged spectral map)
  /// Newton iterations (ABF/ABF++, + isometric iterations; MM: relax iterations; LSCM: spectral
  /// inverse-iteration steps), summed
  int iterations = 0;
  double gradientNorm = 0.0;  ///< largest final ‖∇L‖∞ over components
  double energy = 0.0;        ///< ABF energy or LSCM conformal energy, summed over components
  std::size_t components = 1;
  std::size_t reorientedFaces = 0;
  /// When faces were reoriented: all faces as flattened (measure and write the map with these);
  /// empty otherwise.
  std::vector<segment::Face> orientedFaces;
  double seconds = 0.0, angleSeconds = 0.0, reconstructionSeconds = 0.0;
  /// Summed over components: ABF/ABF++'s split of angleSeconds (AbfResult::phases), and the
  /// assembly, factorization (with its symbolic analysis) and solves of the LSCM solve in
  /// reconstructionSeconds (ABF/ABF++'s reconstruction from the angles, LSCM's or a fallback's).
  AbfPhaseSeconds abfPhases;
  double reconstructionAssemblySeconds = 0.0, reconstructionFactorSeconds = 0.0, reconstructionSolveSeconds = 0.0;
  /// The BLAS behind CHOLMOD ("openblas-pthreads", "openblas-openmp", "openblas-serial", "mkl",
  /// "blis", "atlas" or "unknown") and the largest thread count its calls ran with (0: no CHOLMOD
  /// call, or a BLAS whose threads cannot be set).
  std::string blasLibrary;
  int blasThreads = 0;
  std::vector<double> energyHistory;  ///< ABF/ABF++ energy per iteration (first component)
  std::vector<std::string> notes;     ///< human-readable remarks (reorientation, packing, repairs...)
  /// What ran, per component joined by ",": Isometric's start ("tutte-cotan", "tutte-uniform",
  /// "lscm", "abfpp"), solver ("slim", "slim+newton" when projected Newton steps finished SLIM's
  /// tail, "constant-proxy") and how it stopped (slimStopName; for the
  /// constant proxy "converged", "stalled" or "max-iterations");
  /// LSCM's pin choice (lscmPinsName of the kept pair) when free-boundary LSCM ran (Method::Lscm, a
  /// fallback, or an lscm start). Empty when not applicable.
  std::string isometricStart, isometricSolver, isometricStop, lscmPins;
  /// Numeric factorizations of the isometric solver, summed over components (SLIM: one per
  /// SlimOptions::factorizationReuse iterations; the constant proxy: 1); 0 when it did not run.
  int isometricFactorizations = 0;
  /// Of the isometric solver's iterations, those that took a projected Newton step (SlimResult::
  /// newtonIterations), summed over components; 0 when none ran.
  int isometricNewtonSteps = 0;
  /// The spectral LSCM solve when one ran (LscmPins::Spectral, or Best's spectral candidate), over
  /// components: converged if every one did, iterations and seconds summed, eigenvalue and change
  /// the largest. An unconverged one also adds a note; when its map was kept (Method::Lscm),
  /// `converged` is false too.
  LscmSpectralSolve lscmSpectral;
  /// options.repair: what the repair changed (every change with counts and indices) and the
  /// repaired mesh, whose vertices map.uv follows (measure and write the map with it).
  bool repaired = false;
  segment::RepairResult repair;
};

/// \throw TopologyError for closed, non-manifold, non-orientable or higher-genus input (naming
/// the counts) unless options.repair; InvalidInputError for empty input or degenerate faces; CancelledError.
FlattenResult flatten(const segment::Mesh& mesh, const FlattenOptions& options = {});

}  // namespace unfurl::flatten
