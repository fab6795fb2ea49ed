#pragma once
// Internal: explicit control of the BLAS threads behind CHOLMOD (FlattenOptions::blasThreads).
//
// The BLAS is found at run time, with no link dependency on any of them: each optimized BLAS
// exports its own thread functions (OpenBLAS openblas_set_num_threads / openblas_get_num_threads,
// MKL mkl_set_num_threads / mkl_get_max_threads, BLIS bli_thread_set_num_threads /
// bli_thread_get_num_threads), looked up with dlsym in the process's global scope (where the BLAS
// CHOLMOD links lands). The reference BLAS and ATLAS have no thread control.
//
// The count is process-wide in every one of them (OpenBLAS-OpenMP and MKL: the calling thread's
// OpenMP setting), so SparseCholesky sets it only around each of its CHOLMOD calls and restores
// the previous value after: an embedding application keeps its own setting. Scopes may nest and
// overlap across threads; when the last one ends, the count the first one found is restored.
// The same holds for OpenMP's max-active-levels, which a scope of one thread sets to 0.

#include <string>

namespace unfurl::flatten::detail {

struct BlasLibrary {
  /// "openblas-pthreads", "openblas-openmp", "openblas-serial", "mkl", "blis", "atlas", or
  /// "unknown" (the reference BLAS, or one not recognized).
  std::string name = "unknown";
  bool optimized = false;     ///< any of the optimized ones (CHOLMOD's supernodal switch depends on it)
  bool controllable = false;  ///< its thread count can be read and set
};

/// The BLAS of this process (detected once).
const BlasLibrary& blasLibrary();

/// The BLAS's current thread count (OpenBLAS openblas_get_num_threads, MKL mkl_get_max_threads,
/// BLIS bli_thread_get_num_threads); 0 when it cannot be read.
int blasThreadCount();

/// Sets the BLAS thread count to `threads` for its lifetime and restores the previous count after.
/// threads = 1 also keeps OpenMP parallel regions on their calling thread (omp_set_max_active_levels
/// (0), restored after) when an OpenMP runtime is loaded: CHOLMOD built with OpenMP runs loops of
/// its supernodal factorization on a thread count fixed at its build (Debian's SuiteSparse 5.12).
/// threads ≤ 0, or a BLAS that cannot be controlled: nothing is changed.
class ScopedBlasThreads {
public:
  explicit ScopedBlasThreads(int threads);
  ~ScopedBlasThreads();
  ScopedBlasThreads(const ScopedBlasThreads&) = delete;
  ScopedBlasThreads& operator=(const ScopedBlasThreads&) = delete;
  int threads() const noexcept { return m_threads; }  ///< the count set (0: none)

private:
  int m_threads = 0;
  int m_previous = 0;
  bool m_serial = false;  // OpenMP regions kept on their thread
};

/// The thread count of one CHOLMOD call for FlattenOptions::blasThreads = `requested`: requested
/// itself if > 0; 0 (automatic): 1 (measured: blas_threads.cpp); −1, or a BLAS that cannot be
/// controlled: 0 (leave the count alone).
int resolveBlasThreads(int requested);

/// For its lifetime, the calling thread's CHOLMOD calls (SparseCholesky) use the BLAS thread count
/// `requested` (as FlattenOptions::blasThreads; without a scope: 0, automatic), and used() reports
/// the largest count they were set to. flatten() opens one per call.
class ScopedBlasRequest {
public:
  explicit ScopedBlasRequest(int requested);
  ~ScopedBlasRequest();
  ScopedBlasRequest(const ScopedBlasRequest&) = delete;
  ScopedBlasRequest& operator=(const ScopedBlasRequest&) = delete;
  int requested() const noexcept { return m_requested; }
  int used() const noexcept { return m_used; }  ///< 0: no CHOLMOD call, or the BLAS cannot be controlled

private:
  friend void noteBlasThreadsUsed(int threads) noexcept;
  int m_requested = 0;
  int m_used = 0;
  ScopedBlasRequest* m_outer = nullptr;
};

/// The calling thread's current request (0 when no ScopedBlasRequest is open).
int blasThreadsRequested() noexcept;
/// Records, in the calling thread's open requests, that a CHOLMOD call ran with `threads`.
void noteBlasThreadsUsed(int threads) noexcept;

}  // namespace unfurl::flatten::detail
