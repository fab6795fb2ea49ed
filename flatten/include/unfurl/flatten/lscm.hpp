#pragma once
// Least Squares Conformal Maps (Lévy, Petitjean, Ray, Maillot 2002) with a free boundary and two
// pinned vertices, solved as a sparse least-squares problem (normal equations, CHOLMOD); or without
// pins as the spectral conformal parameterization (Mullen, Tong, Alliez, Desbrun 2008), the
// smallest non-trivial generalized eigenvector of the same energy. Also the angle-based variant
// that reconstructs positions from target corner angles (ABF/ABF++).

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "unfurl/core/math.hpp"
#include "unfurl/core/progress.hpp"
#include "unfurl/segment/mesh.hpp"

namespace unfurl::flatten {

/// How lscm() picks its two pins when none are given. All pairs lie on the longest boundary loop
/// and are defined by the geometry alone (invariant to rigid motions and vertex order up to exact
/// ties); (a, b) is the loop's 3D diameter (see lscm_pins.cpp).
enum class LscmPins {
  /// Solve for every pin candidate below (and the spectral map, LscmOptions::bestTriesSpectral),
  /// keep the flip-free map with the lowest L2 stretch.
  Best,
  Farthest3d,       ///< (a, b): the two boundary vertices farthest apart in 3D
  Geodesic,         ///< the farthest boundary pair along the surface (two Dijkstra sweeps from a)
  ArcHalfway,       ///< a and the vertex half the boundary length away along the loop
  ArcHalfwayOther,  ///< b and the vertex half the boundary length away along the loop
  CountHalfway,     ///< a and the vertex half the loop's vertex count away (libigl's rule)
  /// Pairs across the loop from further anchors: the loop vertices at 1/8, 2/8 and 3/8 of the
  /// boundary length from a, each with its CountHalfway partner (anchors + half the vertex count)
  /// and its ArcHalfway partner.
  Rotated,
  /// No pins: the spectral conformal map (Mullen et al. 2008; see lscm_spectral.cpp): minimizes
  /// the conformal energy subject to a unit boundary mass (boundary-length lumped) and
  /// orthogonality to the translations, by inverse iteration on the pinned factorization. The map is
  /// then placed with a at (0, 0) and b on the +x axis (result pins = (a, b)) and scaled so that its
  /// area equals the 3D area.
  Spectral,
  Given,  ///< LscmOptions::pins (reported only)
};
/// "best", "farthest-3d", "geodesic", "arc-halfway", "arc-halfway-other", "count-halfway", "rotated",
/// "spectral", "given".
const char* lscmPinsName(LscmPins pins) noexcept;
/// The LscmPins of a name of lscmPinsName() ("given" excluded). \throw InvalidInputError naming the
/// accepted names.
LscmPins lscmPinsFromName(const std::string& name);

struct LscmOptions {
  /// Two vertices pinned at (0, 0) and (d, 0), d = their 3D distance. When unset, `pinChoice`
  /// picks them.
  std::optional<std::array<std::uint32_t, 2>> pins;
  /// lscm(): Best solves once per distinct candidate pair (all on one factorization, the first
  /// pair's: each further pair costs two back-substitutions and its L2) and keeps the
  /// flip-free map with the lowest Sander L2 stretch (the lowest L2 of all if every one folds; a
  /// later candidate wins only when lower by more than a relative 1e-9, so near-ties go to the
  /// earlier one). lscmFromAngles() treats Best and Spectral as Farthest3d (one solve).
  LscmPins pinChoice = LscmPins::Best;
  /// Best on a mesh with more faces than this solves only the first three pin candidates
  /// (Farthest3d, Geodesic, ArcHalfway) and the spectral map: each further candidate costs ≈ 0.45 s
  /// at 1 M faces on this machine (the factorization ≈ 3.4 s; Best 6.8 s with three pairs, 10.5 s
  /// with all eleven, the same map on the scroll sheet).
  std::size_t bestAllCandidatesMaxFaces = 50000;
  /// Best also solves the spectral map, as its last candidate (so near-ties go to a pin pair); an
  /// unconverged spectral map is listed but never kept. Its cost is `iterations`
  /// back-substitutions on the pin pairs' factorization (see lscm_spectral.cpp).
  bool bestTriesSpectral = true;
  /// Spectral: the inverse iteration stops once the Rayleigh quotient λ changes by at most
  /// spectralTolerance · λ from one iteration to the next (a change within the rounding bound of
  /// the energy, computed from face residuals, counts as none; see lscm_spectral.cpp) ...
  double spectralTolerance = 1e-12;
  /// ... within at most this many iterations (each one back-substitution); otherwise the result
  /// says converged = false.
  int spectralMaxIterations = 300;
  Progress progress;
};

/// One solved candidate of LscmPins::Best (or the single one of another choice).
struct LscmCandidate {
  LscmPins strategy = LscmPins::Farthest3d;
  std::array<std::uint32_t, 2> pins{0, 0};  ///< Spectral: the pair that placed the map
  double l2 = 0.0;                          ///< Sander L2 stretch of its map (area-normalized)
  std::size_t flips = 0;                    ///< faces with non-positive signed uv area
  double energy = 0.0;                      ///< conformal energy
  /// Spectral only: the inverse iteration's solves and whether it converged (pin pairs: 0, true).
  int iterations = 0;
  bool converged = true;
};

/// What the spectral solve did (LscmPins::Spectral, or Best's spectral candidate).
struct LscmSpectralSolve {
  bool ran = false;
  bool converged = false;   ///< the stop rule of LscmOptions::spectralTolerance held within the cap
  int iterations = 0;       ///< inverse-iteration steps (one back-substitution each)
  double eigenvalue = 0.0;  ///< λ of H U = λ B U (B: boundary-length mass; units 1 / length)
  double change = 0.0;      ///< the last |Δλ| / λ
  double seconds = 0.0;     ///< assembly, factorization and iterations
};

struct LscmResult {
  std::vector<Vec2d> uv;                        ///< per vertex, not yet normalized (see uv_map.hpp)
  std::array<std::uint32_t, 2> pins{0, 0};      ///< the pinned pair (Spectral: the pair that placed the map)
  LscmPins pinStrategy = LscmPins::Farthest3d;  ///< the candidate that was kept (Given for user pins)
  std::vector<LscmCandidate> candidates;        ///< lscm(): every candidate solved, in order
  /// False only when the kept map is the spectral one and its iteration did not converge.
  bool converged = true;
  LscmSpectralSolve spectral;  ///< spectral.ran when the spectral map was solved (kept or not)
  double energy = 0.0;         ///< conformal energy Σ_T A_T |∇v − R90 ∇u|² / 2 at the solution
  double seconds = 0.0;
  double assemblySeconds = 0.0, factorSeconds = 0.0, solveSeconds = 0.0;
};

/// \pre mesh is a single connected disk-like component without degenerate faces (flatten() checks).
/// \throw TopologyError if the mesh has no boundary; InvalidInputError for bad pins;
///        SolverError if the factorization fails.
LscmResult lscm(const segment::Mesh& mesh, const LscmOptions& options = {});

/// Positions from corner angles: each triangle (v0, v1, v2) with angles (a0, a1, a2) contributes
/// the residual p2 − p0 − (sin a1 / sin a2) R(a0) (p1 − p0); least squares with two pins.
/// `angles` holds 3 per face, in the face's corner order.
LscmResult lscmFromAngles(const segment::Mesh& mesh, const std::vector<double>& angles,
                          const LscmOptions& options = {});

/// The conformal energy of a given map computed per triangle (independently of the solver's
/// assembled matrix): used to cross-check the solver.
double conformalEnergy(const segment::Mesh& mesh, const std::vector<Vec2d>& uv);

}  // namespace unfurl::flatten
