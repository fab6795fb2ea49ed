// Sparse SPD factorization with CHOLMOD (SuiteSparse). The Eigen matrix is handed to CHOLMOD as
// a view (no copy): its column pointers, row indices and values become a cholmod_sparse with
// stype = -1 (lower triangle used). Every CHOLMOD object is owned by an RAII holder, so nothing
// leaks when an exception leaves a member function.
//
// Ordering: AMD, and METIS as well when AMD's fill is high (CHOLMOD's default rule: fl/lnz >= 500
// and lnz/anz >= 5) and METIS's time fits the budget of the factorizations it orders; the ordering
// with the smaller nnz(L) is kept. METIS costs about 1.4 µs per entry of the ordered (lower)
// pattern on this machine — 28 s for the 10 M-face sheet's LSCM system (20 M entries), where it
// cuts AMD's flop count by 14 % for one factorization of ≈ 35 s: a loss of ≈ 23 s. On smaller or
// repeatedly factored systems it pays (ABF++ at 1 M faces: 33 % fewer flops for 2 s). So METIS is
// tried only when its estimated time is at most a quarter of the estimated time of the
// factorizations: kMetisSecondsPerEntry, and CHOLMOD's flop count at kFactorFlopsPerSecond
// (measured: 7.4e9 on ABF++'s real system at 1 M faces, 6-7e9 on LSCM's complex one at 10 M);
// `factorizations` is the caller's expectation. The choice is deterministic: estimates, not
// timings. A matrix made of b × b
// blocks (b unknowns per mesh vertex: ABF++'s reduced system, SLIM's (u, v)) can be analyzed by
// blocks: the same strategy orders the block graph (a b-th of the nodes, a b²-th of the entries),
// the order is expanded to the unknowns (a block's unknowns stay together, in their order) and
// CHOLMOD analyzes with that permutation (CHOLMOD_GIVEN) — the fill of a good order of the whole
// graph at a fraction of its cost. The rule for trying METIS is judged for the expanded matrix
// (blockOrder). Measured on the 1 M-face sheet's ABF++ system (996 k unknowns): analysis 4.64 s →
// 2.95 s with the same order quality (METIS kept in both: 3.84e10 flops, nnz(L) 90 M); AMD alone
// on the block graph would take 0.8 s but leave 5.7e10 flops and nnz(L) 104 M.
//
// Supernodal or simplicial (FactorizationKind::Auto): CHOLMOD's own rule, which compares the flop
// count of the factorization with nnz(L) after the ordering (Common.supernodal = CHOLMOD_AUTO,
// supernodal above Common.supernodal_switch flops per entry), with a switch point that depends on
// the BLAS the process runs with. The supernodal method does its work in dense BLAS/LAPACK kernels
// on blocks of columns; it pays off early with an optimized BLAS and late with the reference one.
// Measured on the (complex) LSCM systems of sheets of 10 k to 1 M faces on this machine (2 shared
// cores), factorization times supernodal vs simplicial:
//   - Debian's reference BLAS: simplicial is 2.4× faster at 32 flops/entry (10 k faces), 1.9× at 58,
//     1.6× at 93, 1.2× at 158 (300 k faces), and supernodal 1.05× faster at 294 (1 M faces: 7.6 s vs
//     8.0 s, but 776 vs 706 MB peak): the crossover is near 250;
//   - OpenBLAS: supernodal is 2× faster at 294 flops/entry (1 M faces: 3.8 s vs 7.7 s). On the
//     ABF++ reduced systems (real, 2 unknowns per interior vertex): simplicial is faster at 114
//     flops/entry (lion head, 16.6 k unknowns: 32 vs 50 ms) and 103 (30 k faces: 0.39 vs 0.53 s
//     for the solve), supernodal at 177 (100 k faces: 0.45 vs 0.59 s per factorization).
// So the switch is 150 when an optimized BLAS is loaded (OpenBLAS, MKL, BLIS or ATLAS, recognized
// by a symbol only they export: blas_threads.hpp), and 250 otherwise. The choice is deterministic
// for a given installation (no timing involved).
//
// Huge pages: CHOLMOD allocates its factor, workspace and solutions through SuiteSparse's
// process-wide allocator (SuiteSparse_config.malloc_func etc.). Where the kernel's THP mode is
// "madvise", the first CholmodCommon wraps those functions once: each wrapper calls the function
// that was there before (glibc's, or one the embedding program set) and marks the block for huge
// pages (unfurl::adviseHugePages) before CHOLMOD writes it; free is left alone. Measured with
// 4 KiB pages by default (no glibc tunable), the bumpy sheet: ABF++ at 1 M faces 14.0 s → 11.3 s,
// LSCM at 10 M faces 91.8 s → 75.8 s (docs/SCALING.md). A program that sets its own SuiteSparse
// allocator after that replaces the wrappers (nothing breaks: the advice stops); every CHOLMOD call
// of this library happens after the wrapping (std::call_once in the CholmodCommon constructor).
//
// The matrix in the factor's order (reorder()): given a lower triangle in another order, CHOLMOD's
// supernodal factorization first builds tril(P A Pᵀ) — two transposes, a copy of the matrix held
// beside it and the factor. A caller that assembles into the reordered matrix instead (reorder()
// returns it, and marks the symbolic factor, already in the permuted indices, as being in the
// natural order) is factored in place. ABF++ at 10 M faces: the copy was 0.9 GB of the 15.8 GB
// peak (docs/SCALING.md). reorder() takes 0.3 s for 1 M unknowns (a 2 × 2-block grid), once; the
// transposes it saves took 0.1 s per factorization.
//
// BLAS threads: every factorization and solve sets the BLAS thread count for its duration
// (ScopedBlasThreads) to what the calling thread's ScopedBlasRequest asks (FlattenOptions::
// blasThreads; automatic without one) and restores the previous count after.

#include "sparse_cholesky.hpp"

#include <cholmod.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <limits>
#include <mutex>
#include <string>
#include <type_traits>
#include <vector>

#include "blas_threads.hpp"
#include "symmetric_permutation.hpp"
#include "unfurl/core/error.hpp"
#include "unfurl/core/huge_pages.hpp"

namespace unfurl::flatten::detail {
namespace {

using Clock = std::chrono::steady_clock;

/// CHOLMOD's flop count per entry of L above which Auto chooses the supernodal factorization,
/// with an optimized BLAS and with the reference BLAS (see the top of the file).
constexpr double kSupernodalSwitchOptimizedBlas = 150.0;
constexpr double kSupernodalSwitchReferenceBlas = 250.0;

/// The supernodes' relaxed amalgamation: CHOLMOD merges a supernode into its parent while the
/// merged one has at most this share of explicit zeros, for merged sizes below nrelax[1] = 16
/// columns, below nrelax[2] = 48, and above (CHOLMOD's defaults 0.8, 0.1, 0.05). Fewer zeros
/// cost less than the larger dense blocks gain on these mesh systems (2-core machine, OpenBLAS):
/// the 10 M-face sheet's LSCM factorization 42.5–44.8 → 37.1 s (back-to-back runs) and 0.15 GB
/// less; 1 M faces: LSCM's factorization 2.7 → 2.5 s, SLIM 25.1 → 24.7 s, ABF++ unchanged within
/// noise.
constexpr double kZeroRelaxation[3] = {0.5, 0.05, 0.02};

/// The ordering's cost model (see the top of the file): METIS's seconds per entry of the ordered
/// lower pattern, CHOLMOD's flop count per second of factorization, and the share of the
/// factorizations' estimated time METIS may take.
constexpr double kMetisSecondsPerEntry = 1.4e-6;
constexpr double kFactorFlopsPerSecond = 7e9;
constexpr double kMetisBudget = 0.25;

/// Whether METIS is worth trying after AMD gave `fl` flops and `lnz` entries (of the matrix to
/// factor) for a matrix with `anz` lower entries, ordering a graph of `orderedEntries` entries.
bool metisWorthTrying(double fl, double lnz, double anz, double orderedEntries, double factorizations) {
  if (fl < 500.0 * lnz || lnz < 5.0 * anz) return false;  // AMD's fill is low: CHOLMOD's rule
  const double factorSeconds = fl / kFactorFlopsPerSecond;
  return kMetisSecondsPerEntry * orderedEntries <= kMetisBudget * factorizations * factorSeconds;
}

double secondsSince(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

// SuiteSparse's allocator functions as they were before the huge-page wrappers were installed.
void* (*g_previousMalloc)(size_t) = nullptr;
void* (*g_previousCalloc)(size_t, size_t) = nullptr;
void* (*g_previousRealloc)(void*, size_t) = nullptr;

void* adviseMalloc(size_t bytes) {
  void* block = g_previousMalloc(bytes);
  adviseHugePages(block, bytes);
  return block;
}
void* adviseCalloc(size_t count, size_t size) {
  void* block = g_previousCalloc(count, size);
  if (block) adviseHugePages(block, count * size);  // no overflow: the allocation succeeded
  return block;
}
void* adviseRealloc(void* old, size_t bytes) {
  void* block = g_previousRealloc(old, bytes);
  adviseHugePages(block, bytes);
  return block;
}

/// Wraps SuiteSparse's allocator once per process (see the top of this file).
void installHugePageAdvice() {
  static std::once_flag once;
  std::call_once(once, [] {
    if (!hugePageAdviceApplies()) return;
    g_previousMalloc = SuiteSparse_config.malloc_func;
    g_previousCalloc = SuiteSparse_config.calloc_func;
    g_previousRealloc = SuiteSparse_config.realloc_func;
    if (!g_previousMalloc || !g_previousCalloc || !g_previousRealloc) return;
    SuiteSparse_config.malloc_func = adviseMalloc;
    SuiteSparse_config.calloc_func = adviseCalloc;
    SuiteSparse_config.realloc_func = adviseRealloc;
  });
}

/// Owns a cholmod_common: cholmod_start on construction, cholmod_finish on destruction.
class CholmodCommon {
public:
  CholmodCommon() {
    installHugePageAdvice();
    if (!cholmod_start(&m_common)) throw SolverError("CHOLMOD: cholmod_start failed");
    m_common.print = 0;  // report through exceptions, never on stdout
    m_common.error_handler = nullptr;
  }
  ~CholmodCommon() { cholmod_finish(&m_common); }
  CholmodCommon(const CholmodCommon&) = delete;
  CholmodCommon& operator=(const CholmodCommon&) = delete;
  cholmod_common* get() noexcept { return &m_common; }

private:
  cholmod_common m_common{};
};

struct FactorDeleter {
  cholmod_common* common = nullptr;
  void operator()(cholmod_factor* factor) const noexcept { cholmod_free_factor(&factor, common); }
};
using FactorPtr = std::unique_ptr<cholmod_factor, FactorDeleter>;

struct DenseDeleter {
  cholmod_common* common = nullptr;
  void operator()(cholmod_dense* dense) const noexcept { cholmod_free_dense(&dense, common); }
};
using DensePtr = std::unique_ptr<cholmod_dense, DenseDeleter>;

/// Throws the exception matching a failed CHOLMOD call.
[[noreturn]] void throwCholmodFailure(const cholmod_common& common, const char* what) {
  if (common.status == CHOLMOD_OUT_OF_MEMORY) {
    throw OutOfMemoryError(std::string("CHOLMOD: out of memory in ") + what);
  }
  throw SolverError(std::string("CHOLMOD: ") + what + " failed (status " + std::to_string(common.status) + ")");
}

template <typename Scalar>
constexpr int xtypeOf() {
  return std::is_same_v<Scalar, double> ? CHOLMOD_REAL : CHOLMOD_COMPLEX;
}

/// A compressed column-major Eigen matrix seen as a CHOLMOD symmetric (real) or Hermitian
/// (complex, interleaved real/imaginary parts as std::complex stores them) matrix, lower part used.
template <typename Scalar>
cholmod_sparse viewLower(const Eigen::SparseMatrix<Scalar>& m) {
  cholmod_sparse a{};
  a.nrow = static_cast<std::size_t>(m.rows());
  a.ncol = static_cast<std::size_t>(m.cols());
  a.nzmax = static_cast<std::size_t>(m.nonZeros());
  a.p = const_cast<int*>(m.outerIndexPtr());
  a.i = const_cast<int*>(m.innerIndexPtr());
  a.nz = nullptr;
  a.x = const_cast<Scalar*>(m.valuePtr());
  a.z = nullptr;
  a.stype = -1;
  a.itype = CHOLMOD_INT;
  a.xtype = xtypeOf<Scalar>();
  a.dtype = CHOLMOD_DOUBLE;
  a.sorted = 1;
  a.packed = 1;
  return a;
}

/// A column-major dense Eigen block seen as a cholmod_dense (no copy).
template <typename Scalar>
cholmod_dense viewDense(const Scalar* data, Eigen::Index rows, Eigen::Index cols) {
  cholmod_dense d{};
  d.nrow = static_cast<std::size_t>(rows);
  d.ncol = static_cast<std::size_t>(cols);
  d.nzmax = d.nrow * d.ncol;
  d.d = d.nrow;
  d.x = const_cast<Scalar*>(data);
  d.z = nullptr;
  d.xtype = xtypeOf<Scalar>();
  d.dtype = CHOLMOD_DOUBLE;
  return d;
}

/// 64-bit FNV-1a style hash of a sparsity pattern (size, column pointers, row indices).
template <typename Scalar>
std::uint64_t patternHash(const Eigen::SparseMatrix<Scalar>& m) {
  std::uint64_t h = 1469598103934665603ull;
  const auto mix = [&h](std::uint64_t v) {
    h ^= v + 0x9e3779b97f4a7c15ull + (h << 6) + (h >> 2);
    h *= 1099511628211ull;
  };
  mix(static_cast<std::uint64_t>(m.rows()));
  mix(static_cast<std::uint64_t>(m.cols()));
  const int* outer = m.outerIndexPtr();
  for (Eigen::Index j = 0; j <= m.cols(); ++j) mix(static_cast<std::uint32_t>(outer[j]));
  const int* inner = m.innerIndexPtr();
  const Eigen::Index nnz = m.nonZeros();
  for (Eigen::Index k = 0; k < nnz; ++k) mix(static_cast<std::uint32_t>(inner[k]));
  return h;
}

template <typename Scalar>
void requireSquare(const Eigen::SparseMatrix<Scalar>& m, const char* what) {
  if (m.rows() != m.cols()) {
    throw SolverError(std::string("sparse Cholesky: ") + what + ": matrix is " + std::to_string(m.rows()) + " x " +
                      std::to_string(m.cols()) + ", not square");
  }
}

}  // namespace

struct SparseCholesky::Impl {
  explicit Impl(FactorizationKind k) : kind(k) {}

  FactorizationKind kind;
  CholmodCommon common;  // declared before the factor: destroyed after it, which needs it
  FactorPtr factor{nullptr, FactorDeleter{nullptr}};
  int xtype = CHOLMOD_REAL;  // of the analyzed matrix
  bool factored = false;     // the factor holds a successful numeric factorization
  Eigen::Index size = 0;     // of the analyzed pattern
  Eigen::Index patternNonzeros = 0;
  std::uint64_t pattern = 0;  // patternHash of the analyzed pattern
  double analyzeSeconds = 0.0, factorizeSeconds = 0.0;
  std::atomic<int> blasThreads{0};  // of the last factorization or solve (solves may run concurrently)
  std::size_t analyses = 0;
  std::size_t factorEntries = 0;
  // After reorder(): the analyzed matrix is P A Pᵀ; order[k] is the unknown of A at position k,
  // position its inverse. Empty: the identity.
  std::vector<int> order, position;

  void noteBlasThreads(int threads) {
    blasThreads = threads;
    noteBlasThreadsUsed(threads);
  }

  /// Eigen matrices must be compressed to be viewed; returns `m` or a compressed copy in `copy`.
  template <typename Scalar>
  static const Eigen::SparseMatrix<Scalar>& compressed(const Eigen::SparseMatrix<Scalar>& m,
                                                       Eigen::SparseMatrix<Scalar>& copy) {
    if (m.isCompressed()) return m;
    copy = m;
    copy.makeCompressed();
    return copy;
  }

  template <typename Scalar>
  bool samePattern(const Eigen::SparseMatrix<Scalar>& m) const {
    return factor && xtype == xtypeOf<Scalar>() && m.rows() == size && m.nonZeros() == patternNonzeros &&
           patternHash(m) == pattern;
  }

  /// The fill-reducing order of the b × b block graph of `m` (lower triangle), expanded to the
  /// unknowns: perm[b k + r] = b P[k] + r, P the order the strategy at the top of the file picks
  /// for the block graph. \pre m.rows() is a multiple of b.
  template <typename Scalar>
  std::vector<int> blockOrder(const Eigen::SparseMatrix<Scalar>& m, int b, double factorizations) {
    const Eigen::Index blocks = m.rows() / b;
    const int* outer = m.outerIndexPtr();
    const int* inner = m.innerIndexPtr();
    std::vector<int> columnStart(std::size_t(blocks) + 1, 0), rows, seen(std::size_t(blocks), -1);
    rows.reserve(std::size_t(m.nonZeros() / (b * b) + blocks));
    for (Eigen::Index jb = 0; jb < blocks; ++jb) {
      const std::size_t first = rows.size();
      for (Eigen::Index j = jb * b; j < (jb + 1) * b; ++j) {
        for (int p = outer[j]; p < outer[j + 1]; ++p) {
          const int ib = inner[p] / b;
          if (ib >= jb && seen[std::size_t(ib)] != int(jb)) {
            seen[std::size_t(ib)] = int(jb);
            rows.push_back(ib);
          }
        }
      }
      std::sort(rows.begin() + std::ptrdiff_t(first), rows.end());
      columnStart[std::size_t(jb) + 1] = int(rows.size());
    }
    cholmod_sparse g{};
    g.nrow = g.ncol = std::size_t(blocks);
    g.nzmax = rows.size();
    g.p = columnStart.data();
    g.i = rows.data();
    g.stype = -1;
    g.itype = CHOLMOD_INT;
    g.xtype = CHOLMOD_PATTERN;
    g.dtype = CHOLMOD_DOUBLE;
    g.sorted = 1;
    g.packed = 1;
    // The strategy of the top of the file, judged for the expanded matrix: the blocks are dense,
    // so lnz grows by b² and the flops by b³ from the block graph to the unknowns (lnz / anz stays).
    cholmod_common* c = common.get();
    const auto analyzeBlocks = [&](int methods) {
      c->nmethods = methods;
      c->method[0].ordering = CHOLMOD_AMD;
      c->method[1].ordering = CHOLMOD_METIS;
      c->postorder = 1;
      c->supernodal = CHOLMOD_SIMPLICIAL;  // only the order is kept
      cholmod_factor* f = cholmod_analyze(&g, c);
      if (!f || c->status < CHOLMOD_OK) {
        if (f) cholmod_free_factor(&f, c);
        throwCholmodFailure(*c, "symbolic analysis of the block graph");
      }
      return FactorPtr(f, FactorDeleter{c});
    };
    FactorPtr holder = analyzeBlocks(1);
    const double fl = c->method[0].fl, lnz = c->method[0].lnz, anz = c->anz, bb = double(b);
    if (metisWorthTrying(bb * bb * bb * fl, bb * bb * lnz, bb * bb * anz, double(rows.size()), factorizations)) {
      holder = analyzeBlocks(2);
    }
    const cholmod_factor* l = holder.get();
    const int* order = static_cast<const int*>(l->Perm);
    std::vector<int> perm(std::size_t(m.rows()));
    for (Eigen::Index k = 0; k < blocks; ++k) {
      for (int r = 0; r < b; ++r) perm[std::size_t(k * b + r)] = order[k] * b + r;
    }
    return perm;
  }

  /// The settings of every symbolic analysis of the matrix to factor (not of the block graph).
  void configureAnalysis() {
    cholmod_common* c = common.get();
    c->nmethods = 1;
    c->postorder = 1;
    for (int k = 0; k < 3; ++k) c->zrelax[k] = kZeroRelaxation[k];
    c->final_ll = 1;  // simplicial LL' (not LDL'): a non-positive pivot is reported as CHOLMOD_NOT_POSDEF
    switch (kind) {
      case FactorizationKind::Auto:
        c->supernodal = CHOLMOD_AUTO;
        c->supernodal_switch =
            blasLibrary().optimized ? kSupernodalSwitchOptimizedBlas : kSupernodalSwitchReferenceBlas;
        break;
      case FactorizationKind::Supernodal: c->supernodal = CHOLMOD_SUPERNODAL; break;
      case FactorizationKind::Simplicial: c->supernodal = CHOLMOD_SIMPLICIAL; break;
    }
  }

  template <typename Scalar>
  void analyze(const Eigen::SparseMatrix<Scalar>& m, int blockSize, double factorizations) {
    const Clock::time_point start = Clock::now();
    cholmod_common* c = common.get();
    factor.reset();
    factored = false;
    order.clear();
    position.clear();
    std::vector<int> perm;
    if (blockSize > 1 && m.rows() % blockSize == 0 && m.rows() > 0) perm = blockOrder(m, blockSize, factorizations);
    configureAnalysis();
    c->method[0].ordering = perm.empty() ? CHOLMOD_AMD : CHOLMOD_GIVEN;
    cholmod_sparse a = viewLower(m);
    const auto analyzeWith = [&]() {
      cholmod_factor* l = perm.empty() ? cholmod_analyze(&a, c) : cholmod_analyze_p(&a, perm.data(), nullptr, 0, c);
      if (!l || c->status < CHOLMOD_OK) {
        if (l) cholmod_free_factor(&l, c);
        throwCholmodFailure(*c, "symbolic analysis");
      }
      return FactorPtr(l, FactorDeleter{c});
    };
    factor = analyzeWith();
    const double fl = c->method[0].fl, lnz = c->method[0].lnz;
    if (perm.empty() && metisWorthTrying(fl, lnz, c->anz, double(m.nonZeros()), factorizations)) {
      c->method[0].ordering = CHOLMOD_METIS;
      FactorPtr metis = analyzeWith();
      if (c->method[0].lnz < lnz) factor = std::move(metis);
    }
    xtype = xtypeOf<Scalar>();
    size = m.rows();
    patternNonzeros = m.nonZeros();
    pattern = patternHash(m);
    ++analyses;
    analyzeSeconds = secondsSince(start);
  }

  /// P A Pᵀ for the analyzed A = `m` and P its factor's order, and the factor's order made the
  /// natural one: see the header.
  Eigen::SparseMatrix<double> reorder(const Eigen::SparseMatrix<double>& m, std::vector<int>* newSlot) {
    if (!samePattern(m) || !order.empty()) {
      throw SolverError("sparse Cholesky: reorder() needs the matrix the last analyze() was given");
    }
    const Clock::time_point start = Clock::now();
    const auto n = std::size_t(m.rows());
    const int* perm = static_cast<const int*>(factor->Perm);
    std::vector<int> newOrder(perm, perm + n), newPosition(n);
    for (std::size_t k = 0; k < n; ++k) newPosition[std::size_t(perm[k])] = int(k);
    Eigen::SparseMatrix<double> b = permuteSymmetricLower(m, newPosition, newSlot);
    // The analysis of A in its order P is the analysis of P A Pᵀ in the natural order: the symbolic
    // factor (supernodes, their rows, column counts) is already in the permuted indices. Only its
    // order changes — to the identity, marked natural, so that factorize() reads the matrix as
    // given — instead of analyzing the reordered matrix again (without postordering: the same
    // factor, for about the time of the permutation once more).
    cholmod_factor* l = factor.get();
    int* identity = static_cast<int*>(l->Perm);
    for (std::size_t k = 0; k < n; ++k) identity[k] = int(k);
    l->ordering = CHOLMOD_NATURAL;
    order = std::move(newOrder);
    position = std::move(newPosition);
    pattern = patternHash(b);
    analyzeSeconds += secondsSince(start);
    return b;
  }

  template <typename Scalar>
  void factorize(const Eigen::SparseMatrix<Scalar>& m) {
    if (!samePattern(m)) analyze(m, 1, 1.0);
    const Clock::time_point start = Clock::now();
    cholmod_common* c = common.get();
    factored = false;
    const ScopedBlasThreads scopedBlas(resolveBlasThreads(blasThreadsRequested()));
    noteBlasThreads(scopedBlas.threads());
    cholmod_sparse a = viewLower(m);
    const int ok = cholmod_factorize(&a, factor.get(), c);
    if (c->status == CHOLMOD_NOT_POSDEF) {
      const cholmod_factor* l = factor.get();
      const std::size_t pivot = l->minor;
      // L->minor counts pivots in the fill-reducing order; Perm maps it back to A's column.
      const std::size_t column =
          (l->Perm && pivot < l->n) ? static_cast<std::size_t>(static_cast<const int*>(l->Perm)[pivot]) : pivot;
      factorizeSeconds = secondsSince(start);
      throw SolverError("sparse Cholesky: matrix is not positive definite at column " + std::to_string(column) +
                        " (pivot " + std::to_string(pivot) + " of " + std::to_string(l->n) + ")");
    }
    if (!ok || c->status < CHOLMOD_OK) throwCholmodFailure(*c, "numeric factorization");
    const cholmod_factor* l = factor.get();
    if (l->is_super) {
      factorEntries = l->xsize;
    } else {
      const int* nz = static_cast<const int*>(l->nz);
      std::size_t total = 0;
      for (std::size_t j = 0; j < l->n; ++j) total += static_cast<std::size_t>(nz[j]);
      factorEntries = total;
    }
    factored = true;
    factorizeSeconds = secondsSince(start);
  }

  template <typename Scalar>
  Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> solve(const Scalar* data, Eigen::Index rows,
                                                              Eigen::Index cols) {
    if (!factored) throw SolverError("sparse Cholesky: solve() called without a successful factorization");
    if (xtype != xtypeOf<Scalar>()) {
      throw SolverError(std::string("sparse Cholesky: ") + (xtype == CHOLMOD_REAL ? "real" : "complex") +
                        " factorization used with a " + (xtype == CHOLMOD_REAL ? "complex" : "real") +
                        " right-hand side");
    }
    if (rows != size) {
      throw SolverError("sparse Cholesky: right-hand side has " + std::to_string(rows) + " rows, the matrix " +
                        std::to_string(size));
    }
    // A common of its own: CHOLMOD's solve keeps its workspace there and only reads the factor
    // (supernodal, or simplicial LL' as analyze() asks), so solves may run on several threads.
    CholmodCommon own;
    cholmod_common* c = own.get();
    Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> x(rows, cols);  // not yet written
    if (rows == 0 || cols == 0) return x;
    adviseHugePages(x.data(), sizeof(Scalar) * static_cast<std::size_t>(x.size()));
    Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> permuted;  // b in the reordered unknowns
    if (!order.empty()) {
      permuted.resize(rows, cols);
      for (Eigen::Index j = 0; j < cols; ++j) {
        const Scalar* column = data + static_cast<std::size_t>(j * rows);
        for (Eigen::Index k = 0; k < rows; ++k) permuted(k, j) = column[order[std::size_t(k)]];
      }
      data = permuted.data();
    }
    cholmod_dense b = viewDense(data, rows, cols);
    const ScopedBlasThreads scopedBlas(resolveBlasThreads(blasThreadsRequested()));
    noteBlasThreads(scopedBlas.threads());
    DensePtr result(cholmod_solve(CHOLMOD_A, factor.get(), &b, c), DenseDeleter{c});
    if (!result || c->status < CHOLMOD_OK) throwCholmodFailure(*c, "solve");
    const Scalar* r = static_cast<const Scalar*>(result->x);
    for (Eigen::Index j = 0; j < cols; ++j) {
      const Scalar* column = r + static_cast<std::size_t>(j) * result->d;
      if (order.empty()) {
        for (Eigen::Index i = 0; i < rows; ++i) x(i, j) = column[i];
      } else {
        for (Eigen::Index k = 0; k < rows; ++k) x(order[std::size_t(k)], j) = column[k];
      }
    }
    return x;
  }
};

SparseCholesky::SparseCholesky() : SparseCholesky(FactorizationKind::Auto) {}
SparseCholesky::SparseCholesky(FactorizationKind kind) : m_impl(std::make_unique<Impl>(kind)) {}
SparseCholesky::~SparseCholesky() = default;

void SparseCholesky::analyze(const Eigen::SparseMatrix<double>& lower, int blockSize, double factorizations) {
  requireSquare(lower, "analyze");
  Eigen::SparseMatrix<double> copy;
  m_impl->analyze(Impl::compressed(lower, copy), blockSize, factorizations);
}

void SparseCholesky::factorize(const Eigen::SparseMatrix<double>& lower) {
  requireSquare(lower, "factorize");
  Eigen::SparseMatrix<double> copy;
  m_impl->factorize(Impl::compressed(lower, copy));
}

Eigen::SparseMatrix<double> SparseCholesky::reorder(const Eigen::SparseMatrix<double>& lower,
                                                    std::vector<int>* newSlot) {
  Eigen::SparseMatrix<double> copy;
  return m_impl->reorder(Impl::compressed(lower, copy), newSlot);
}

const std::vector<int>& SparseCholesky::reorderedIndex() const noexcept { return m_impl->position; }

Eigen::VectorXd SparseCholesky::solve(const Eigen::VectorXd& b) const { return m_impl->solve(b.data(), b.rows(), 1); }

Eigen::MatrixXd SparseCholesky::solve(const Eigen::MatrixXd& b) const {
  return m_impl->solve(b.data(), b.rows(), b.cols());
}

void SparseCholesky::analyze(const Eigen::SparseMatrix<std::complex<double>>& lower, double factorizations) {
  requireSquare(lower, "analyze");
  Eigen::SparseMatrix<std::complex<double>> copy;
  m_impl->analyze(Impl::compressed(lower, copy), 1, factorizations);
}

void SparseCholesky::factorize(const Eigen::SparseMatrix<std::complex<double>>& lower) {
  requireSquare(lower, "factorize");
  Eigen::SparseMatrix<std::complex<double>> copy;
  m_impl->factorize(Impl::compressed(lower, copy));
}

Eigen::VectorXcd SparseCholesky::solve(const Eigen::VectorXcd& b) const { return m_impl->solve(b.data(), b.rows(), 1); }

Eigen::MatrixXcd SparseCholesky::solve(const Eigen::MatrixXcd& b) const {
  return m_impl->solve(b.data(), b.rows(), b.cols());
}

bool SparseCholesky::analyzed() const noexcept { return m_impl->factor != nullptr; }
double SparseCholesky::analyzeSeconds() const noexcept { return m_impl->analyzeSeconds; }
double SparseCholesky::factorizeSeconds() const noexcept { return m_impl->factorizeSeconds; }
std::size_t SparseCholesky::factorNonzeros() const noexcept { return m_impl->factorEntries; }
std::size_t SparseCholesky::analyzeCount() const noexcept { return m_impl->analyses; }
bool SparseCholesky::supernodal() const noexcept { return m_impl->factor && m_impl->factor->is_super; }
int SparseCholesky::blasThreads() const noexcept { return m_impl->blasThreads; }

}  // namespace unfurl::flatten::detail
