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
// by grounding: U_r = 0 at r = the first reference vertex, and H_ff (H without r's row and column)
// is factored once. For U with B-mean 0, B U is orthogonal to 1, so H Y = B U is consistent and
// its solution with Y_r = 0 solves the grounded rows: each step is one back-substitution with
// H_ff, then the removal of Y's B-mean (the deflation against 1) and a B-normalization. H_ff is
// itself singular on a developable mesh (its isometry, zero at r, has zero energy) and nearly so on
// a near-developable one, so it is factored as H_ff + σ B with σ = 1e-13 · trace(H_ff) / trace(B):
// enough to keep the factorization positive definite (the near-null direction then has a
// Rayleigh quotient of ≈ 1e-13 of the diagonal's, far above rounding), and far below the
// eigenvalues that matter (λ₁ ≈ 1.9e-10 on a 250 k-face scroll sheet, in its units; a shift of
// 1e-8 · trace / trace(B), being ≫ λ₁ there, made the steps' contraction (λ₁ + σ) / (λ₂ + σ) ≈ 1 and
// the iteration stall there for hundreds of steps). The error shrinks by (λ₁ + σ) / (λ₂ + σ) per
// step: on a developable mesh λ₁ = 0 and one step converges.
//
// The start and the stop. The start is the pinned LSCM map with the two reference vertices as pins
// (one back-substitution, H_ff g = e_b): defined by the geometry alone, so the iteration is
// independent of vertex order and rigid motions up to rounding, and already close to the
// eigenvector (a start projected on the vertices' main axes needed over 100 steps on the 250 k-face
// sheet; this one needs about 7). The stop rule is the relative change of the Rayleigh quotient
// λ = E(U) / Uᴴ B U (LscmOptions::spectralTolerance within spectralMaxIterations), with E computed
// from face residuals (FaceResiduals): Uᴴ H U = E_D − A cancels to ≈ 1e-10 of its terms on such a
// sheet and would leave λ about 5 digits, the residuals keep about 11. A change within the
// residuals' own rounding bound counts as none.
//
// The placement: the map is translated and rotated so that the reference pair (Farthest3d's: the
// boundary's 3D diameter) lies at (0, 0) and on the +x axis, like the pinned maps, and scaled so
// that its (absolute) area equals the 3D area. The energy reported is that of the placed map.
//
// Cost (this machine, 2 threads; bench/flatten_quality_bench.cpp): one analysis + factorization of
// the grounded form, about that of a pinned solve, plus `iterations` back-substitutions and energy
// evaluations. The 250 k-face scroll sheet: 7 steps, flatten() 1.50 s against 0.96-1.13 s for one
// pin pair; Best 3.93 s with the spectral candidate, 3.06 s without (1.28x). The shared disk meshes
// take 2-25 steps (developable ones 2).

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

/// The energy's rounding level relative to the sum of |terms| that make it (FaceResiduals::energy):
/// a few ε per operation, accumulated over the faces (typically ~ε √F, here bounded generously).
constexpr double kRoundingLevel = 1e-14;
/// σ / (trace(H_ff) / trace(B)): the shift that keeps H_ff + σ B positive definite when H_ff is
/// singular (a developable mesh: its isometry, zero at the ground vertex, has zero energy).
constexpr double kShift = 1e-13;

double secondsSince(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

/// B_ii: half the 3D length of the boundary edges (directed edges without a twin) at each vertex.
std::vector<double> boundaryMass(const segment::Mesh& mesh) {
  std::vector<std::uint64_t> directed;
  directed.reserve(3 * mesh.faces.size());
  for (const auto& t : mesh.faces) {
    for (int k = 0; k < 3; ++k) directed.push_back((std::uint64_t(t[k]) << 32) | t[(k + 1) % 3]);
  }
  std::sort(directed.begin(), directed.end());
  std::vector<double> mass(mesh.vertexCount(), 0.0);
  for (const std::uint64_t e : directed) {
    const std::uint64_t twin = (e << 32) | (e >> 32);
    if (std::binary_search(directed.begin(), directed.end(), twin)) continue;
    const std::uint32_t a = std::uint32_t(e >> 32), b = std::uint32_t(e & 0xffffffffu);
    const double half = 0.5 * norm(mesh.positions[b] - mesh.positions[a]);
    mass[a] += half;
    mass[b] += half;
  }
  return mass;
}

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
/// lscm.cpp; c_f0 = −c_f1 − c_f2). Unlike Uᴴ H U = E_D − A, whose terms are as large as the
/// Dirichlet energy, this has no cancellation: a near-isometry's energy (≈ 1e-10 E_D on a fine
/// scroll sheet) keeps its digits.
struct FaceResiduals {
  std::vector<std::array<Complex, 2>> c;

  explicit FaceResiduals(const segment::Mesh& mesh) : c(mesh.faceCount()) {
    for (std::size_t f = 0; f < mesh.faceCount(); ++f) {
      const auto& face = mesh.faces[f];
      const Vec3d e1 = mesh.positions[face[1]] - mesh.positions[face[0]];
      const Vec3d e2 = mesh.positions[face[2]] - mesh.positions[face[0]];
      const double l = norm(e1), x = dot(e2, e1) / l, y = norm(cross(e1, e2)) / l;
      const double scale = 1.0 / std::sqrt(4.0 * l * y);  // 1 / √(8 A); lscm() rejected degenerate faces
      c[f] = {Complex(-x, -y) * scale, Complex(l, 0.0) * scale};
    }
  }
  /// E(u) and a bound of its rounding: 1e-14 Σ_f 2 |r_f| (|c_f1 d_1| + |c_f2 d_2|) (≈ 50 ε per term).
  std::pair<double, double> energy(const segment::Mesh& mesh, const Eigen::VectorXcd& u) const {
    double total = 0.0, rounding = 0.0;
    for (std::size_t f = 0; f < c.size(); ++f) {
      const auto& face = mesh.faces[f];
      const Complex u0 = u[face[0]], d1 = u[face[1]] - u0, d2 = u[face[2]] - u0;
      const Complex a = c[f][0] * d1, b = c[f][1] * d2;
      const Complex r = a + b;
      total += std::norm(r);
      rounding += 2.0 * std::abs(r) * (std::abs(a) + std::abs(b));
    }
    return {total, kRoundingLevel * rounding};
  }
};

}  // namespace

LscmResult solveSpectral(const segment::Mesh& mesh, const Incidence& inc, const std::vector<FaceWeights>& weights,
                         const std::array<std::uint32_t, 2>& reference, const LscmOptions& options,
                         const Progress& progress) {
  const Clock::time_point start = Clock::now();
  LscmResult result;
  result.pins = reference;
  result.pinStrategy = LscmPins::Spectral;
  result.spectral.ran = true;
  const std::size_t n = mesh.vertexCount();

  Clock::time_point t = Clock::now();
  // Grounded at reference[0] (U_r = 0 removes the translations exactly): H_ff, all other vertices.
  const std::uint32_t ground = reference[0];
  LscmSystem sys = assembleLscm(mesh, inc, weights, {ground, kNoVertex}, {Vec2d{0.0, 0.0}, Vec2d{0.0, 0.0}}, progress);
  const std::vector<double> mass = boundaryMass(mesh);
  double totalMass = 0.0;
  for (const double b : mass) totalMass += b;
  if (!(totalMass > 0.0)) throw TopologyError("lscm: the mesh is closed (no boundary edge); cut it open first");
  Eigen::SparseMatrix<Complex>& h = sys.lower;
  const int* outer = h.outerIndexPtr();
  Complex* values = h.valuePtr();
  const std::size_t nf = sys.freeCount;
  double trace = 0.0;
  for (std::size_t k = 0; k < nf; ++k) trace += values[outer[k]].real();
  const double sigma = kShift * trace / totalMass;
  std::vector<double> diagonal(nf), freeMass(nf);
  for (std::size_t v = 0; v < n; ++v) {
    if (sys.freeIndex[v] != kNoVertex) freeMass[sys.freeIndex[v]] = mass[v];
  }
  for (std::size_t k = 0; k < nf; ++k) {
    diagonal[k] = values[outer[k]].real();
    values[outer[k]] = Complex(diagonal[k] + sigma * freeMass[k], 0.0);
  }
  result.assemblySeconds = secondsSince(t);

  progress.report(0.25, "lscm: analyzing");
  SparseCholesky cholesky;
  cholesky.analyze(h);
  progress.report(0.4, "lscm: factorizing");
  cholesky.factorize(h);
  result.factorSeconds = cholesky.analyzeSeconds() + cholesky.factorizeSeconds();
  for (std::size_t k = 0; k < nf; ++k) values[outer[k]] = Complex(diagonal[k], 0.0);  // H_ff itself again
  const auto scatter = [&](const Eigen::VectorXcd& y, Eigen::VectorXcd& full) {
    full.resize(Eigen::Index(n));
    for (std::size_t v = 0; v < n; ++v) {
      full[Eigen::Index(v)] = sys.freeIndex[v] == kNoVertex ? Complex(0.0) : y[sys.freeIndex[v]];
    }
  };
  const FaceResiduals residuals(mesh);

  progress.report(0.5, "lscm: solving");
  t = Clock::now();
  // The start: the pinned LSCM map with the reference pair as pins (a at 0 by the grounding, b at
  // its 3D distance d): H_ff g = e_b is that map up to the factor d / g_b (one back-substitution).
  Eigen::VectorXcd u, w = Eigen::VectorXcd::Zero(Eigen::Index(nf));
  {
    w[sys.freeIndex[reference[1]]] = 1.0;
    scatter(cholesky.solve(w), u);
    const Complex gb = u[reference[1]];
    if (!u.allFinite() || !(std::abs(gb) > 0.0)) {
      throw SolverError("lscm: the spectral start is not finite (degenerate input)");
    }
    u *= norm(mesh.positions[reference[1]] - mesh.positions[reference[0]]) / gb;
  }
  deflateAndNormalize(mass, totalMass, u);
  double lambda = residuals.energy(mesh, u).first;  // uᴴ B u = 1
  const int maxIterations = std::max(1, options.spectralMaxIterations);
  for (int k = 1; k <= maxIterations; ++k) {
    progress.check();
    // B U has no component along 1 (U's B-mean is 0), so H Y = B U is consistent and its solution
    // with Y_r = 0 solves the grounded rows.
    for (std::size_t v = 0; v < n; ++v) {
      if (sys.freeIndex[v] != kNoVertex) w[sys.freeIndex[v]] = mass[v] * u[Eigen::Index(v)];
    }
    scatter(cholesky.solve(w), u);
    if (!u.allFinite()) throw SolverError("lscm: the spectral iterate is not finite (degenerate input)");
    deflateAndNormalize(mass, totalMass, u);
    const auto [next, rounding] = residuals.energy(mesh, u);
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
  result.solveSeconds = secondsSince(t);
  result.spectral.seconds = secondsSince(start);
  result.seconds = result.spectral.seconds;
  return result;
}

}  // namespace unfurl::flatten::detail
