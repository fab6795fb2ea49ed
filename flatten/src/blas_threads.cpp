// BLAS thread control (see blas_threads.hpp).
//
// Automatic choice (FlattenOptions::blasThreads = 0): 1 thread for every factor, the measured best
// on this 2-core machine. Simplicial factors never call the BLAS; for supernodal ones, ABF++ on the
// 1 M-face scroll sheet of bench/flatten_bench.cpp (Debian's OpenBLAS 0.3.21 pthreads behind
// CHOLMOD 3.0.14 of SuiteSparse 5.12, which also runs OpenMP loops in its supernodal
// factorization; an idle machine, wall / user / sys seconds, two runs each):
//   BLAS and OpenMP left alone (before this option, blasThreads = −1): 20.6 / 20.1 / 12.5
//   2 BLAS threads:                                                  20.3–20.7 / 20.0 / 12.3
//   1 BLAS thread, CHOLMOD's OpenMP loops on the calling thread too:   18.0–18.5 / 14.4 / 4.5
//   (2 BLAS threads with those OpenMP loops serialized, an experiment:  18.1–18.4 / 19.1 / 10.0)
// The two factorizations of the reduced system take 8.1 s on one thread against 9.7–10.1 s on two
// (7.9 s with the OpenMP loops serialized): its fronts are small (a 2D mesh: separators of about
// √n ≈ 10³ columns), and the extra threads mostly spin (the system time). BLAS 1 alone, with
// CHOLMOD's OpenMP threads left running, gains nothing (20.5 s, 6.5 s sys). One thread also never
// depends on TBB's concurrency (--threads) or on the machine's core count: OpenBLAS's threaded
// kernels round differently from its serial ones, and the map must not depend on --threads.

#include "blas_threads.hpp"

#include <dlfcn.h>

#include <algorithm>
#include <cstdint>
#include <mutex>

namespace unfurl::flatten::detail {
namespace {

using SetInt = void (*)(int);
using GetInt = int (*)();
using SetInt64 = void (*)(std::int64_t);  // BLIS: dim_t is a 64-bit integer by default
using GetInt64 = std::int64_t (*)();

template <typename F>
F lookUp(const char* symbol) {
  return reinterpret_cast<F>(dlsym(RTLD_DEFAULT, symbol));
}

/// The detected BLAS and its thread functions (one pair set, or none).
struct Blas {
  BlasLibrary library;
  SetInt setInt = nullptr;
  GetInt getInt = nullptr;
  SetInt64 setInt64 = nullptr;
  GetInt64 getInt64 = nullptr;

  // The OpenMP runtime (libgomp, libomp) when one is loaded: SuiteSparse built with OpenMP (Debian's)
  // runs loops of CHOLMOD's supernodal factorization on a thread count fixed at its build.
  SetInt setOmpLevels = nullptr;
  GetInt getOmpLevels = nullptr;

  int get() const {
    if (getInt) return getInt();
    if (getInt64) return int(getInt64());
    return 0;
  }
  void set(int threads) const {
    if (setInt) setInt(threads);
    if (setInt64) setInt64(threads);
  }
};

const Blas& blas() {
  static const Blas detected = [] {
    Blas b;
    if (lookUp<void*>("openblas_get_config")) {
      // openblas_get_parallel: 0 sequential build, 1 pthreads, 2 OpenMP.
      const auto parallel = lookUp<GetInt>("openblas_get_parallel");
      const int kind = parallel ? parallel() : 1;
      b.library.name = kind == 0 ? "openblas-serial" : kind == 2 ? "openblas-openmp" : "openblas-pthreads";
      b.library.optimized = true;
      if (kind != 0) {
        b.setInt = lookUp<SetInt>("openblas_set_num_threads");
        b.getInt = lookUp<GetInt>("openblas_get_num_threads");
      }
    } else if (lookUp<void*>("mkl_get_version") || lookUp<void*>("MKL_Get_Version")) {
      b.library.name = "mkl";
      b.library.optimized = true;
      b.setInt = lookUp<SetInt>("mkl_set_num_threads");
      b.getInt = lookUp<GetInt>("mkl_get_max_threads");
    } else if (lookUp<void*>("bli_info_get_version_str")) {
      b.library.name = "blis";
      b.library.optimized = true;
      b.setInt64 = lookUp<SetInt64>("bli_thread_set_num_threads");
      b.getInt64 = lookUp<GetInt64>("bli_thread_get_num_threads");
    } else if (lookUp<void*>("ATL_buildinfo")) {
      b.library.name = "atlas";
      b.library.optimized = true;
    }
    b.setOmpLevels = lookUp<SetInt>("omp_set_max_active_levels");
    b.getOmpLevels = lookUp<GetInt>("omp_get_max_active_levels");
    if (!b.setOmpLevels || !b.getOmpLevels) b.setOmpLevels = nullptr, b.getOmpLevels = nullptr;
    const bool pairInt = b.setInt && b.getInt, pairInt64 = b.setInt64 && b.getInt64;
    if (!pairInt) b.setInt = nullptr, b.getInt = nullptr;
    if (!pairInt64) b.setInt64 = nullptr, b.getInt64 = nullptr;
    b.library.controllable = pairInt || pairInt64;
    return b;
  }();
  return detected;
}

/// Nesting of the scopes over all threads: the outermost saves the count, the last one out restores it.
struct Nesting {
  std::mutex mutex;
  int depth = 0;
  int original = 0;
  int serialDepth = 0;  // scopes of one thread, which also keep OpenMP regions on their thread
  int originalLevels = 0;
};

Nesting& nesting() {
  static Nesting n;
  return n;
}

thread_local ScopedBlasRequest* t_request = nullptr;
thread_local int t_scopes = 0;  // ScopedBlasThreads open on this thread

}  // namespace

const BlasLibrary& blasLibrary() { return blas().library; }

int blasThreadCount() { return blas().library.controllable ? blas().get() : 0; }

ScopedBlasThreads::ScopedBlasThreads(int threads) {
  const Blas& b = blas();
  if (threads <= 0 || !b.library.controllable) return;
  Nesting& n = nesting();
  const std::lock_guard<std::mutex> lock(n.mutex);
  m_previous = b.get();
  ++t_scopes;
  if (n.depth++ == 0) n.original = m_previous;
  if (m_previous != threads) b.set(threads);
  m_threads = threads;
  // One thread: OpenMP regions run on the calling thread only (no active level allowed), so
  // CHOLMOD's own OpenMP loops do not start (and spin) threads either.
  if (threads == 1 && b.setOmpLevels) {
    if (n.serialDepth++ == 0) n.originalLevels = b.getOmpLevels();
    b.setOmpLevels(0);
    m_serial = true;
  }
}

ScopedBlasThreads::~ScopedBlasThreads() {
  if (m_threads == 0) return;
  const Blas& b = blas();
  Nesting& n = nesting();
  const std::lock_guard<std::mutex> lock(n.mutex);
  // The last scope out restores the count from before the first; a scope nested on the same
  // thread restores its outer one's. A scope that ends while another thread's is still open
  // leaves the count alone: it is that scope's now (concurrent solves ask for the same count).
  --t_scopes;
  if (--n.depth == 0) {
    if (b.get() != n.original) b.set(n.original);
  } else if (t_scopes > 0 && b.get() != m_previous) {
    b.set(m_previous);
  }
  if (m_serial && --n.serialDepth == 0) b.setOmpLevels(n.originalLevels);
}

int resolveBlasThreads(int requested) {
  if (!blas().library.controllable || requested < 0) return 0;
  return requested > 0 ? requested : 1;  // automatic: measured (see the top of the file)
}

ScopedBlasRequest::ScopedBlasRequest(int requested) : m_requested(requested), m_outer(t_request) { t_request = this; }

ScopedBlasRequest::~ScopedBlasRequest() { t_request = m_outer; }

int blasThreadsRequested() noexcept { return t_request ? t_request->requested() : 0; }

void noteBlasThreadsUsed(int threads) noexcept {
  for (ScopedBlasRequest* r = t_request; r; r = r->m_outer) r->m_used = std::max(r->m_used, threads);
}

}  // namespace unfurl::flatten::detail
