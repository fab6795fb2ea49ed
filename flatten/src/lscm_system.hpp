#pragma once
// Internal: the assembled LSCM system shared by the pinned solve (lscm.cpp) and the spectral
// solve (lscm_spectral.cpp). See the top of lscm.cpp for the energy and its Hermitian form.

#include <Eigen/Dense>
#include <Eigen/SparseCore>
#include <array>
#include <complex>
#include <cstdint>
#include <limits>
#include <vector>

#include "flatten_topology.hpp"
#include "sparse_cholesky.hpp"
#include "unfurl/core/math.hpp"
#include "unfurl/core/progress.hpp"
#include "unfurl/flatten/lscm.hpp"
#include "unfurl/segment/mesh.hpp"

namespace unfurl::flatten::detail {

constexpr std::uint32_t kNoVertex = std::numeric_limits<std::uint32_t>::max();

/// The off-diagonal entries of the real part of K_T: w[k] = K_T[u_i, u_j] for the edge (i, j)
/// opposite corner k. The diagonal is −(sum of the row's off-diagonal entries).
struct FaceWeights {
  double w[3];
};

/// Vertex → incident face corners (face·3 + corner), in increasing face order.
struct Incidence {
  std::vector<std::uint32_t> offsets;  // n + 1
  std::vector<std::uint32_t> corners;  // 3F
};

/// \throw InvalidInputError for out-of-range or unreferenced vertices.
Incidence buildIncidence(const segment::Mesh& mesh);

/// The Hermitian normal equations H U = F of the free vertices.
struct LscmSystem {
  Eigen::SparseMatrix<std::complex<double>> lower;  // H, lower triangle (row ≥ column), diagonal first per column
  Eigen::VectorXcd rhs;                             // F = Mᴴ b
  double bb = 0.0;                                  // bᴴ b = x_pᵀ K_pp x_p
  Eigen::MatrixXcd pinColumns;                      // H_fp: H[free k, pin s] (freeCount × 2)
  Eigen::Matrix2cd pinBlock;                        // H_pp: H[pin s, pin t]
  std::vector<std::uint32_t> freeIndex;             // vertex → index among the free vertices (kNoVertex for pins)
  std::size_t freeCount = 0;
};

/// Assembles H with `pins` eliminated at `pinUv`; pins {kNoVertex, kNoVertex} leave every vertex
/// free (H is then the whole singular form, F = 0). Bit-identical for any thread count.
LscmSystem assembleLscm(const segment::Mesh& mesh, const Incidence& inc, const std::vector<FaceWeights>& weights,
                        const std::array<std::uint32_t, 2>& pins, const std::array<Vec2d, 2>& pinUv,
                        const Progress& progress);

/// LSCM's pinned solves on one factorization (lscm_pinned.cpp): the system with the `base` pair
/// eliminated is assembled and factored once; solve() gives the pinned map of any pair on it (the
/// base pair's directly, another pair's as a constrained solve: two more right-hand sides). Each
/// pair's pins[0] is placed at (0, 0) and pins[1] at (d, 0), d their 3D distance.
/// Not thread-safe, except as solveAll() and solveFree() say.
class PinnedLscm {
public:
  /// Assembles the system (reporting "lscm: assembling" progress up to 0.25). \throw CancelledError.
  PinnedLscm(const segment::Mesh& mesh, const Incidence& inc, const std::vector<FaceWeights>& weights,
             const std::array<std::uint32_t, 2>& base, const Progress& progress);
  /// Analyzes and factors it; before any solve. \throw SolverError if the factorization fails.
  void factor(const Progress& progress);
  /// uv, pins, energy and solveSeconds of the pair's map. \throw SolverError if it is not finite.
  LscmResult solve(const std::array<std::uint32_t, 2>& pins);
  /// The same for several pairs, with one back-substitution for all of them (a right-hand side
  /// per free pin, the coupling and the base pair's map; what an earlier call solved is kept).
  /// Each result's solveSeconds includes an equal share of the shared back-substitution.
  /// After solveShared() it changes nothing shared: calls may then run concurrently (and with
  /// solveFree()).
  std::vector<LscmResult> solveAll(const std::vector<std::array<std::uint32_t, 2>>& pairs) {
    return solveAll(pairs, false);
  }
  /// The base pair's map and the coupling, in one back-substitution (if not solved yet).
  void solveShared();

  const std::array<std::uint32_t, 2>& basePins() const noexcept { return m_base; }
  const LscmSystem& system() const noexcept { return m_system; }
  /// H_ff⁻¹ b (b over the free vertices); thread-safe. \throw SolverError if it is not finite.
  Eigen::VectorXcd solveFree(const Eigen::VectorXcd& b) const;
  /// Z = H_ff⁻¹ H_fp (free vertices × the base pins), computed on first use.
  const Eigen::MatrixXcd& coupling();
  double assemblySeconds() const noexcept { return m_assemblySeconds; }
  double factorSeconds() const noexcept { return m_factorSeconds; }  ///< analysis + factorization

private:
  std::vector<LscmResult> solveAll(const std::vector<std::array<std::uint32_t, 2>>& pairs, bool withCoupling);
  /// Every vertex's uv: the free vertices' from `free`, the base pair's from `baseUv`.
  std::vector<Vec2d> fullMap(const Eigen::VectorXcd& free, const std::array<Vec2d, 2>& baseUv) const;
  LscmResult placeBase() const;
  LscmResult placePair(const std::array<std::uint32_t, 2>& pins, const Eigen::MatrixXcd& w) const;

  const segment::Mesh& m_mesh;
  std::array<std::uint32_t, 2> m_base;
  std::array<Vec2d, 2> m_baseUv;
  LscmSystem m_system;
  SparseCholesky m_cholesky;
  Eigen::MatrixXcd m_coupling;
  Eigen::VectorXcd m_baseSolution;  // H_ff⁻¹ F: the base pair's map over the free vertices
  double m_assemblySeconds = 0.0, m_factorSeconds = 0.0;
};

/// What the spectral iteration needs of the mesh alone (computed while the system is factored):
/// the boundary mass B and the faces' residual coefficients of the conformal energy.
struct SpectralSetup {
  std::vector<double> mass;  ///< B_ii: half the 3D length of the boundary edges at vertex i
  double totalMass = 0.0;
  std::vector<std::array<std::complex<double>, 2>> residuals;  ///< per face (lscm_spectral.cpp)
};
/// \throw TopologyError if the mesh has no boundary edge.
SpectralSetup prepareSpectral(const segment::Mesh& mesh, const std::vector<BoundaryLoop>& loops);

/// Spectral conformal parameterization (see lscm_spectral.cpp): the map with the lowest conformal
/// energy for a unit boundary mass, placed with `reference[0]` at the origin and `reference[1]` on
/// the +x axis, scaled so that its area equals the 3D area. Fills uv, pins (= reference), energy,
/// spectral and the timings; pinStrategy = Spectral, converged = spectral.converged.
/// \throw SolverError if the iterate is not finite; CancelledError.
/// The reference pair is `pinned`'s base pair, whose factorization the iteration uses.
LscmResult solveSpectral(const segment::Mesh& mesh, const SpectralSetup& setup, PinnedLscm& pinned,
                         const LscmOptions& options, const Progress& progress);

}  // namespace unfurl::flatten::detail
