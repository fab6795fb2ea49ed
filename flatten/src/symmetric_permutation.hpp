#pragma once
// Internal: the symmetric permutation P A Pᵀ of a sparse matrix given by its lower triangle — what
// SparseCholesky::reorder hands its callers to assemble into.

#include <Eigen/SparseCore>
#include <vector>

namespace unfurl::flatten::detail {

/// P A Pᵀ for A given by `lower` (compressed column-major, square, lower triangle with diagonal):
/// unknown i of A is unknown position[i] of the result (a permutation). Returns its lower triangle,
/// rows sorted in each column, with A's values. With `newSlot`, (*newSlot)[k] is where value k of
/// `lower` went. \throw SolverError for a matrix that is not compressed and square, or a position
/// vector of another size.
Eigen::SparseMatrix<double> permuteSymmetricLower(const Eigen::SparseMatrix<double>& lower,
                                                  const std::vector<int>& position,
                                                  std::vector<int>* newSlot = nullptr);

}  // namespace unfurl::flatten::detail
