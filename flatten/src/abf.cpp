// ABF (Sheffer & de Sturler 2001): Lagrange-Newton steps on the full KKT system
//     [ H   J1ᵀ  J2ᵀ ] [δα    ]     [∇_α L]
//     [ J1  0    0   ] [δλ_tri] = − [C_tri]
//     [ J2  0    0   ] [δλ2   ]     [C2   ]
// (angles + every multiplier), factored with a sparse LU each iteration (pattern analysed once).
// The iterates equal ABF++'s up to round-off; ABF++ only solves the same system faster.

#include "unfurl/flatten/abf.hpp"

#include <Eigen/SparseCore>
#include <Eigen/SparseLU>
#include <chrono>
#include <string>
#include <vector>

#include "abf_system.hpp"
#include "unfurl/core/error.hpp"

namespace unfurl::flatten {

AbfResult solveAnglesAbf(const segment::Mesh& mesh, const AbfOptions& options) {
  using SpMat = Eigen::SparseMatrix<double>;
  Eigen::SparseLU<SpMat, Eigen::COLAMDOrdering<int>> lu;
  bool analyzed = false;
  return detail::runAbfNewton(
      mesh, options, "ABF angles", false,
      [&](const detail::AbfSystem& s, const std::vector<double>& hessian, std::vector<double>& dAlpha,
          std::vector<double>& dLambdaTri, std::vector<double>& dLambda2, detail::AbfTimings& timings, bool) {
        const auto start = std::chrono::steady_clock::now();
        const std::size_t corners = 3 * s.faces;
        const std::size_t triBase = corners, vertexBase = corners + s.faces;
        const std::size_t n = vertexBase + 2 * s.interiorVertices;
        std::vector<Eigen::Triplet<double>> t;
        t.reserve(corners * 9 + 2 * s.faces);
        const auto add = [&](std::size_t r, std::size_t c, double v) {
          t.emplace_back(int(r), int(c), v);
          if (r != c) t.emplace_back(int(c), int(r), v);
        };
        for (std::size_t f = 0; f < s.faces; ++f) {
          for (int k = 0; k < 3; ++k) {
            const std::size_t c = 3 * f + k;
            add(c, c, hessian[c]);
            add(triBase + f, c, 1.0);
            if (const auto row = s.planarityRow(s.cornerVertex(c)); row >= 0)
              add(vertexBase + std::size_t(row), c, 1.0);
            if (const auto row = s.wheelRow(s.cornerVertex(3 * f + (k + 2) % 3)); row >= 0) {
              add(vertexBase + std::size_t(row), c, s.cotAlpha[c]);
            }
            if (const auto row = s.wheelRow(s.cornerVertex(3 * f + (k + 1) % 3)); row >= 0) {
              add(vertexBase + std::size_t(row), c, -s.cotAlpha[c]);
            }
          }
        }
        const auto size = static_cast<Eigen::Index>(n);
        SpMat kkt(size, size);
        kkt.setFromTriplets(t.begin(), t.end());  // sums duplicates (a corner in both wheels of one vertex)
        kkt.makeCompressed();
        auto phase = std::chrono::steady_clock::now();
        const auto lap = [&phase](double& into) {
          const auto now = std::chrono::steady_clock::now();
          into += std::chrono::duration<double>(now - phase).count();
          phase = now;
        };
        timings.assembly += std::chrono::duration<double>(phase - start).count();
        if (!analyzed) {
          lu.analyzePattern(kkt);
          analyzed = true;
          lap(timings.analysis);
        }
        lu.factorize(kkt);
        lap(timings.factorization);
        if (lu.info() != Eigen::Success)
          throw SolverError("ABF: sparse LU of the KKT system failed: " + lu.lastErrorMessage());
        Eigen::VectorXd rhs(size);
        for (std::size_t c = 0; c < corners; ++c) rhs[Eigen::Index(c)] = -s.gradAlpha[c];
        for (std::size_t f = 0; f < s.faces; ++f) rhs[Eigen::Index(triBase + f)] = -s.cTri[f];
        for (std::size_t i = 0; i < s.c2.size(); ++i) rhs[Eigen::Index(vertexBase + i)] = -s.c2[i];
        const Eigen::VectorXd x = lu.solve(rhs);
        if (lu.info() != Eigen::Success) throw SolverError("ABF: solving the KKT system failed");
        lap(timings.solve);
        dAlpha.assign(x.data(), x.data() + corners);
        dLambdaTri.assign(x.data() + triBase, x.data() + vertexBase);
        dLambda2.assign(x.data() + vertexBase, x.data() + n);
      });
}

}  // namespace unfurl::flatten
