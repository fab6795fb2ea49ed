// LSCM's pinned solves: one pin pair, or several candidate pairs on one factorization.
//
// The first pair is solved as LSCM always is: its two vertices eliminated, H_ff U_f = F
// factored and solved (lscm.cpp's top comment). Another pair (a, b) with values r = (0, d_ab) is
// the same quadratic Uᴴ H U minimized under the constraints U_a = r_0, U_b = r_1 — and H_ff's
// factorization already solves it exactly: with t = U_p the first pair's (now free) values and
// λ the constraints' multipliers, the stationarity and constraint equations
//     H_ff y + H_fp t + C_fᵀ λ = 0,   H_pf y + H_pp t + C_pᵀ λ = 0,   C_f y + C_p t = r
// (C the rows selecting a and b, split into their free and first-pair columns) give
// y = −Z t − W λ with Z = H_ff⁻¹ H_fp (two solves, shared by every pair) and W = H_ff⁻¹ C_fᵀ (two
// solves per pair), and a 4 × 4 system in (t, λ):
//     [ H_pp − H_pf Z    C_pᵀ − H_pf W ] [t]   [0]
//     [ C_p − C_f Z      −C_f W        ] [λ] = [r]
// nonsingular whenever the pair's own pinned system is (the minimizer is unique). So a pair costs
// two back-substitutions instead of an assembly, an analysis and a factorization: on the 1 M-face
// sheet 0.3 s instead of 3.4 s. The result equals the pair's own pinned solve up to rounding
// (tests/flatten/lscm_pins_test.cpp compares them).

#include <Eigen/Dense>
#include <chrono>
#include <cmath>
#include <string>

#include "lscm_system.hpp"
#include "sparse_cholesky.hpp"
#include "unfurl/core/error.hpp"

namespace unfurl::flatten::detail {
namespace {

using Clock = std::chrono::steady_clock;
using Complex = std::complex<double>;

double secondsSince(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

/// Uᴴ H U for H given by its lower triangle (sequential: the same sum whatever the threads).
double hermitianForm(const Eigen::SparseMatrix<Complex>& lower, const Eigen::VectorXcd& x) {
  double total = 0.0;
  const int* outer = lower.outerIndexPtr();
  const int* inner = lower.innerIndexPtr();
  const Complex* values = lower.valuePtr();
  for (Eigen::Index c = 0; c < lower.cols(); ++c) {
    const Complex xc = x[c];
    double column = 0.0;
    for (int p = outer[c]; p < outer[c + 1]; ++p) {
      const double term = std::real(std::conj(x[inner[p]]) * values[p] * xc);
      column += inner[p] == c ? term : 2.0 * term;
    }
    total += column;
  }
  return total;
}

/// Uᴴ H U − 2 Re(Fᴴ U) + bᴴ b, the energy of a pinned solve (rounding can leave it a hair below 0).
double pinnedEnergy(const LscmSystem& sys, const Eigen::VectorXcd& x) {
  return std::max(0.0, hermitianForm(sys.lower, x) - 2.0 * std::real(sys.rhs.dot(x)) + sys.bb);
}

void requireFinite(const Eigen::MatrixXcd& x) {
  if (!x.allFinite()) throw SolverError("lscm: the solution is not finite (degenerate or inconsistent input)");
}

/// The pins' values: pins[0] at the origin, pins[1] at (d, 0), d their 3D distance.
std::array<Vec2d, 2> pinValues(const segment::Mesh& mesh, const std::array<std::uint32_t, 2>& pins) {
  return {Vec2d{0.0, 0.0}, Vec2d{norm(mesh.positions[pins[1]] - mesh.positions[pins[0]]), 0.0}};
}

}  // namespace

PinnedLscm::PinnedLscm(const segment::Mesh& mesh, const Incidence& inc, const std::vector<FaceWeights>& weights,
                       const std::array<std::uint32_t, 2>& base, const Progress& progress)
    : m_mesh(mesh), m_base(base), m_baseUv(pinValues(mesh, base)) {
  const Clock::time_point t = Clock::now();
  m_system = assembleLscm(mesh, inc, weights, base, m_baseUv, progress);
  m_assemblySeconds = secondsSince(t);
  progress.report(0.25, "lscm: analyzing");
  m_cholesky.analyze(m_system.lower);
  progress.report(0.4, "lscm: factorizing");
  m_cholesky.factorize(m_system.lower);
  m_factorSeconds = m_cholesky.analyzeSeconds() + m_cholesky.factorizeSeconds();
}

Eigen::VectorXcd PinnedLscm::solveFree(const Eigen::VectorXcd& b) const {
  Eigen::VectorXcd x = m_cholesky.solve(b);
  requireFinite(x);
  return x;
}

const Eigen::MatrixXcd& PinnedLscm::coupling() {
  if (m_coupling.size() == 0) {
    m_coupling = m_cholesky.solve(Eigen::MatrixXcd(m_system.pinColumns));
    requireFinite(m_coupling);
  }
  return m_coupling;
}

LscmResult PinnedLscm::solve(const std::array<std::uint32_t, 2>& pins) {
  const Clock::time_point t = Clock::now();
  const LscmSystem& sys = m_system;
  const std::size_t n = m_mesh.vertexCount();
  LscmResult r;
  r.pins = pins;
  r.uv.resize(n);
  if (pins == m_base) {
    const Eigen::VectorXcd x = solveFree(sys.rhs);
    r.energy = pinnedEnergy(sys, x);
    for (std::size_t v = 0; v < n; ++v) {
      const std::uint32_t k = sys.freeIndex[v];
      r.uv[v] = k == kNoVertex ? m_baseUv[v == m_base[0] ? 0 : 1] : Vec2d{x[k].real(), x[k].imag()};
    }
    r.solveSeconds = secondsSince(t);
    return r;
  }
  // Another pair on the same factorization (see the top of this file).
  const Eigen::MatrixXcd& z = coupling();
  const std::array<Vec2d, 2> uv = pinValues(m_mesh, pins);
  const auto baseSlot = [this](std::uint32_t v) { return v == m_base[0] ? 0 : 1; };
  Eigen::MatrixXcd w = Eigen::MatrixXcd::Zero(Eigen::Index(sys.freeCount), 2);  // H_ff⁻¹ C_fᵀ
  Eigen::Matrix2cd cp = Eigen::Matrix2cd::Zero(), cfz = Eigen::Matrix2cd::Zero();
  bool anyFree = false;
  for (int c = 0; c < 2; ++c) {
    const std::uint32_t k = sys.freeIndex[pins[c]];
    if (k == kNoVertex) {
      cp(c, baseSlot(pins[c])) = 1.0;
    } else {
      w(k, c) = 1.0;
      cfz.row(c) = z.row(k);
      anyFree = true;
    }
  }
  if (anyFree) {
    w = m_cholesky.solve(w);
    requireFinite(w);
  }
  Eigen::Matrix2cd cfw = Eigen::Matrix2cd::Zero();
  for (int c = 0; c < 2; ++c) {
    const std::uint32_t k = sys.freeIndex[pins[c]];
    if (k != kNoVertex) cfw.row(c) = w.row(k);
  }
  Eigen::Matrix4cd kkt;
  kkt << sys.pinBlock - sys.pinColumns.adjoint() * z, cp.adjoint() - sys.pinColumns.adjoint() * w, cp - cfz, -cfw;
  Eigen::Vector4cd rhs = Eigen::Vector4cd::Zero();
  rhs(2) = Complex(uv[0].x, uv[0].y);
  rhs(3) = Complex(uv[1].x, uv[1].y);
  const Eigen::Vector4cd solution = kkt.fullPivLu().solve(rhs);
  const Eigen::Vector2cd basePins = solution.head<2>();
  const Eigen::VectorXcd y = -z * basePins - w * solution.tail<2>();
  requireFinite(y);
  // Uᴴ H U over the whole map (the constraints' values carry no energy of their own).
  r.energy = std::max(0.0, hermitianForm(sys.lower, y) + 2.0 * std::real(y.dot(sys.pinColumns * basePins)) +
                               std::real(basePins.dot(sys.pinBlock * basePins)));
  for (std::size_t v = 0; v < n; ++v) {
    const std::uint32_t k = sys.freeIndex[v];
    const Complex u = k == kNoVertex ? basePins[baseSlot(std::uint32_t(v))] : y[k];
    r.uv[v] = Vec2d{u.real(), u.imag()};
  }
  r.uv[pins[0]] = uv[0];  // exactly where the constraints put them
  r.uv[pins[1]] = uv[1];
  r.solveSeconds = secondsSince(t);
  return r;
}

}  // namespace unfurl::flatten::detail
