// Spectral conformal parameterization (Mullen, Tong, Alliez, Desbrun 2008, "Spectral Conformal
// Parameterization"): the free-boundary conformal map without pins.
//
// The problem. With H = L − i C the Hermitian form of the LSCM energy on all n vertices (see the top
// of lscm.cpp: E_C(U) = Uᴴ H U = E_D − A for U = u + i v, the real 2n × 2n form L_C written with
// half the unknowns), minimize E_C(U) subject to Uᴴ B U = 1 and U B-orthogonal to the constant
// vector 1 (the translations, the null space of H). B is the boundary mass: diagonal, B_ii = half
// the length of the boundary edges at vertex i (0 inside), so the constraint is a discretized
// ∮ |U|² ds = 1 whatever the boundary's sampling. The minimizer is the eigenvector of the smallest
// non-trivial eigenvalue of the generalized problem H U = λ B U. Every complex eigenvector U
// stands for the real eigenspace {U, iU} of L_C (any rotation of the map), so the rotation-null
// directions of the real form are handled by working with complex vectors; a mirrored map is not a
// complex multiple of U and has the energy E_D + A instead, so the minimizer is never mirrored
// (counter-clockwise faces get a positive signed UV area, as with pins).
//
// The solve: inverse iteration. H is singular (H 1 = 0), so the translations are removed exactly
// by grounding: U_r = 0 at r = the first reference vertex, and each step solves the grounded rows
// H_{-r} Y = B U (consistent: for U with B-mean 0, B U is orthogonal to 1), then removes Y's
// B-mean (the deflation against 1) and B-normalizes. H_{-r} is not factored itself: the pinned
// candidates' factorization of H_ff (both reference vertices r and b eliminated; PinnedLscm) solves
// it by bordering, Y_b = (w_b − hᴴ H_ff⁻¹ w_f) / s and Y_f = H_ff⁻¹ w_f − z Y_b, with h = H_fb,
// z = H_ff⁻¹ h and s = η − hᴴ z the Schur complement — which is the energy of the start g (the pinned
// map scaled to g_b = 1: H_{-r} g = s e_b), so it is computed from face residuals without
// cancellation. One back-substitution per step. A developable mesh has s = 0 to rounding: H_{-r} is
// singular, g its null direction, λ₁ = 0, and the iterate is g itself (converged at the first
// step); on a near-developable one Y is dominated by Y_b g, whose weight's rounding only moves the
// iterate along g. The error shrinks by λ₁ / λ₂ per step.
//
// The start and the stop. The start is the pinned LSCM map with the two reference vertices as pins
// (one back-substitution): defined by the geometry alone, so the iteration is
// independent of vertex order and rigid motions up to rounding, and already close to the
// eigenvector (a start projected on the vertices' main axes needed over 100 steps on the 250 k-face
// sheet; this one needs about 7). The stop rule is the relative change of the Rayleigh quotient
// λ = E(U) / Uᴴ B U (LscmOptions::spectralTolerance within spectralMaxIterations), with E computed
// from face residuals (residualEnergy): Uᴴ H U = E_D − A cancels to ≈ 1e-10 of its terms on such a
// sheet and would leave λ about 5 digits, the residuals keep about 11. A change within the
// residuals' own rounding bound counts as none.
//
// The placement: the map is translated and rotated so that the reference pair (Farthest3d's: the
// boundary's 3D diameter) lies at (0, 0) and on the +x axis, like the pinned maps, and scaled so
// that its (absolute) area equals the 3D area. The energy reported is that of the placed map.
//
// Cost: `iterations` back-substitutions and energy evaluations on the factorization the pinned
// candidates share (bench/flatten_quality_bench.cpp). The shared disk meshes take 2-25 steps
// (developable ones 2).

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <complex>
#include <string>
#include <vector>

#include "lscm_system.hpp"
#include "sparse_cholesky.hpp"
#include "unfurl/core/error.hpp"

namespace unfurl::flatten::detail {
namespace {

using Clock = std::chrono::steady_clock;
using Complex = std::complex<double>;

/// The energy's rounding level relative to the sum of |terms| that make it (residualEnergy):
/// a few ε per operation, accumulated over the faces (typically ~ε √F, here bounded generously).
constexpr double kRoundingLevel = 1e-14;

double secondsSince(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

/// Removes u's B-mean (the component along 1) and scales it to uᴴ B u = 1.
/// \throw SolverError if nothing is left.
void deflateAndNormalize(const std::vector<double>& mass, double totalMass, Eigen::VectorXcd& u) {
  Complex mean = 0.0;
  for (Eigen::Index i = 0; i < u.size(); ++i) mean += mass[std::size_t(i)] * u[i];
  mean /= totalMass;
  double norm2 = 0.0;
  for (Eigen::Index i = 0; i < u.size(); ++i) {
    u[i] -= mean;
    norm2 += mass[std::size_t(i)] * std::norm(u[i]);
  }
  if (!(norm2 > 0.0) || !std::isfinite(norm2)) {
    throw SolverError("lscm: the spectral iterate vanished on the boundary (degenerate input)");
  }
  u /= std::sqrt(norm2);
}

/// The conformal energy as a sum of face residuals, E(U) = Σ_f |c_f1 (U_1 − U_0) + c_f2 (U_2 − U_0)|²
/// with c_fk = W_k / √(8 A_f) (W_k the complex edge opposite corner k in the face's own frame, see
/// lscm.cpp; c_f0 = −c_f1 − c_f2; SpectralSetup::residuals). Unlike Uᴴ H U = E_D − A, whose terms
/// are as large as the Dirichlet energy, this has no cancellation: a near-isometry's energy (≈ 1e-10
/// E_D on a fine scroll sheet) keeps its digits. Returns E(u) and a bound of its rounding:
/// 1e-14 Σ_f 2 |r_f| (|c_f1 d_1| + |c_f2 d_2|) (≈ 50 ε per term). Summed by fixed blocks of faces in
/// parallel, the blocks' sums in order: the same bits for any thread count.
std::pair<double, double> residualEnergy(const segment::Mesh& mesh, const SpectralSetup& setup,
                                         const Eigen::VectorXcd& u) {
  constexpr std::size_t kBlock = 8192;
  const std::size_t faces = setup.residuals.size(), blocks = (faces + kBlock - 1) / kBlock;
  std::vector<std::pair<double, double>> partial(blocks, {0.0, 0.0});
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, blocks, 1), [&](const tbb::blocked_range<std::size_t>& r) {
    for (std::size_t block = r.begin(); block != r.end(); ++block) {
      double total = 0.0, rounding = 0.0;
      for (std::size_t f = block * kBlock; f < std::min(faces, (block + 1) * kBlock); ++f) {
        const auto& face = mesh.faces[f];
        const auto& c = setup.residuals[f];
        const Complex u0 = u[face[0]], d1 = u[face[1]] - u0, d2 = u[face[2]] - u0;
        const Complex a = c[0] * d1, b = c[1] * d2;
        const Complex res = a + b;
        total += std::norm(res);
        rounding += 2.0 * std::abs(res) * (std::abs(a) + std::abs(b));
      }
      partial[block] = {total, rounding};
    }
  });
  double total = 0.0, rounding = 0.0;
  for (const auto& [t, e] : partial) {
    total += t;
    rounding += e;
  }
  return {total, kRoundingLevel * rounding};
}

}  // namespace

SpectralSetup prepareSpectral(const segment::Mesh& mesh, const std::vector<BoundaryLoop>& loops) {
  SpectralSetup setup;
  setup.mass.assign(mesh.vertexCount(), 0.0);
  for (const BoundaryLoop& loop : loops) {
    const std::size_t count = loop.vertices.size();
    for (std::size_t k = 0; k < count; ++k) {
      const std::uint32_t a = loop.vertices[k], b = loop.vertices[(k + 1) % count];
      const double half = 0.5 * norm(mesh.positions[b] - mesh.positions[a]);
      setup.mass[a] += half;
      setup.mass[b] += half;
    }
  }
  for (const double b : setup.mass) setup.totalMass += b;
  if (!(setup.totalMass > 0.0)) throw TopologyError("lscm: the mesh is closed (no boundary edge); cut it open first");
  setup.residuals.resize(mesh.faceCount());
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, mesh.faceCount(), 4096),
                    [&](const tbb::blocked_range<std::size_t>& r) {
                      for (std::size_t f = r.begin(); f != r.end(); ++f) {
                        const auto& face = mesh.faces[f];
                        const Vec3d e1 = mesh.positions[face[1]] - mesh.positions[face[0]];
                        const Vec3d e2 = mesh.positions[face[2]] - mesh.positions[face[0]];
                        const double l = norm(e1), x = dot(e2, e1) / l, y = norm(cross(e1, e2)) / l;
                        // 1 / √(8 A); lscm() rejected degenerate faces.
                        const double scale = 1.0 / std::sqrt(4.0 * l * y);
                        setup.residuals[f] = {Complex(-x, -y) * scale, Complex(l, 0.0) * scale};
                      }
                    });
  return setup;
}

LscmResult solveSpectral(const segment::Mesh& mesh, const SpectralSetup& setup, PinnedLscm& pinned,
                         const LscmOptions& options, const Progress& progress) {
  const Clock::time_point start = Clock::now();
  const std::array<std::uint32_t, 2> reference = pinned.basePins();
  LscmResult result;
  result.pins = reference;
  result.pinStrategy = LscmPins::Spectral;
  result.spectral.ran = true;
  const std::size_t n = mesh.vertexCount();
  const std::vector<double>& mass = setup.mass;
  const double totalMass = setup.totalMass;
  const LscmSystem& sys = pinned.system();
  const std::size_t nf = sys.freeCount;
  progress.report(0.5, "lscm: solving");
  // The start: the pinned map of the reference pair, scaled to U_b = 1 (U_r = 0). It is also the
  // null-space direction of the grounded form's border: H_{-r} g = s e_b with s = E(g).
  Eigen::VectorXcd g = Eigen::VectorXcd::Zero(Eigen::Index(n)), u;
  {
    pinned.solveShared();  // the start and the coupling, used below
    const LscmResult start = pinned.solve(reference);
    const double d = norm(mesh.positions[reference[1]] - mesh.positions[reference[0]]);
    for (std::size_t v = 0; v < n; ++v) g[Eigen::Index(v)] = Complex(start.uv[v].x, start.uv[v].y) / d;
  }
  const auto [s, sRounding] = residualEnergy(mesh, setup, g);
  const bool developable = !(s > sRounding);
  const Eigen::VectorXcd zb = pinned.coupling().col(1);  // H_ff⁻¹ h, h = H_fb
  const Eigen::VectorXcd h = sys.pinColumns.col(1);
  const std::uint32_t b = reference[1];
  u = g;
  deflateAndNormalize(mass, totalMass, u);
  double lambda = residualEnergy(mesh, setup, u).first;  // uᴴ B u = 1
  const int maxIterations = std::max(1, options.spectralMaxIterations);
  Eigen::VectorXcd w = Eigen::VectorXcd::Zero(Eigen::Index(nf));
  for (int k = 1; k <= maxIterations; ++k) {
    progress.check();
    // B U has no component along 1 (U's B-mean is 0), so H Y = B U is consistent and its solution
    // with Y_r = 0 solves the grounded rows.
    if (developable) {
      u = g;  // H_{-r} is singular: its null direction is the map (λ = 0)
    } else {
      for (std::size_t v = 0; v < n; ++v) {
        if (sys.freeIndex[v] != kNoVertex) w[sys.freeIndex[v]] = mass[v] * u[Eigen::Index(v)];
      }
      const Eigen::VectorXcd a = pinned.solveFree(w);
      const Complex yb = (mass[b] * u[Eigen::Index(b)] - h.dot(a)) / s;
      for (std::size_t v = 0; v < n; ++v) {
        const std::uint32_t f = sys.freeIndex[v];
        u[Eigen::Index(v)] = f == kNoVertex ? (v == b ? yb : Complex(0.0)) : a[f] - zb[f] * yb;
      }
    }
    if (!u.allFinite()) throw SolverError("lscm: the spectral iterate is not finite (degenerate input)");
    deflateAndNormalize(mass, totalMass, u);
    const auto [next, rounding] = residualEnergy(mesh, setup, u);
    const double change = std::abs(next - lambda);
    lambda = next;
    result.spectral.iterations = k;
    result.spectral.change = change / std::max(std::abs(lambda), 1e-300);
    progress.report(0.5 + 0.5 * double(k) / double(maxIterations), "lscm: solving");
    if (change <= options.spectralTolerance * lambda + rounding) {
      result.spectral.converged = true;
      break;
    }
  }
  result.spectral.eigenvalue = std::max(0.0, lambda);
  result.converged = result.spectral.converged;

  // Placement: reference[0] at the origin, reference[1] on +x, area equal to the 3D area.
  const Complex origin = u[reference[0]], axis = u[reference[1]] - origin;
  const Complex rotation = std::abs(axis) > 0.0 ? std::conj(axis) / std::abs(axis) : Complex(1.0, 0.0);
  result.uv.resize(n);
  for (std::size_t v = 0; v < n; ++v) {
    const Complex z = (u[Eigen::Index(v)] - origin) * rotation;
    result.uv[v] = {z.real(), z.imag()};
  }
  double area2 = 0.0, area3 = 0.0;
  for (const auto& f : mesh.faces) {
    area2 += std::abs(cross(result.uv[f[1]] - result.uv[f[0]], result.uv[f[2]] - result.uv[f[0]]));
    area3 += norm(cross(mesh.positions[f[1]] - mesh.positions[f[0]], mesh.positions[f[2]] - mesh.positions[f[0]]));
  }
  if (!(area2 > 0.0) || !std::isfinite(area2)) throw SolverError("lscm: the spectral map has no area");
  const double scale = std::sqrt(area3 / area2);
  for (Vec2d& q : result.uv) q = q * scale;
  result.energy = scale * scale * result.spectral.eigenvalue;  // uᴴ B u = 1: uᴴ H u = λ
  result.solveSeconds = secondsSince(start);
  result.spectral.seconds = result.solveSeconds;
  result.seconds = result.spectral.seconds;
  return result;
}

}  // namespace unfurl::flatten::detail
