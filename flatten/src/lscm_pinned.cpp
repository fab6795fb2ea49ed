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

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>
#include <vector>

#include "lscm_system.hpp"
#include "sparse_cholesky.hpp"
#include "unfurl/core/error.hpp"

namespace unfurl::flatten::detail {
namespace {

using Clock = std::chrono::steady_clock;
using Complex = std::complex<double>;

double secondsSince(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

/// Uᴴ H U for H given by its lower triangle, summed by fixed blocks of columns in parallel and the
/// blocks' sums in order: the same bits for any thread count.
double hermitianForm(const Eigen::SparseMatrix<Complex>& lower, const Eigen::VectorXcd& x) {
  constexpr Eigen::Index kBlock = 4096;
  const int* outer = lower.outerIndexPtr();
  const int* inner = lower.innerIndexPtr();
  const Complex* values = lower.valuePtr();
  const Eigen::Index columns = lower.cols(), blocks = (columns + kBlock - 1) / kBlock;
  std::vector<double> partial(std::size_t(blocks), 0.0);
  tbb::parallel_for(tbb::blocked_range<Eigen::Index>(0, blocks, 1), [&](const tbb::blocked_range<Eigen::Index>& r) {
    for (Eigen::Index block = r.begin(); block != r.end(); ++block) {
      double total = 0.0;
      for (Eigen::Index c = block * kBlock; c < std::min(columns, (block + 1) * kBlock); ++c) {
        const Complex xc = x[c];
        double column = 0.0;
        for (int p = outer[c]; p < outer[c + 1]; ++p) {
          const double term = std::real(std::conj(x[inner[p]]) * values[p] * xc);
          column += inner[p] == c ? term : 2.0 * term;
        }
        total += column;
      }
      partial[std::size_t(block)] = total;
    }
  });
  double total = 0.0;
  for (const double t : partial) total += t;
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
}

void PinnedLscm::factor(const Progress& progress) {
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

void PinnedLscm::solveShared() {
  if (m_baseSolution.size() > 0 && m_coupling.size() > 0) return;
  solveAll({m_base}, true);
}

std::vector<LscmResult> PinnedLscm::solveAll(const std::vector<std::array<std::uint32_t, 2>>& pairs,
                                             bool withCoupling) {
  const Clock::time_point t = Clock::now();
  const LscmSystem& sys = m_system;
  const Eigen::Index nf = Eigen::Index(sys.freeCount);
  // One back-substitution for every right-hand side not solved yet: the base pair's F, the
  // coupling H_fp and, per other pair, C_fᵀ (a unit column per pin that is free, else zero).
  const bool needBase = m_baseSolution.size() == 0, needCoupling = m_coupling.size() == 0;
  std::vector<std::size_t> others;
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    if (pairs[i] != m_base) others.push_back(i);
  }
  const bool needPairs = !others.empty() || withCoupling;
  const Eigen::Index columns =
      (needBase ? 1 : 0) + (needPairs && needCoupling ? 2 : 0) + 2 * Eigen::Index(others.size());
  std::vector<Eigen::MatrixXcd> w(pairs.size());
  if (columns > 0) {
    Eigen::MatrixXcd b = Eigen::MatrixXcd::Zero(nf, columns);
    Eigen::Index c = 0;
    if (needBase) b.col(c++) = sys.rhs;
    if (needPairs && needCoupling) {
      b.middleCols(c, 2) = sys.pinColumns;
      c += 2;
    }
    for (const std::size_t i : others) {
      for (int k = 0; k < 2; ++k, ++c) {
        if (const std::uint32_t f = sys.freeIndex[pairs[i][std::size_t(k)]]; f != kNoVertex) b(f, c) = 1.0;
      }
    }
    const Eigen::MatrixXcd x = m_cholesky.solve(b);
    requireFinite(x);
    c = 0;
    if (needBase) m_baseSolution = x.col(c++);
    if (needPairs && needCoupling) {
      m_coupling = x.middleCols(c, 2);
      c += 2;
    }
    for (const std::size_t i : others) {
      w[i] = x.middleCols(c, 2);
      c += 2;
    }
  }
  const double shared = secondsSince(t);
  std::vector<LscmResult> results;
  results.reserve(pairs.size());
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    const Clock::time_point own = Clock::now();
    results.push_back(pairs[i] == m_base ? placeBase() : placePair(pairs[i], w[i]));
    results.back().solveSeconds = secondsSince(own) + shared / double(pairs.size());
  }
  return results;
}

LscmResult PinnedLscm::solve(const std::array<std::uint32_t, 2>& pins) { return solveAll({pins}).front(); }

std::vector<Vec2d> PinnedLscm::fullMap(const Eigen::VectorXcd& free, const std::array<Vec2d, 2>& baseUv) const {
  std::vector<Vec2d> uv(m_mesh.vertexCount());
  for (std::size_t v = 0; v < uv.size(); ++v) {
    const std::uint32_t k = m_system.freeIndex[v];
    uv[v] = k == kNoVertex ? baseUv[v == m_base[0] ? 0 : 1] : Vec2d{free[k].real(), free[k].imag()};
  }
  return uv;
}

LscmResult PinnedLscm::placeBase() const {
  LscmResult r;
  r.pins = m_base;
  r.energy = pinnedEnergy(m_system, m_baseSolution);
  r.uv = fullMap(m_baseSolution, m_baseUv);
  return r;
}

LscmResult PinnedLscm::placePair(const std::array<std::uint32_t, 2>& pins, const Eigen::MatrixXcd& w) const {
  // Another pair on the same factorization (see the top of this file); w = H_ff⁻¹ C_fᵀ.
  const LscmSystem& sys = m_system;
  LscmResult r;
  r.pins = pins;
  const Eigen::MatrixXcd& z = m_coupling;
  const std::array<Vec2d, 2> uv = pinValues(m_mesh, pins);
  const auto baseSlot = [this](std::uint32_t v) { return v == m_base[0] ? 0 : 1; };
  Eigen::Matrix2cd cp = Eigen::Matrix2cd::Zero(), cfz = Eigen::Matrix2cd::Zero(), cfw = Eigen::Matrix2cd::Zero();
  for (int c = 0; c < 2; ++c) {
    const std::uint32_t k = sys.freeIndex[pins[c]];
    if (k == kNoVertex) {
      cp(c, baseSlot(pins[c])) = 1.0;
    } else {
      cfz.row(c) = z.row(k);
      cfw.row(c) = w.row(k);
    }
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
  r.uv = fullMap(y, {Vec2d{basePins[0].real(), basePins[0].imag()}, Vec2d{basePins[1].real(), basePins[1].imag()}});
  r.uv[pins[0]] = uv[0];  // exactly where the constraints put them
  r.uv[pins[1]] = uv[1];
  return r;
}

}  // namespace unfurl::flatten::detail
