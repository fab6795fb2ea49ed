// ABF++: Newton steps of ABF with the KKT system reduced to the SPD system over the interior
// vertex constraints (Sheffer, Lévy, Mogilnitsky, Bogomyakov 2005, §3).
//
// With H the (diagonal) Hessian of the Lagrangian in α, J1 the triangle constraints and J2 the
// vertex constraints, eliminating δα and δλ_tri face by face gives
//     (Σ_f J2_f P_f J2_fᵀ) δλ2 = C2 + Σ_f J2_f (P_f r_f − d_f C_tri,f / S_f),
// with d = H⁻¹ on the face's corners, S_f = Σ d, P_f = diag(d) − d dᵀ / S_f and r = −∇_α L. Then
// δλ_tri,f = (C_tri,f + Σ d (r − q)) / S_f and δα = d (r − q − δλ_tri), q = J2ᵀ δλ2.

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <memory>

#include "abf_system.hpp"
#include "sparse_cholesky.hpp"
#include "unfurl/flatten/abf.hpp"

namespace unfurl::flatten {
namespace {

using detail::AbfSystem;
using detail::AbfTimings;

double secondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// One face's local piece: up to 6 λ2 rows (plan/wheel of its interior vertices), the 6×6 block
// M P Mᵀ and the right-hand side M (P r − d C_tri / S).
struct FaceBlock {
  std::array<std::int64_t, 6> rows;
  int count = 0;
  std::array<double, 36> a;
  std::array<double, 6> b;
};

// The face's columns of J2: M(row slot, corner).
void faceJacobian(const AbfSystem& s, std::size_t f, FaceBlock& block, std::array<double, 18>& m) {
  block.count = 0;
  m.fill(0.0);
  std::array<int, 3> planSlot{-1, -1, -1}, wheelSlot{-1, -1, -1};
  for (int k = 0; k < 3; ++k) {
    const std::int64_t row = s.planarityRow(s.cornerVertex(3 * f + k));
    if (row < 0) continue;
    planSlot[k] = block.count;
    block.rows[std::size_t(block.count++)] = row;
    wheelSlot[k] = block.count;
    block.rows[std::size_t(block.count++)] = row + 1;
  }
  for (int k = 0; k < 3; ++k) {
    const double cot = s.cotAlpha[3 * f + k];
    if (planSlot[k] >= 0) m[std::size_t(planSlot[k]) * 3 + k] = 1.0;
    if (const int w = wheelSlot[(k + 2) % 3]; w >= 0) m[std::size_t(w) * 3 + k] += cot;  // "next" of that wheel
    if (const int w = wheelSlot[(k + 1) % 3]; w >= 0) m[std::size_t(w) * 3 + k] -= cot;  // "prev" of that wheel
  }
}

void computeFaceBlock(const AbfSystem& s, const std::vector<double>& hessian, std::size_t f, FaceBlock& block) {
  std::array<double, 18> m;
  faceJacobian(s, f, block, m);
  if (block.count == 0) return;
  const double d[3] = {1.0 / hessian[3 * f], 1.0 / hessian[3 * f + 1], 1.0 / hessian[3 * f + 2]};
  const double sum = d[0] + d[1] + d[2];
  double p[3][3];
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) p[i][j] = (i == j ? d[i] : 0.0) - d[i] * d[j] / sum;
  // Right-hand side piece: P r − d C_tri / S.
  double v[3];
  for (int i = 0; i < 3; ++i) {
    v[i] = -d[i] * s.cTri[f] / sum;
    for (int j = 0; j < 3; ++j) v[i] -= p[i][j] * s.gradAlpha[3 * f + j];
  }
  const int n = block.count;
  for (int r = 0; r < n; ++r) {
    double mp[3];
    for (int j = 0; j < 3; ++j) {
      mp[j] =
          m[std::size_t(r) * 3] * p[0][j] + m[std::size_t(r) * 3 + 1] * p[1][j] + m[std::size_t(r) * 3 + 2] * p[2][j];
    }
    for (int c = 0; c < n; ++c) {
      block.a[std::size_t(r) * 6 + std::size_t(c)] =
          mp[0] * m[std::size_t(c) * 3] + mp[1] * m[std::size_t(c) * 3 + 1] + mp[2] * m[std::size_t(c) * 3 + 2];
    }
    block.b[std::size_t(r)] =
        m[std::size_t(r) * 3] * v[0] + m[std::size_t(r) * 3 + 1] * v[1] + m[std::size_t(r) * 3 + 2] * v[2];
  }
}

// The reduced matrix keeps its pattern (interior vertex adjacency, 2×2 blocks) for the whole solve.
class ReducedSystem {
public:
  ReducedSystem(const segment::Mesh& mesh, const AbfSystem& s) {
    const std::size_t n = 2 * s.interiorVertices;
    // Neighbours j ≥ i among interior vertices, from the mesh edges.
    std::vector<std::uint64_t> pairs;
    pairs.reserve(3 * mesh.faces.size() + s.interiorVertices);
    for (const auto& t : mesh.faces) {
      for (int k = 0; k < 3; ++k) {
        const std::int32_t a = s.interiorIndex[t[k]], b = s.interiorIndex[t[(k + 1) % 3]];
        if (a < 0 || b < 0) continue;
        const auto lo = std::uint64_t(std::min(a, b)), hi = std::uint64_t(std::max(a, b));
        pairs.push_back((lo << 32) | hi);
      }
    }
    for (std::size_t i = 0; i < s.interiorVertices; ++i) pairs.push_back((std::uint64_t(i) << 32) | i);
    std::sort(pairs.begin(), pairs.end());
    pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
    // Column 2i holds rows 2i, 2i+1, then 2j, 2j+1 for neighbours j > i; column 2i+1 the same
    // without row 2i.
    std::vector<Eigen::Index> outer(n + 1, 0);
    std::vector<std::int32_t> inner;
    inner.reserve(4 * pairs.size());
    std::size_t p = 0;
    for (std::size_t i = 0; i < s.interiorVertices; ++i) {
      const std::size_t begin = p;
      while (p < pairs.size() && (pairs[p] >> 32) == i) ++p;
      for (int half = 0; half < 2; ++half) {
        const std::size_t col = 2 * i + std::size_t(half);
        outer[col] = Eigen::Index(inner.size());
        for (std::size_t q = begin; q < p; ++q) {
          const auto j = std::int32_t(pairs[q] & 0xffffffffu);
          if (std::size_t(j) == i) {
            if (half == 0) inner.push_back(std::int32_t(2 * i));
            inner.push_back(std::int32_t(2 * i + 1));
          } else {
            inner.push_back(2 * j);
            inner.push_back(2 * j + 1);
          }
        }
      }
    }
    outer[n] = Eigen::Index(inner.size());
    m_matrix.resize(Eigen::Index(n), Eigen::Index(n));
    m_matrix.resizeNonZeros(Eigen::Index(inner.size()));
    std::copy(outer.begin(), outer.end(), m_matrix.outerIndexPtr());
    std::copy(inner.begin(), inner.end(), m_matrix.innerIndexPtr());
    std::fill(m_matrix.valuePtr(), m_matrix.valuePtr() + inner.size(), 0.0);
  }

  /// `chord`: solve with the factorization of an earlier call (if there is one) instead of
  /// factoring the new matrix.
  void assembleAndSolve(const AbfSystem& s, const std::vector<double>& hessian, std::vector<double>& dLambda2,
                        AbfTimings& timings, bool chord) {
    const auto start = std::chrono::steady_clock::now();
    const std::size_t n = std::size_t(m_matrix.rows());
    double* values = m_matrix.valuePtr();
    std::fill(values, values + m_matrix.nonZeros(), 0.0);
    Eigen::VectorXd rhs = Eigen::Map<const Eigen::VectorXd>(s.c2.data(), Eigen::Index(n));
    // Face blocks in parallel, a chunk at a time; scattered serially (deterministic sums).
    constexpr std::size_t kChunk = std::size_t(1) << 15;
    std::vector<FaceBlock> blocks(std::min(kChunk, s.faces));
    for (std::size_t first = 0; first < s.faces; first += kChunk) {
      const std::size_t count = std::min(kChunk, s.faces - first);
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, count, 1024), [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t i = r.begin(); i != r.end(); ++i) computeFaceBlock(s, hessian, first + i, blocks[i]);
      });
      for (std::size_t i = 0; i < count; ++i) scatter(blocks[i], values, rhs);
    }
    timings.assembly += secondsSince(start);
    if (!m_cholesky.analyzed()) {
      // 2 unknowns per interior vertex: ordered by vertex; the sheets take 2 Newton systems. Then
      // assembled in the factor's order (no permuted copy of the matrix per factorization).
      m_cholesky.analyze(m_matrix, 2, 2.0);
      Eigen::SparseMatrix<double> reordered = m_cholesky.reorder(m_matrix);
      m_matrix.swap(reordered);
      timings.analysis += m_cholesky.analyzeSeconds();
    }
    if (!chord || !m_factored) {
      m_factored = false;
      m_cholesky.factorize(m_matrix);
      m_factored = true;
      timings.factorization += m_cholesky.factorizeSeconds();
    }
    const auto solving = std::chrono::steady_clock::now();
    const Eigen::VectorXd x = m_cholesky.solve(rhs);
    dLambda2.assign(x.data(), x.data() + x.size());
    timings.solve += secondsSince(solving);
  }

private:
  // The block's entries into the matrix (its lower triangle, in the factor's order once reordered:
  // the block is symmetric) and the right-hand side (in the unknowns' own order).
  void scatter(const FaceBlock& block, double* values, Eigen::VectorXd& rhs) const {
    const auto* outer = m_matrix.outerIndexPtr();
    const auto* inner = m_matrix.innerIndexPtr();
    const std::vector<int>& position = m_cholesky.reorderedIndex();
    std::array<std::int32_t, 6> at;
    for (int r = 0; r < block.count; ++r) {
      const std::int64_t row = block.rows[std::size_t(r)];
      at[std::size_t(r)] = position.empty() ? std::int32_t(row) : position[std::size_t(row)];
      rhs[Eigen::Index(row)] += block.b[std::size_t(r)];
    }
    for (int r = 0; r < block.count; ++r) {
      for (int c = 0; c < block.count; ++c) {
        const std::int32_t row = at[std::size_t(r)], col = at[std::size_t(c)];
        if (row < col) continue;  // lower triangle only
        const auto* slot = std::lower_bound(inner + outer[col], inner + outer[col + 1], row);
        values[slot - inner] += block.a[std::size_t(r) * 6 + std::size_t(c)];
      }
    }
  }

  Eigen::SparseMatrix<double> m_matrix;  // lower triangle, compressed column
  detail::SparseCholesky m_cholesky;
  bool m_factored = false;  // m_cholesky holds a factorization (of an earlier m_matrix, after a chord step)
};

}  // namespace

AbfResult solveAnglesAbfPlusPlus(const segment::Mesh& mesh, const AbfOptions& options) {
  std::unique_ptr<ReducedSystem> reduced;
  return detail::runAbfNewton(
      mesh, options, "ABF++ angles", true,
      [&](const AbfSystem& s, const std::vector<double>& hessian, std::vector<double>& dAlpha,
          std::vector<double>& dLambdaTriOut, std::vector<double>& dLambda2, AbfTimings& timings, bool chord) {
        if (!reduced) reduced = std::make_unique<ReducedSystem>(mesh, s);
        // The previous step is not needed any more: not kept through the factorization.
        std::vector<double>().swap(dAlpha);
        std::vector<double>().swap(dLambdaTriOut);
        if (s.interiorVertices > 0) {
          reduced->assembleAndSolve(s, hessian, dLambda2, timings, chord);
        } else {
          dLambda2.clear();
        }
        // Back-substitution per face: q = J2ᵀ δλ2, δλ_tri, δα.
        const auto start = std::chrono::steady_clock::now();
        dAlpha.resize(3 * s.faces);
        dLambdaTriOut.resize(s.faces);
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, s.faces, 4096),
                          [&](const tbb::blocked_range<std::size_t>& r) {
                            for (std::size_t f = r.begin(); f != r.end(); ++f) {
                              double d[3], rq[3], sum = 0.0, weighted = 0.0;
                              for (int k = 0; k < 3; ++k) {
                                const std::size_t c = 3 * f + k;
                                double q = 0.0;
                                if (const auto row = s.planarityRow(s.cornerVertex(c)); row >= 0)
                                  q += dLambda2[std::size_t(row)];
                                if (const auto row = s.wheelRow(s.cornerVertex(3 * f + (k + 2) % 3)); row >= 0) {
                                  q += dLambda2[std::size_t(row)] * s.cotAlpha[c];
                                }
                                if (const auto row = s.wheelRow(s.cornerVertex(3 * f + (k + 1) % 3)); row >= 0) {
                                  q -= dLambda2[std::size_t(row)] * s.cotAlpha[c];
                                }
                                d[k] = 1.0 / hessian[c];
                                rq[k] = -s.gradAlpha[c] - q;
                                sum += d[k];
                                weighted += d[k] * rq[k];
                              }
                              const double dTri = (s.cTri[f] + weighted) / sum;
                              dLambdaTriOut[f] = dTri;
                              for (int k = 0; k < 3; ++k) dAlpha[3 * f + k] = d[k] * (rq[k] - dTri);
                            }
                          });
        timings.backSubstitution += secondsSince(start);
      });
}

}  // namespace unfurl::flatten
