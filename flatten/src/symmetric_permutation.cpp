// P A Pᵀ of a symmetric matrix given by its lower triangle (symmetric_permutation.hpp): counting
// passes, no sort. The entries go by row of the result first, then by column, which leaves the
// rows of each column sorted.

#include "symmetric_permutation.hpp"

#include <algorithm>

#include "unfurl/core/error.hpp"

namespace unfurl::flatten::detail {

Eigen::SparseMatrix<double> permuteSymmetricLower(const Eigen::SparseMatrix<double>& lower,
                                                  const std::vector<int>& position, std::vector<int>* newSlot) {
  if (!lower.isCompressed() || lower.rows() != lower.cols() || position.size() != std::size_t(lower.rows())) {
    throw SolverError("permuteSymmetricLower: needs a compressed square matrix and a position per unknown");
  }
  const auto n = std::size_t(lower.rows());
  const auto nnz = std::size_t(lower.nonZeros());
  const int* outer = lower.outerIndexPtr();
  const int* inner = lower.innerIndexPtr();
  const double* values = lower.valuePtr();
  // visit(row, column, entry k of lower) for the entries of P A Pᵀ's lower part
  const auto forEachEntry = [&](const auto& visit) {
    for (std::size_t j = 0; j < n; ++j) {
      for (int p = outer[j]; p < outer[j + 1]; ++p) {
        const int a = position[std::size_t(inner[p])], b = position[j];
        visit(std::max(a, b), std::min(a, b), p);
      }
    }
  };
  std::vector<int> rowStart(n + 1, 0);
  forEachEntry([&](int row, int, int) { ++rowStart[std::size_t(row) + 1]; });
  for (std::size_t r = 0; r < n; ++r) rowStart[r + 1] += rowStart[r];
  std::vector<int> byRowColumn(nnz), byRowEntry(nnz);
  {
    std::vector<int> next(rowStart.begin(), rowStart.end() - 1);
    forEachEntry([&](int row, int column, int p) {
      const auto q = std::size_t(next[std::size_t(row)]++);
      byRowColumn[q] = column;
      byRowEntry[q] = p;
    });
  }
  if (newSlot) newSlot->assign(nnz, -1);
  Eigen::SparseMatrix<double> b(lower.rows(), lower.cols());
  b.resizeNonZeros(Eigen::Index(nnz));
  int* bOuter = b.outerIndexPtr();
  std::fill(bOuter, bOuter + n + 1, 0);
  for (std::size_t q = 0; q < nnz; ++q) ++bOuter[std::size_t(byRowColumn[q]) + 1];
  for (std::size_t j = 0; j < n; ++j) bOuter[j + 1] += bOuter[j];
  {
    std::vector<int> next(bOuter, bOuter + n);
    int* bInner = b.innerIndexPtr();
    double* bValues = b.valuePtr();
    for (std::size_t r = 0; r < n; ++r) {
      for (auto q = std::size_t(rowStart[r]); q < std::size_t(rowStart[r + 1]); ++q) {
        const auto t = std::size_t(next[std::size_t(byRowColumn[q])]++);
        bInner[t] = int(r);
        bValues[t] = values[byRowEntry[q]];
        if (newSlot) (*newSlot)[std::size_t(byRowEntry[q])] = int(t);
      }
    }
  }
  return b;
}

}  // namespace unfurl::flatten::detail
