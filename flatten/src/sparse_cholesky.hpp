#pragma once
// Internal: sparse symmetric positive definite factorization with CHOLMOD (supernodal; AMD or METIS
// ordering). The symbolic analysis of a sparsity pattern is computed once and reused
// by every numeric factorization with the same pattern (ABF++ iterations, repeated solves).
//
// Real symmetric and complex Hermitian matrices are both accepted (the complex form halves the
// unknowns of problems that are complex-linear, like LSCM); an instance solves with the kind of
// matrix it factored last.
//
// Thread safety: analyze() and factorize() need the instance to themselves; solve() may be called
// from several threads at once between factorizations (each call has its own CHOLMOD workspace).
// CHOLMOD's supernodal factorization and solve use the BLAS, whose thread count is set around each
// call (blas_threads.hpp).

#include <Eigen/SparseCore>
#include <complex>
#include <cstddef>
#include <memory>
#include <vector>

namespace unfurl::flatten::detail {

/// How the numeric factorization is organized. Auto picks per matrix from the symbolic analysis
/// (see sparse_cholesky.cpp for the rule); the others force one kind.
enum class FactorizationKind { Auto, Supernodal, Simplicial };

class SparseCholesky {
public:
  SparseCholesky();  ///< FactorizationKind::Auto
  explicit SparseCholesky(FactorizationKind kind);
  ~SparseCholesky();
  SparseCholesky(const SparseCholesky&) = delete;
  SparseCholesky& operator=(const SparseCholesky&) = delete;

  /// Symbolic analysis of the pattern of `lower` (compressed column-major, lower triangle incl.
  /// diagonal, square). blockSize b > 1: the unknowns come in consecutive groups of b (one mesh
  /// vertex each) and the order is computed on the group graph (see sparse_cholesky.cpp); ignored
  /// when the size is not a multiple of b. `factorizations`: how many numeric factorizations the
  /// analysis is expected to serve (the time METIS may take grows with it). \throw SolverError on
  /// failure.
  void analyze(const Eigen::SparseMatrix<double>& lower, int blockSize = 1, double factorizations = 1.0);
  /// Numeric factorization; `lower` must have the analyzed pattern (analyze() first, or it is
  /// called). \throw SolverError("not positive definite at column k") if it is not SPD.
  void factorize(const Eigen::SparseMatrix<double>& lower);
  /// After analyze(lower): moves the analysis to the matrix in its fill-reducing order, P A Pᵀ
  /// (lower triangle, sorted; the values of `lower`), and returns that matrix. From then on
  /// factorize() takes the reordered matrix and reads it in place — otherwise CHOLMOD builds a
  /// permuted copy of the matrix for each factorization, the matrix's size again at the peak —
  /// and solve() still takes and returns vectors in the original order. The caller assembles into
  /// the returned matrix (reorderedIndex() maps its unknowns) and drops its own. The factor is the
  /// same (the analysis is kept: it was already in the permuted indices). With `newSlot`, (*newSlot)[k] is where entry
  /// k of `lower`'s values went, for a caller that keeps value positions. \throw SolverError if `lower` is not the
  /// analyzed pattern.
  Eigen::SparseMatrix<double> reorder(const Eigen::SparseMatrix<double>& lower, std::vector<int>* newSlot = nullptr);
  /// Position of each unknown of the analyzed matrix in the reordered one (empty before reorder()
  /// and after another analyze(): the identity).
  const std::vector<int>& reorderedIndex() const noexcept;
  /// Solves A x = b with the last factorization (one or several right-hand sides as columns).
  Eigen::VectorXd solve(const Eigen::VectorXd& b) const;
  Eigen::MatrixXd solve(const Eigen::MatrixXd& b) const;

  /// The same for a complex Hermitian positive definite matrix (lower triangle, real diagonal).
  void analyze(const Eigen::SparseMatrix<std::complex<double>>& lower, double factorizations = 1.0);
  void factorize(const Eigen::SparseMatrix<std::complex<double>>& lower);
  Eigen::VectorXcd solve(const Eigen::VectorXcd& b) const;
  Eigen::MatrixXcd solve(const Eigen::MatrixXcd& b) const;

  bool analyzed() const noexcept;
  double analyzeSeconds() const noexcept;       ///< of the last analyze(), with reorder() after it
  double factorizeSeconds() const noexcept;     ///< of the last factorize()
  std::size_t factorNonzeros() const noexcept;  ///< nnz(L) of the last factorization
  std::size_t analyzeCount() const noexcept;    ///< symbolic analyses done so far
  bool supernodal() const noexcept;             ///< whether the current analysis is supernodal
  /// BLAS threads the last factorize() or solve() ran with (resolveBlasThreads; 0: not controllable).
  int blasThreads() const noexcept;

private:
  struct Impl;
  std::unique_ptr<Impl> m_impl;
};

}  // namespace unfurl::flatten::detail
