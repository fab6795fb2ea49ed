// Least Squares Conformal Maps with a free boundary and two pinned vertices.
//
// The energy. Each triangle T is laid out in its own 2D frame: q0 → p0 = (0, 0), q1 → p1 = (l, 0)
// with l = |q1 − q0|, q2 → p2 = (x, y) with x = (q2 − q0)·(q1 − q0) / l and
// y = |(q1 − q0) × (q2 − q0)| / l > 0, so (p0, p1, p2) is counter-clockwise exactly when the face
// is counter-clockwise seen from its front. Let e_i be the edge opposite corner i, taken
// counter-clockwise (e0 = p2 − p1, e1 = p0 − p2, e2 = p1 − p0), and A = l y / 2 the area. The
// gradient of the linear barycentric function of corner i is R90 e_i / (2A) (R90 = rotation by
// +90°), so for the map (u, v) with complex values U_i = u_i + i v_i and complex edges
// W_i = e_i.x + i e_i.y,
//     ∇v − R90 ∇u = (1 / 2A) Σ_i (u_i e_i + v_i R90 e_i)   ≅   (1 / 2A) Σ_i W_i U_i   (as a complex)
// and the conformal energy of T is
//     E_T = A/2 |∇v − R90 ∇u|² = |Σ_i W_i U_i|² / (8 A).
// So the least-squares rows of T are the real and imaginary parts of Σ_i W_i U_i / sqrt(8 A)
// (Lévy et al.'s rows up to a constant factor), and E = Σ_T E_T = |M x|², M the 2#T × 2#V matrix of
// those rows. Its normal matrix K = MᵀM, assembled per triangle from K_T = M_Tᵀ M_T, is
//     K_T[u_i, u_j] = K_T[v_i, v_j] = Re(conj(W_i) W_j) / (8A) = (e_i · e_j) / (8A)
//     K_T[u_i, v_j] = −Im(conj(W_i) W_j) / (8A) = −(e_i × e_j) / (8A)
// The real part is half the cotangent Laplacian (e_i · e_j / 2A = −cot θ_k for i ≠ j, θ_k the
// third corner's angle; its diagonal is minus its row sum since Σ e_i = 0). For the imaginary part,
// e_i × e_{i+1} = 2A for every i (cyclic), so K_T[u_i, v_{i+1}] = −1/4 and K_T[u_{i+1}, v_i] = +1/4
// exactly: these constants are used as such. Over an interior edge the two triangles traverse it in
// opposite directions and their ±1/4 cancel exactly, so u and v couple only along the boundary
// (−Σ_boundary (u_a v_b − u_b v_a)/2 = −A(U), the classic E_C = E_D − A(U)). Zero sums are kept
// out of the pattern (rounded ±1/4 from the rows would leave ~1e-17 residues on every edge).
//
// Orientation. A mirrored map has energy E_D + |A(U)| > E_D − |A(U)|, and mirroring v → −v keeps
// both pins (they lie on v = 0), so the minimizer is never mirrored: counter-clockwise faces get a
// positive signed UV area.
//
// The solve. Two vertices are pinned at (0, 0) and (d, 0), d their 3D distance; their 4 unknowns
// are eliminated: with x the free unknowns and b = −M_p x_p, the normal equations
// Mᵀ M x = Mᵀ b (K_ff x = −K_fp x_p) are SPD for a connected mesh. The rows are complex-linear in
// U = u + i v, so these real equations are exactly the real form of the Hermitian normal equations
// H U = F, H = Mᴴ M = L − i C (L = K_uu, C = K_uv, antisymmetric), F = Mᴴ b, and that is the form
// handed to CHOLMOD: half the unknowns and the fill of the mesh graph itself. Measured on a 1 M-face
// sheet (reference BLAS / OpenBLAS): analysis + factorization 8.2 s / 4.4 s, against 17 s / 15 s
// for the real 2n × 2n system (whose graph is two copies of the mesh glued along the boundary: its
// AMD fill is high enough that CHOLMOD also runs METIS, 7 s on its own), at a similar peak memory.
//
// Parallelism and determinism. Per-face coefficients are computed in parallel into a buffer; the
// matrix is then built column by column (in parallel over vertices), each column summing its
// face contributions in increasing face order: the result is bit-identical for any thread count.
//
// Angle-based variant (lscmFromAngles, the ABF/ABF++ reconstruction). A triangle with angles
// (a0, a1, a2) contributes the complex residual P2 − P0 − c (P1 − P0), c = (sin a1 / sin a2) e^{i a0}
// (law of sines: the triangle 0, 1, c has the angles a0 at 0 and, when a0 + a1 + a2 = π, a1 at 1
// and a2 at c). Its rows are Σ_i m_i U_i with m = (c − 1, −c, 1) — exactly Σ W_i U_i for that
// triangle (its edges opposite each corner) — weighted by 1 / sqrt(8 A_c), A_c = Im(c) / 2 its
// area. So each term is the conformal energy of the map from the triangle with the given angles
// (scale-invariant, hence independent of which corner is taken as the base), and the system is
// the same cotangent form as above with the cotangents of the given angles; the u-v part is again
// ±1/4 exactly, as Im(conj(m_i) m_{i+1}) = Im(c) = 2 A_c. For the numerics of c the corners are
// rotated (as Blender's LSCM does) so that the sine in the denominator is the largest of the three.

#include "unfurl/flatten/lscm.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_group.h>

#include <Eigen/SparseCore>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <complex>
#include <limits>
#include <numeric>
#include <string>
#include <utility>
#include <vector>

#include "blas_threads.hpp"
#include "flatten_topology.hpp"
#include "lscm_pins.hpp"
#include "lscm_system.hpp"
#include "sparse_cholesky.hpp"
#include "unfurl/core/error.hpp"
#include "unfurl/flatten/metrics.hpp"
#include "unfurl/segment/topology.hpp"

namespace unfurl::flatten {
namespace {

using Clock = std::chrono::steady_clock;
using detail::FaceWeights;
using detail::Incidence;
using detail::LscmSystem;
using segment::Face;
using segment::Mesh;
using Complex = std::complex<double>;

constexpr std::uint32_t kNone = detail::kNoVertex;
/// |K_T[u_i, v_{i+1}]|: the exact u-v coupling of a counter-clockwise triangle (see above).
constexpr double kQuarter = 0.25;
/// Vertices per task in the parallel loops (small enough for load balance, large enough that a
/// cancellation check per task costs nothing).
constexpr std::size_t kVertexGrain = 4096;
constexpr std::size_t kFaceGrain = 8192;

double secondsSince(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

/// The user's pins, validated.
std::array<std::uint32_t, 2> validatePins(const Mesh& mesh, const std::array<std::uint32_t, 2>& pins) {
  const std::size_t n = mesh.vertexCount();
  const auto [a, b] = pins;
  for (const std::uint32_t p : {a, b}) {
    if (p >= n) {
      throw InvalidInputError("lscm: pinned vertex " + std::to_string(p) + " is out of range (the mesh has " +
                              std::to_string(n) + " vertices)");
    }
  }
  if (a == b) throw InvalidInputError("lscm: the two pinned vertices must differ (both are " + std::to_string(a) + ")");
  if (!(norm(mesh.positions[a] - mesh.positions[b]) > 0.0)) {
    throw InvalidInputError("lscm: pinned vertices " + std::to_string(a) + " and " + std::to_string(b) +
                            " are at the same 3D position");
  }
  return {a, b};
}

/// One entry of a vertex's gathered row: neighbour j, Re part K[u_i, u_j], u-v part K[u_i, v_j].
struct RowEntry {
  std::uint32_t j;
  double re;
  double im;
};

/// Gathers vertex i's row of K (incl. the diagonal as j == i) from its incident faces, summing
/// in increasing face order; returns the entries sorted by j.
void gatherRow(const Mesh& mesh, const Incidence& inc, const std::vector<FaceWeights>& weights, std::uint32_t i,
               std::vector<RowEntry>& row) {
  row.clear();
  row.push_back({i, 0.0, 0.0});
  const auto add = [&row](std::uint32_t j, double re, double im) {
    for (RowEntry& e : row) {
      if (e.j == j) {
        e.re += re;
        e.im += im;
        return;
      }
    }
    row.push_back({j, re, im});
  };
  for (std::uint32_t c = inc.offsets[i]; c < inc.offsets[i + 1]; ++c) {
    const std::uint32_t f = inc.corners[c] / 3;
    const int k = static_cast<int>(inc.corners[c] % 3);
    const Face& face = mesh.faces[f];
    const FaceWeights& w = weights[f];
    const double wNext = w.w[(k + 2) % 3];  // edge (k, k+1) is opposite corner k+2
    const double wPrev = w.w[(k + 1) % 3];  // edge (k, k+2) is opposite corner k+1
    row[0].re -= wNext + wPrev;
    // Directed edge i → next gives K[u_i, v_next] = −1/4; edge prev → i gives K[u_i, v_prev] = +1/4.
    add(face[(k + 1) % 3], wNext, -kQuarter);
    add(face[(k + 2) % 3], wPrev, kQuarter);
  }
  std::sort(row.begin() + 1, row.end(), [](const RowEntry& a, const RowEntry& b) { return a.j < b.j; });
}

}  // namespace

namespace detail {

Incidence buildIncidence(const Mesh& mesh) {
  const std::size_t n = mesh.vertexCount();
  const std::size_t faceCount = mesh.faceCount();
  if (3 * faceCount >= std::size_t(kNone)) throw InvalidInputError("lscm: too many faces for 32-bit corner indices");
  Incidence inc;
  inc.offsets.assign(n + 1, 0);
  for (std::size_t f = 0; f < faceCount; ++f) {
    for (const std::uint32_t v : mesh.faces[f]) {
      if (v >= n) {
        throw InvalidInputError("lscm: face " + std::to_string(f) + " references vertex " + std::to_string(v) +
                                ", but the mesh has " + std::to_string(n) + " vertices");
      }
      ++inc.offsets[v + 1];
    }
  }
  for (std::size_t v = 0; v < n; ++v) {
    if (inc.offsets[v + 1] == 0) {
      throw InvalidInputError("lscm: vertex " + std::to_string(v) +
                              " is not referenced by any face (remove unreferenced vertices first)");
    }
    inc.offsets[v + 1] += inc.offsets[v];
  }
  inc.corners.resize(3 * faceCount);
  std::vector<std::uint32_t> fill(inc.offsets.begin(), inc.offsets.end() - 1);
  for (std::size_t f = 0; f < faceCount; ++f) {
    for (int k = 0; k < 3; ++k) inc.corners[fill[mesh.faces[f][k]]++] = static_cast<std::uint32_t>(3 * f + k);
  }
  return inc;
}

LscmSystem assembleLscm(const Mesh& mesh, const Incidence& inc, const std::vector<FaceWeights>& weights,
                        const std::array<std::uint32_t, 2>& pins, const std::array<Vec2d, 2>& pinUv,
                        const Progress& progress) {
  const std::size_t n = mesh.vertexCount();
  LscmSystem sys;
  sys.freeIndex.resize(n);
  std::uint32_t next = 0;
  for (std::size_t v = 0; v < n; ++v) sys.freeIndex[v] = (v == pins[0] || v == pins[1]) ? kNone : next++;
  const std::size_t nf = next;
  sys.freeCount = nf;
  if (nf >= std::size_t(std::numeric_limits<int>::max())) {
    throw InvalidInputError("lscm: too many vertices for 32-bit sparse indices");
  }
  const auto pinSlot = [&pins](std::uint32_t v) { return v == pins[0] ? 0 : (v == pins[1] ? 1 : -1); };
  const auto stored = [](const RowEntry& e) { return e.re != 0.0 || e.im != 0.0; };

  // Pass 1: entries per column (the diagonal and the free neighbours after it).
  std::vector<std::uint32_t> counts(nf, 0);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, kVertexGrain), [&](const tbb::blocked_range<std::size_t>& r) {
    if (progress.cancelled()) return;
    std::vector<RowEntry> row;
    for (std::size_t v = r.begin(); v != r.end(); ++v) {
      const std::uint32_t k = sys.freeIndex[v];
      if (k == kNone) continue;
      gatherRow(mesh, inc, weights, static_cast<std::uint32_t>(v), row);
      std::uint32_t count = 1;
      for (std::size_t e = 1; e < row.size(); ++e) {
        const std::uint32_t l = sys.freeIndex[row[e].j];
        if (l != kNone && l > k && stored(row[e])) ++count;
      }
      counts[k] = count;
    }
  });
  progress.check();

  Eigen::SparseMatrix<Complex>& m = sys.lower;
  m.resize(static_cast<Eigen::Index>(nf), static_cast<Eigen::Index>(nf));
  std::size_t total = 0;
  for (const std::uint32_t c : counts) total += c;
  if (total >= std::size_t(std::numeric_limits<int>::max())) {
    throw InvalidInputError("lscm: too many matrix entries for 32-bit sparse indices");
  }
  m.resizeNonZeros(static_cast<Eigen::Index>(total));
  int* outer = m.outerIndexPtr();
  int* inner = m.innerIndexPtr();
  Complex* values = m.valuePtr();
  outer[0] = 0;
  for (std::size_t c = 0; c < nf; ++c) outer[c + 1] = outer[c] + static_cast<int>(counts[c]);
  std::vector<std::uint32_t>().swap(counts);

  // Pass 2: values (rows sorted: free indices follow vertex order) and the right-hand side.
  sys.rhs.setZero(static_cast<Eigen::Index>(nf));
  sys.pinColumns.setZero(static_cast<Eigen::Index>(nf), 2);
  sys.pinBlock.setZero();
  std::array<double, 2> pinEnergy{0.0, 0.0};
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, kVertexGrain), [&](const tbb::blocked_range<std::size_t>& r) {
    if (progress.cancelled()) return;
    std::vector<RowEntry> row;
    for (std::size_t v = r.begin(); v != r.end(); ++v) {
      gatherRow(mesh, inc, weights, static_cast<std::uint32_t>(v), row);
      const std::uint32_t k = sys.freeIndex[v];
      if (k == kNone) {
        // A pin's part of x_pᵀ K_pp x_p: Σ_j re (P_v · P_j) + im (P_v.x P_j.y − P_v.y P_j.x) over pins j.
        const int slot = pinSlot(static_cast<std::uint32_t>(v));
        const Vec2d pv = pinUv[slot];
        double sum = 0.0;
        for (const RowEntry& e : row) {
          const int s = pinSlot(e.j);
          if (s < 0) continue;
          sum += e.re * dot(pv, pinUv[s]) + e.im * cross(pv, pinUv[s]);
          sys.pinBlock(slot, s) = Complex(e.re, -e.im);  // H[v, j] = conj(H[j, v])
        }
        pinEnergy[slot] = sum;
        continue;
      }
      int p = outer[k];
      inner[p] = static_cast<int>(k);
      values[p++] = Complex(row[0].re, 0.0);
      double fu = 0.0, fv = 0.0;
      for (std::size_t e = 1; e < row.size(); ++e) {
        const std::uint32_t l = sys.freeIndex[row[e].j];
        if (l == kNone) {
          // Pinned neighbour P: f_u −= K[u_k, u_j] P.x + K[u_k, v_j] P.y and
          // f_v −= K[v_k, v_j] P.y + K[v_k, u_j] P.x, with K[v_k, u_j] = −K[u_k, v_j].
          const int slot = pinSlot(row[e].j);
          const Vec2d q = pinUv[slot];
          sys.pinColumns(k, slot) = Complex(row[e].re, -row[e].im);
          fu -= row[e].re * q.x + row[e].im * q.y;
          fv -= row[e].re * q.y - row[e].im * q.x;
        } else if (l > k && stored(row[e])) {
          // H[l, k] = L_lk − i C_lk = re + i im (C antisymmetric: C_lk = −C_kl = −im).
          inner[p] = static_cast<int>(l);
          values[p++] = Complex(row[e].re, row[e].im);
        }
      }
      sys.rhs[k] = Complex(fu, fv);
    }
  });
  progress.check();
  sys.bb = pinEnergy[0] + pinEnergy[1];
  return sys;
}

}  // namespace detail

namespace {

/// The shared pipeline of both variants once the per-face weights are known: solves for each
/// candidate pin pair and keeps the best (see LscmOptions::pinChoice). `choose`: whether Best
/// means all candidates (lscm) or Farthest3d only (lscmFromAngles).
LscmResult solveWithWeights(const Mesh& mesh, Incidence inc, std::vector<FaceWeights> weights,
                            const LscmOptions& options, Clock::time_point start, double setupSeconds, bool choose) {
  const Progress& progress = options.progress;
  if (const std::size_t components = segment::faceComponents(mesh); components != 1) {
    throw TopologyError("lscm: the mesh has " + std::to_string(components) +
                        " connected components; flatten each one separately");
  }
  const std::vector<detail::BoundaryLoop> loops = detail::boundaryLoops(mesh);
  if (loops.empty()) throw TopologyError("lscm: the mesh is closed (no boundary edge); cut it open first");
  const std::vector<std::uint32_t>& loop = loops.front().vertices;  // the longest
  std::vector<detail::PinCandidate> candidates;
  bool spectral = false;  // whether the last candidate is the spectral map (placed by its pins)
  LscmPins choice = options.pinChoice;
  if (options.pins) {
    candidates.push_back({LscmPins::Given, validatePins(mesh, *options.pins)});
  } else {
    if (choice == LscmPins::Given) throw InvalidInputError("lscm: pinChoice Given needs LscmOptions::pins");
    if ((choice == LscmPins::Best || choice == LscmPins::Spectral) && !choose) choice = LscmPins::Farthest3d;
  }
  // The candidates of Best after its first (Farthest3d's pair, whose system is factored) and the
  // spectral setup are needed only after the factorization: they are found beside it.
  const auto listCandidates = [&] {
    if (options.pins) return;
    if (choice == LscmPins::Spectral) {
      // Farthest3d's pair only places the map.
      candidates = {{LscmPins::Spectral, detail::pinCandidates(mesh, LscmPins::Farthest3d, loop).front().pins}};
      spectral = true;
      return;
    }
    candidates = detail::pinCandidates(mesh, choice, loop);
    if (choice == LscmPins::Best && mesh.faceCount() > options.bestAllCandidatesMaxFaces && candidates.size() > 3) {
      candidates.resize(3);
    }
    if (choice == LscmPins::Best && options.bestTriesSpectral) {
      candidates.push_back({LscmPins::Spectral, candidates.front().pins});  // front: Farthest3d's pair
      spectral = true;
    }
  };
  const bool overlap = !options.pins && choice == LscmPins::Best;
  std::array<std::uint32_t, 2> base{};
  if (overlap) {
    base = detail::pinCandidates(mesh, LscmPins::Farthest3d, loop).front().pins;
  } else {
    listCandidates();
    base = candidates.front().pins;
  }
  // Every candidate on one factorization: the first pair's (the spectral map's reference pair is
  // Farthest3d's, the first pinned candidate's).
  const Progress factoring = progress.sub(0.0, 0.5);
  detail::PinnedLscm pinned(mesh, inc, weights, base, factoring);
  inc = Incidence{};  // assembled: 12 bytes per corner no longer needed (360 MB at 10 M faces)
  weights = {};
  detail::SpectralSetup setup;
  tbb::task_group beside;
  beside.run([&] {
    if (overlap) listCandidates();
    if (spectral) setup = detail::prepareSpectral(mesh, loops);
  });
  try {
    pinned.factor(factoring);
  } catch (...) {
    beside.wait();
    throw;
  }
  beside.wait();
  if (candidates.front().pins != base) throw SolverError("lscm: Best's first candidate is not Farthest3d's pair");
  // The base pair's map and the coupling first (one back-substitution: the spectral iteration
  // starts from them); then the other pairs' columns (one more) and every pinned map's metrics on
  // the second core, beside the spectral iteration. Progress is reported from this thread only.
  const std::size_t count = candidates.size(), pinnedCount = spectral ? count - 1 : count;
  std::vector<std::array<std::uint32_t, 2>> pairs;
  for (std::size_t i = 0; i < pinnedCount; ++i) pairs.push_back(candidates[i].pins);
  progress.report(0.5, "lscm: solving");
  std::vector<LscmResult> results;
  std::vector<DistortionMetrics> metrics(count);
  const auto solvePinned = [&] {
    results = pinned.solveAll(pairs);
    if (!choose) return;
    for (std::size_t i = 0; i < pinnedCount; ++i)
      metrics[i] = computeMetrics(mesh, results[i].uv, MetricsOptions{false});
  };
  if (!spectral) {
    solvePinned();
  } else {
    pinned.solveShared();
    const int blasRequest = detail::blasThreadsRequested();
    beside.run([&] {
      const detail::ScopedBlasRequest request(blasRequest);
      solvePinned();
    });
    LscmResult map;
    try {
      map = detail::solveSpectral(mesh, setup, pinned, options,
                                  progress.sub(0.5 + 0.5 * double(pinnedCount) / double(count), 1.0));
    } catch (...) {
      beside.wait();
      throw;
    }
    beside.wait();
    results.push_back(std::move(map));
    if (choose) metrics.back() = computeMetrics(mesh, results.back().uv, MetricsOptions{false});
  }
  LscmResult best;
  std::vector<LscmCandidate> solved;
  LscmSpectralSolve spectralSolve;
  std::size_t winner = 0;
  double assembly = setupSeconds + pinned.assemblySeconds(), factor = pinned.factorSeconds(), solve = 0.0;
  for (std::size_t i = 0; i < count; ++i) {
    const bool isSpectral = spectral && i + 1 == count;
    LscmResult& r = results[i];
    assembly += r.assemblySeconds;
    factor += r.factorSeconds;
    solve += r.solveSeconds;
    LscmCandidate c;
    c.strategy = candidates[i].strategy;
    c.pins = candidates[i].pins;
    c.energy = r.energy;
    if (isSpectral) {
      spectralSolve = r.spectral;
      c.iterations = r.spectral.iterations;
      c.converged = r.spectral.converged;
    }
    if (choose) {
      c.l2 = metrics[i].l2;
      c.flips = metrics[i].flips;
    }
    solved.push_back(c);
    const LscmCandidate& w = solved[winner];
    // Flip-free beats folded; otherwise the lower L2 (by more than a relative 1e-9) wins. Among
    // several candidates an unconverged spectral map is never kept.
    const bool eligible = count == 1 || c.converged;
    const bool better = i == 0 || (eligible && ((c.flips == 0 && w.flips > 0) ||
                                                ((c.flips == 0) == (w.flips == 0) && c.l2 < w.l2 * (1.0 - 1e-9))));
    if (better) {
      winner = i;
      best = std::move(r);
    }
  }
  best.pinStrategy = solved[winner].strategy;
  best.converged = solved[winner].converged;
  best.spectral = spectralSolve;
  best.candidates = std::move(solved);
  best.assemblySeconds = assembly;
  best.factorSeconds = factor;
  best.solveSeconds = solve;
  best.seconds = secondsSince(start);
  progress.report(1.0, "lscm: done");
  return best;
}

void requireFaces(const Mesh& mesh) {
  if (mesh.faceCount() == 0) throw InvalidInputError("lscm: the mesh has no faces");
}

/// The face's triangle in its own frame: p0 = (0, 0), p1 = (l, 0), p2 = (x, y), y ≥ 0.
struct LocalTriangle {
  double l, x, y;
};

LocalTriangle localFrame(const Mesh& mesh, std::size_t f) {
  const Face& face = mesh.faces[f];
  const Vec3d e1 = mesh.positions[face[1]] - mesh.positions[face[0]];
  const Vec3d e2 = mesh.positions[face[2]] - mesh.positions[face[0]];
  const double l = norm(e1);
  return {l, dot(e2, e1) / l, norm(cross(e1, e2)) / l};
}

}  // namespace

const char* lscmPinsName(LscmPins pins) noexcept {
  switch (pins) {
    case LscmPins::Best: return "best";
    case LscmPins::Farthest3d: return "farthest-3d";
    case LscmPins::Geodesic: return "geodesic";
    case LscmPins::ArcHalfway: return "arc-halfway";
    case LscmPins::ArcHalfwayOther: return "arc-halfway-other";
    case LscmPins::CountHalfway: return "count-halfway";
    case LscmPins::Rotated: return "rotated";
    case LscmPins::Spectral: return "spectral";
    case LscmPins::Given: return "given";
  }
  return "unknown";
}

LscmPins lscmPinsFromName(const std::string& name) {
  for (const LscmPins p : {LscmPins::Best, LscmPins::Farthest3d, LscmPins::Geodesic, LscmPins::ArcHalfway,
                           LscmPins::ArcHalfwayOther, LscmPins::CountHalfway, LscmPins::Rotated, LscmPins::Spectral}) {
    if (name == lscmPinsName(p)) return p;
  }
  throw InvalidInputError("unknown LSCM pin choice '" + name +
                          "' (best, farthest-3d, geodesic, arc-halfway, arc-halfway-other, count-halfway, rotated, "
                          "spectral)");
}

LscmResult lscm(const Mesh& mesh, const LscmOptions& options) {
  const Clock::time_point start = Clock::now();
  requireFaces(mesh);
  options.progress.report(0.0, "lscm: assembling");
  Incidence inc = detail::buildIncidence(mesh);

  const std::size_t faceCount = mesh.faceCount();
  std::vector<FaceWeights> weights(faceCount);
  std::vector<char> bad(faceCount, 0);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, faceCount, kFaceGrain),
                    [&](const tbb::blocked_range<std::size_t>& r) {
                      if (options.progress.cancelled()) return;
                      for (std::size_t f = r.begin(); f != r.end(); ++f) {
                        const LocalTriangle t = localFrame(mesh, f);
                        const double eightArea = 4.0 * t.l * t.y;
                        if (!(eightArea > 0.0) || !std::isfinite(eightArea)) {
                          bad[f] = 1;
                          continue;
                        }
                        // Edges opposite each corner, counter-clockwise.
                        const Vec2d e[3] = {{t.x - t.l, t.y}, {-t.x, -t.y}, {t.l, 0.0}};
                        for (int k = 0; k < 3; ++k) {
                          weights[f].w[k] = dot(e[(k + 1) % 3], e[(k + 2) % 3]) / eightArea;
                        }
                      }
                    });
  options.progress.check();
  const auto badFace = std::find(bad.begin(), bad.end(), 1);
  if (badFace != bad.end()) {
    throw InvalidInputError("lscm: face " + std::to_string(badFace - bad.begin()) +
                            " is degenerate (zero or non-finite area)");
  }
  return solveWithWeights(mesh, std::move(inc), std::move(weights), options, start, secondsSince(start), true);
}

LscmResult lscmFromAngles(const Mesh& mesh, const std::vector<double>& angles, const LscmOptions& options) {
  const Clock::time_point start = Clock::now();
  requireFaces(mesh);
  const std::size_t faceCount = mesh.faceCount();
  if (angles.size() != 3 * faceCount) {
    throw InvalidInputError("lscmFromAngles: " + std::to_string(angles.size()) +
                            " angles given, expected 3 per face (" + std::to_string(3 * faceCount) + ")");
  }
  options.progress.report(0.0, "lscm: assembling");
  Incidence inc = detail::buildIncidence(mesh);

  std::vector<FaceWeights> weights(faceCount);
  std::vector<char> bad(faceCount, 0);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, faceCount, kFaceGrain),
                    [&](const tbb::blocked_range<std::size_t>& r) {
                      if (options.progress.cancelled()) return;
                      for (std::size_t f = r.begin(); f != r.end(); ++f) {
                        double a[3], s[3];
                        for (int k = 0; k < 3; ++k) {
                          a[k] = angles[3 * f + k];
                          s[k] = std::sin(a[k]);
                        }
                        if (!(a[0] > 0.0 && a[0] < kPi && a[1] > 0.0 && a[1] < kPi && a[2] > 0.0 && a[2] < kPi)) {
                          bad[f] = 1;
                          continue;
                        }
                        // Rotate the corners so that the largest sine is the denominator (corner
                        // r + 2): corner r plays the role of p0, r + 1 of p1, r + 2 of p2.
                        int rot = 0;
                        if (s[0] >= s[1] && s[0] >= s[2]) {
                          rot = 1;
                        } else if (s[1] >= s[2]) {
                          rot = 2;
                        }
                        const int i0 = rot, i1 = (rot + 1) % 3, i2 = (rot + 2) % 3;
                        const double ratio = s[i1] / s[i2];
                        const double cr = ratio * std::cos(a[i0]), ci = ratio * s[i0];
                        if (!(ci > 0.0) || !std::isfinite(cr)) {
                          bad[f] = 1;
                          continue;
                        }
                        // m = (c − 1, −c, 1) at corners (i0, i1, i2); ω² = 1 / (8 A_c) = 1 / (4 Im c).
                        const double mr[3] = {cr - 1.0, -cr, 1.0}, mi[3] = {ci, -ci, 0.0};
                        const double omega2 = 1.0 / (4.0 * ci);
                        const int corner[3] = {i0, i1, i2};
                        for (int p = 0; p < 3; ++p) {
                          // Entry between local corners q, t (the edge opposite local corner p).
                          const int q = (p + 1) % 3, t = (p + 2) % 3;
                          weights[f].w[corner[p]] = omega2 * (mr[q] * mr[t] + mi[q] * mi[t]);
                        }
                      }
                    });
  options.progress.check();
  const auto badFace = std::find(bad.begin(), bad.end(), 1);
  if (badFace != bad.end()) {
    const std::size_t f = static_cast<std::size_t>(badFace - bad.begin());
    throw InvalidInputError("lscmFromAngles: face " + std::to_string(f) + " has angles (" +
                            std::to_string(angles[3 * f]) + ", " + std::to_string(angles[3 * f + 1]) + ", " +
                            std::to_string(angles[3 * f + 2]) + "): each must lie in (0, pi)");
  }
  return solveWithWeights(mesh, std::move(inc), std::move(weights), options, start, secondsSince(start), false);
}

double conformalEnergy(const Mesh& mesh, const std::vector<Vec2d>& uv) {
  if (uv.size() != mesh.vertexCount()) {
    throw InvalidInputError("conformalEnergy: " + std::to_string(uv.size()) + " uvs for " +
                            std::to_string(mesh.vertexCount()) + " vertices");
  }
  double total = 0.0;
  for (std::size_t f = 0; f < mesh.faceCount(); ++f) {
    const Face& face = mesh.faces[f];
    const LocalTriangle t = localFrame(mesh, f);
    const double area = 0.5 * t.l * t.y;
    if (!(area > 0.0)) continue;  // a degenerate triangle has no area to carry energy
    // Gradients in the local frame: g·(p1 − p0) = f1 − f0 and g·(p2 − p0) = f2 − f0.
    const Vec2d d1 = uv[face[1]] - uv[face[0]], d2 = uv[face[2]] - uv[face[0]];
    const double ux = d1.x / t.l, uy = (d2.x - t.x * ux) / t.y;
    const double vx = d1.y / t.l, vy = (d2.y - t.x * vx) / t.y;
    // ∇v − R90 ∇u = (v_x + u_y, v_y − u_x).
    const double a = vx + uy, b = vy - ux;
    total += 0.5 * area * (a * a + b * b);
  }
  return total;
}

}  // namespace unfurl::flatten
