#pragma once
// Least Squares Conformal Maps (Lévy, Petitjean, Ray, Maillot 2002) with a free boundary and two
// pinned vertices, solved as a sparse least-squares problem (normal equations, CHOLMOD). Also the
// angle-based variant that reconstructs positions from target corner angles (ABF/ABF++).

#include <array>
#include <cstdint>
#include <optional>
#include <vector>

#include "unfurl/core/math.hpp"
#include "unfurl/core/progress.hpp"
#include "unfurl/segment/mesh.hpp"

namespace unfurl::flatten {

struct LscmOptions {
  /// Two vertices pinned at (0, 0) and (d, 0), d = their 3D distance. Default: the farthest pair
  /// of boundary vertices (by 3D distance, found with a two-sweep search).
  std::optional<std::array<std::uint32_t, 2>> pins;
  Progress progress;
};

struct LscmResult {
  std::vector<Vec2d> uv;  ///< per vertex, not yet normalized (see uv_map.hpp)
  std::array<std::uint32_t, 2> pins{0, 0};
  double energy = 0.0;  ///< conformal energy Σ_T A_T |∇v − R90 ∇u|² / 2 at the solution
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
