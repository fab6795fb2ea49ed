// Mass-spring flattening (see mass_spring.hpp): springs, projective-dynamics time steps with a
// constant Cholesky factorization per stage, and the unfurl / collide / relax stages.

#include "unfurl/flatten/mass_spring.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <Eigen/Eigenvalues>
#include <Eigen/SparseCore>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <queue>
#include <string>
#include <utility>
#include <vector>

#include "sparse_cholesky.hpp"
#include "unfurl/core/error.hpp"
#include "unfurl/flatten/uv_map.hpp"
#include "untangle.hpp"

namespace unfurl::flatten {

namespace {

using Clock = std::chrono::steady_clock;

double secondsSince(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

struct Spring {
  std::uint32_t i = 0, j = 0;
  double rest = 0.0;
  double k = 0.0;
};

// Springs plus, per vertex, the incident springs with the sign of the vertex in A_s = e_i − e_j
// (CSR), so right-hand sides are gathered per vertex in a fixed order.
struct SpringSystem {
  std::vector<Spring> springs;
  std::size_t edgeSprings = 0;  // springs[0, edgeSprings) are the edges
  std::vector<std::size_t> start;
  std::vector<std::uint32_t> incident;                                    // spring index × 2 + (1 if the vertex is j)
  std::vector<std::uint8_t> boundary;                                     // per vertex
  std::vector<std::vector<std::pair<std::uint32_t, double>>> neighbours;  // edge graph, for Dijkstra
  std::vector<std::vector<std::pair<std::uint32_t, double>>> boundaryNeighbours;  // along boundary edges
};

void checkOptions(const MassSpringOptions& o) {
  auto positive = [](double v) { return std::isfinite(v) && v > 0.0; };
  auto nonNegative = [](double v) { return std::isfinite(v) && v >= 0.0; };
  std::string bad;
  if (!positive(o.edgeStiffness))
    bad = "edgeStiffness must be > 0";
  else if (!nonNegative(o.bendStiffness))
    bad = "bendStiffness must be >= 0";
  else if (!positive(o.timeStep))
    bad = "timeStep must be > 0";
  else if (!(o.damping >= 0.0 && o.damping <= 1.0))
    bad = "damping must be in [0, 1]";
  else if (o.localGlobalIterations < 1)
    bad = "localGlobalIterations must be >= 1";
  else if (o.unfurlSteps < 0 || o.collideSteps < 0 || o.relaxIterations < 0)
    bad = "step counts must be >= 0";
  else if (!(o.unfurlRampFraction > 0.0 && o.unfurlRampFraction <= 1.0))
    bad = "unfurlRampFraction must be in (0, 1]";
  else if (!(o.endBand > 0.0 && o.endBand < 0.5))
    bad = "endBand must be in (0, 0.5)";
  else if (!(o.endTransverseRatio > 0.0 && o.endTransverseRatio <= 1.0))
    bad = "endTransverseRatio must be in (0, 1]";
  else if (!nonNegative(o.pinDepth))
    bad = "pinDepth must be >= 0";
  else if (!positive(o.pullFactor))
    bad = "pullFactor must be > 0";
  else if (!positive(o.pinWeight))
    bad = "pinWeight must be > 0";
  else if (!nonNegative(o.gravity))
    bad = "gravity must be >= 0";
  else if (!nonNegative(o.collideTolerance))
    bad = "collideTolerance must be >= 0";
  else if (!nonNegative(o.relaxTolerance))
    bad = "relaxTolerance must be >= 0";
  else if (!nonNegative(o.relaxAbsoluteEnergy))
    bad = "relaxAbsoluteEnergy must be >= 0";
  else if (!positive(o.relaxTimeStep))
    bad = "relaxTimeStep must be > 0";
  else if (o.untangleRings < 1 || o.untangleMaxRounds < 0)
    bad = "untangleRings must be >= 1 and untangleMaxRounds >= 0";
  else if (!nonNegative(o.degenerateAreaRatio))
    bad = "degenerateAreaRatio must be >= 0";
  if (!bad.empty()) throw InvalidInputError("flattenMassSpring: invalid options: " + bad);
}

// Validates the mesh and returns the per-vertex masses (1/3 of the incident face areas, divided by
// their mean).
void checkDegenerate(const segment::Mesh& mesh, double ratio);

std::vector<double> checkMeshAndMasses(const segment::Mesh& mesh, double degenerateRatio) {
  mesh.validate("mesh");
  if (mesh.faces.empty() || mesh.positions.empty()) throw InvalidInputError("mesh: empty mesh (no faces)");
  for (std::size_t v = 0; v < mesh.positions.size(); ++v) {
    if (!isFinite(mesh.positions[v])) {
      throw InvalidInputError("mesh: vertex " + std::to_string(v) + " has a non-finite position");
    }
  }
  std::vector<double> mass(mesh.vertexCount(), 0.0);
  for (std::size_t f = 0; f < mesh.faceCount(); ++f) {
    const segment::Face& t = mesh.faces[f];
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) {
      throw InvalidInputError("mesh: face " + std::to_string(f) + " repeats a vertex");
    }
    const double a = segment::faceArea(mesh, f) / 3.0;
    for (int c = 0; c < 3; ++c) mass[t[c]] += a;
  }
  checkDegenerate(mesh, degenerateRatio);
  for (std::size_t v = 0; v < mass.size(); ++v) {
    if (mass[v] == 0.0)
      throw InvalidInputError("mesh: vertex " + std::to_string(v) + " is not used by any non-degenerate face");
  }
  double sum = 0.0;
  for (double m : mass) sum += m;
  if (!(std::isfinite(sum) && sum > 0.0)) throw InvalidInputError("mesh: total area is zero or not finite");
  const double mean = sum / double(mass.size());
  for (double& m : mass) m /= mean;
  return mass;
}

void checkDegenerate(const segment::Mesh& mesh, double ratio) {
  const double meanArea = segment::totalArea(mesh) / double(mesh.faceCount());
  for (std::size_t f = 0; f < mesh.faceCount(); ++f) {
    if (!(segment::faceArea(mesh, f) > ratio * meanArea)) {
      throw InvalidInputError("mesh: face " + std::to_string(f) + " is degenerate (area " +
                              std::to_string(segment::faceArea(mesh, f)) + ")");
    }
  }
}

SpringSystem buildSprings(const segment::Mesh& mesh, const MassSpringOptions& options) {
  struct HalfEdge {
    std::uint32_t a, b, opposite;
  };
  std::vector<HalfEdge> half;
  half.reserve(mesh.faceCount() * 3);
  for (const segment::Face& t : mesh.faces) {
    for (int c = 0; c < 3; ++c) {
      const std::uint32_t a = t[c], b = t[(c + 1) % 3];
      half.push_back({std::min(a, b), std::max(a, b), t[(c + 2) % 3]});
    }
  }
  std::sort(half.begin(), half.end(), [](const HalfEdge& x, const HalfEdge& y) {
    return x.a != y.a ? x.a < y.a : (x.b != y.b ? x.b < y.b : x.opposite < y.opposite);
  });
  SpringSystem sys;
  const std::size_t n = mesh.vertexCount();
  sys.boundary.assign(n, 0);
  sys.boundaryNeighbours.resize(n);
  std::vector<Spring> bends;
  auto dist = [&](std::uint32_t i, std::uint32_t j) { return norm(mesh.positions[i] - mesh.positions[j]); };
  for (std::size_t h = 0; h < half.size();) {
    std::size_t e = h + 1;
    while (e < half.size() && half[e].a == half[h].a && half[e].b == half[h].b) ++e;
    if (e - h > 2) {
      throw TopologyError("mesh: edge (" + std::to_string(half[h].a) + ", " + std::to_string(half[h].b) + ") has " +
                          std::to_string(e - h) + " faces (non-manifold)");
    }
    sys.springs.push_back({half[h].a, half[h].b, dist(half[h].a, half[h].b), options.edgeStiffness});
    if (e - h == 1) {
      sys.boundary[half[h].a] = sys.boundary[half[h].b] = 1;
      const double len = sys.springs.back().rest;
      sys.boundaryNeighbours[half[h].a].push_back({half[h].b, len});
      sys.boundaryNeighbours[half[h].b].push_back({half[h].a, len});
    } else if (options.bendingSprings && options.bendStiffness > 0.0 && half[h].opposite != half[h + 1].opposite) {
      const std::uint32_t c0 = half[h].opposite, c1 = half[h + 1].opposite;
      bends.push_back({c0, c1, dist(c0, c1), options.bendStiffness});
    }
    h = e;
  }
  sys.edgeSprings = sys.springs.size();
  sys.neighbours.resize(n);
  for (const Spring& s : sys.springs) {
    sys.neighbours[s.i].push_back({s.j, s.rest});
    sys.neighbours[s.j].push_back({s.i, s.rest});
  }
  sys.springs.insert(sys.springs.end(), bends.begin(), bends.end());

  sys.start.assign(n + 1, 0);
  for (const Spring& s : sys.springs) {
    ++sys.start[s.i + 1];
    ++sys.start[s.j + 1];
  }
  for (std::size_t v = 0; v < n; ++v) sys.start[v + 1] += sys.start[v];
  sys.incident.resize(sys.start[n]);
  std::vector<std::size_t> fill(sys.start.begin(), sys.start.end() - 1);
  for (std::size_t s = 0; s < sys.springs.size(); ++s) {
    sys.incident[fill[sys.springs[s].i]++] = std::uint32_t(2 * s);
    sys.incident[fill[sys.springs[s].j]++] = std::uint32_t(2 * s + 1);
  }
  return sys;
}

// Positions as an n × dim matrix (one row per vertex).
using Points = Eigen::MatrixXd;

double springEnergy(const SpringSystem& sys, const Points& x) {
  std::vector<double> e(sys.springs.size());
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, e.size(), 1024), [&](const tbb::blocked_range<std::size_t>& r) {
    for (std::size_t s = r.begin(); s != r.end(); ++s) {
      const Spring& sp = sys.springs[s];
      const double d = (x.row(sp.i) - x.row(sp.j)).norm() - sp.rest;
      e[s] = 0.5 * sp.k * d * d;
    }
  });
  double sum = 0.0;  // fixed order: identical for any thread count
  for (double v : e) sum += v;
  return sum;
}

// The constant matrix of a stage: diag(M/h² + pin weights) + Σ k_s A_sᵀ A_s (lower triangle).
Eigen::SparseMatrix<double> systemMatrix(const SpringSystem& sys, const std::vector<double>& diagonal) {
  const Eigen::Index n = Eigen::Index(diagonal.size());
  std::vector<Eigen::Triplet<double>> triplets;
  triplets.reserve(diagonal.size() + 3 * sys.springs.size());
  for (Eigen::Index v = 0; v < n; ++v) triplets.emplace_back(v, v, diagonal[std::size_t(v)]);
  for (const Spring& s : sys.springs) {
    triplets.emplace_back(s.i, s.i, s.k);
    triplets.emplace_back(s.j, s.j, s.k);
    triplets.emplace_back(std::max(s.i, s.j), std::min(s.i, s.j), -s.k);
  }
  Eigen::SparseMatrix<double> lower(n, n);
  lower.setFromTriplets(triplets.begin(), triplets.end());
  return lower;
}

// One local-global iteration: projects every spring of x onto its rest length (local), then
// solves for the new positions with rhs = base + Σ k_s A_sᵀ d_s (global).
Points localGlobal(const SpringSystem& sys, const detail::SparseCholesky& solver, const Points& x, const Points& base) {
  const Eigen::Index dim = x.cols();
  Points d(Eigen::Index(sys.springs.size()), dim);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, sys.springs.size(), 1024),
                    [&](const tbb::blocked_range<std::size_t>& r) {
                      for (std::size_t s = r.begin(); s != r.end(); ++s) {
                        const Spring& sp = sys.springs[s];
                        const Eigen::RowVectorXd diff = x.row(sp.i) - x.row(sp.j);
                        const double len = diff.norm();
                        if (len > 0.0) {
                          d.row(Eigen::Index(s)) = diff * (sp.k * sp.rest / len);
                        } else {
                          d.row(Eigen::Index(s)).setZero();
                          d(Eigen::Index(s), 0) = sp.k * sp.rest;  // any direction is optimal
                        }
                      }
                    });
  Points rhs = base;
  const std::size_t n = sys.start.size() - 1;
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 512), [&](const tbb::blocked_range<std::size_t>& r) {
    for (std::size_t v = r.begin(); v != r.end(); ++v) {
      for (std::size_t k = sys.start[v]; k < sys.start[v + 1]; ++k) {
        const std::uint32_t code = sys.incident[k];
        const Eigen::Index s = Eigen::Index(code >> 1);
        if (code & 1u) {
          rhs.row(Eigen::Index(v)) -= d.row(s);
        } else {
          rhs.row(Eigen::Index(v)) += d.row(s);
        }
      }
    }
  });
  return solver.solve(Eigen::MatrixXd(rhs));
}

// Multi-source Dijkstra over the edge graph.
std::vector<double> geodesicDistances(const SpringSystem& sys, const std::vector<std::uint32_t>& sources,
                                      std::vector<std::uint32_t>* parent = nullptr) {
  if (parent) parent->assign(sys.neighbours.size(), std::numeric_limits<std::uint32_t>::max());
  std::vector<double> dist(sys.neighbours.size(), std::numeric_limits<double>::infinity());
  using Item = std::pair<double, std::uint32_t>;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> queue;
  for (std::uint32_t s : sources) {
    dist[s] = 0.0;
    queue.push({0.0, s});
  }
  while (!queue.empty()) {
    const auto [d, v] = queue.top();
    queue.pop();
    if (d > dist[v]) continue;
    for (const auto& [w, len] : sys.neighbours[v]) {
      if (d + len < dist[w]) {
        dist[w] = d + len;
        if (parent) (*parent)[w] = v;
        queue.push({dist[w], w});
      }
    }
  }
  return dist;
}

// Boundary vertices at least (1 − band) × the largest boundary distance away.
std::vector<std::uint32_t> farBoundary(const SpringSystem& sys, const std::vector<double>& dist, double band) {
  double far = 0.0;
  for (std::size_t v = 0; v < dist.size(); ++v) {
    if (sys.boundary[v] && std::isfinite(dist[v])) far = std::max(far, dist[v]);
  }
  std::vector<std::uint32_t> set;
  for (std::size_t v = 0; v < dist.size(); ++v) {
    if (sys.boundary[v] && std::isfinite(dist[v]) && dist[v] >= (1.0 - band) * far) set.push_back(std::uint32_t(v));
  }
  return set;
}

// The part of an end set where the boundary runs across the distance field (|Δd| below `ratio` ×
// the edge length along some boundary edge): the end itself, without the sides leading to it.
std::vector<std::uint32_t> transversePart(const SpringSystem& sys, const std::vector<double>& dist,
                                          const std::vector<std::uint32_t>& set, double ratio) {
  std::vector<std::uint32_t> part;
  for (std::uint32_t v : set) {
    for (const auto& [w, len] : sys.boundaryNeighbours[v]) {
      if (std::abs(dist[v] - dist[w]) < ratio * len) {
        part.push_back(v);
        break;
      }
    }
  }
  return part.empty() ? set : part;
}

Eigen::RowVector3d centroid(const Points& x, const std::vector<std::uint32_t>& set) {
  Eigen::RowVector3d c = Eigen::RowVector3d::Zero();
  for (std::uint32_t v : set) c += x.row(v);
  return c / double(set.size());
}

struct PrincipalFrame {
  Eigen::RowVector3d center, axis, second, normal;  // right-handed: axis × second = normal
};

PrincipalFrame principalFrame(const Points& x, const std::vector<double>& mass) {
  double total = 0.0;
  Eigen::RowVector3d c = Eigen::RowVector3d::Zero();
  for (Eigen::Index v = 0; v < x.rows(); ++v) {
    c += mass[std::size_t(v)] * x.row(v);
    total += mass[std::size_t(v)];
  }
  c /= total;
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (Eigen::Index v = 0; v < x.rows(); ++v) {
    const Eigen::Vector3d d = (x.row(v) - c).transpose();
    cov += mass[std::size_t(v)] * d * d.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);  // ascending eigenvalues
  PrincipalFrame frame;
  frame.center = c;
  frame.normal = eig.eigenvectors().col(0).transpose();
  frame.axis = eig.eigenvectors().col(2).transpose();
  frame.second = frame.normal.cross(frame.axis);
  return frame;
}

void factorize(detail::SparseCholesky& solver, const Eigen::SparseMatrix<double>& lower) {
  solver.analyze(lower);
  solver.factorize(lower);
}

}  // namespace

const char* relaxStopName(RelaxStop stop) noexcept {
  switch (stop) {
    case RelaxStop::NotRun: return "not_run";
    case RelaxStop::Tolerance: return "tolerance";
    case RelaxStop::AbsoluteEnergy: return "absolute_energy";
    case RelaxStop::Stalled: return "stalled";
    case RelaxStop::IterationCap: return "iteration_cap";
  }
  return "unknown";
}

MassSpringResult flattenMassSpring(const segment::Mesh& mesh, const MassSpringOptions& options) {
  const auto t0 = Clock::now();
  checkOptions(options);
  const std::vector<double> mass = checkMeshAndMasses(mesh, options.degenerateAreaRatio);
  const SpringSystem sys = buildSprings(mesh, options);
  const std::size_t n = mesh.vertexCount();
  const Progress& progress = options.progress;

  MassSpringResult result;
  result.springs = sys.springs.size();
  result.bendingSprings = sys.springs.size() - sys.edgeSprings;

  double meanEdge = 0.0;
  for (std::size_t s = 0; s < sys.edgeSprings; ++s) meanEdge += sys.springs[s].rest;
  meanEdge /= double(sys.edgeSprings);

  Points x(Eigen::Index(n), 3);
  for (std::size_t v = 0; v < n; ++v) {
    x.row(Eigen::Index(v)) << mesh.positions[v].x, mesh.positions[v].y, mesh.positions[v].z;
  }
  const double h = options.timeStep;
  const double inertia = 1.0 / (h * h);
  const double keep = 1.0 - options.damping;
  Points velocity = Points::Zero(Eigen::Index(n), 3);

  // ---- Stage 1: unfurl.
  const auto tUnfurl = Clock::now();
  progress.report(0.0, "unfurl");
  if (options.unfurl && options.unfurlSteps > 0) {
    std::vector<std::uint32_t> boundaryVertices;
    for (std::size_t v = 0; v < n; ++v) {
      if (sys.boundary[v]) boundaryVertices.push_back(std::uint32_t(v));
    }
    if (boundaryVertices.empty()) throw TopologyError("mesh: no boundary (a closed surface cannot be unfurled)");
    // Two-sweep search for the ends, then sets refined with multi-source sweeps; each end keeps
    // only its part across the distance field (the sheet's end, not the sides next to it).
    auto end = [&](const std::vector<double>& dist) {
      return transversePart(sys, dist, farBoundary(sys, dist, options.endBand), options.endTransverseRatio);
    };
    const std::vector<std::uint32_t> first = farBoundary(sys, geodesicDistances(sys, {boundaryVertices[0]}), 0.0);
    std::vector<std::uint32_t> endB = end(geodesicDistances(sys, {first.front()}));
    const std::vector<std::uint32_t> endA = end(geodesicDistances(sys, endB));
    std::vector<std::uint32_t> parent;
    const std::vector<double> fromA = geodesicDistances(sys, endA, &parent);
    endB = end(fromA);
    double geodesic = 0.0;
    for (std::uint32_t v : endB) geodesic += fromA[v];
    geodesic /= double(endB.size());

    const Eigen::RowVector3d cA = centroid(x, endA), cB = centroid(x, endB);
    Eigen::RowVector3d axis = cB - cA;
    const double startDistance = axis.norm();
    if (startDistance > 0.0) {
      axis /= startDistance;
    } else {
      axis = principalFrame(x, mass).axis;
    }
    const double pull = options.pullFactor * geodesic - startDistance;  // total extra separation

    // Each end is a patch (its vertices within pinDepth mean edges of the end) that moves
    // rigidly: translated along the axis and turned about the end's own direction until the sheet
    // leaves it along the axis (+axis at end A, −axis at end B), so both ends agree on the sheet's
    // normal and the pulled sheet cannot keep a half twist.
    struct PinnedEnd {
      std::vector<std::uint32_t> vertices;
      Eigen::RowVector3d center, direction;
      double angle = 0.0, shift = 0.0;
    };
    auto makeEnd = [&](const std::vector<std::uint32_t>& set, const std::vector<double>& dist,
                       const Eigen::RowVector3d& center, const Eigen::RowVector3d& outward, double shift) {
      PinnedEnd e;
      e.center = center;
      e.shift = shift;
      Eigen::RowVector3d inner = Eigen::RowVector3d::Zero();
      std::size_t innerCount = 0;
      for (std::size_t v = 0; v < n; ++v) {
        if (dist[v] <= options.pinDepth * meanEdge) e.vertices.push_back(std::uint32_t(v));
        if (dist[v] <= 2.0 * options.pinDepth * meanEdge) {
          inner += x.row(Eigen::Index(v));
          ++innerCount;
        }
      }
      // The end's direction: principal axis of its points, made perpendicular to the axis.
      Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
      for (std::uint32_t v : set) {
        const Eigen::Vector3d d = (x.row(v) - center).transpose();
        cov += d * d.transpose();
      }
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
      Eigen::RowVector3d k = eig.eigenvectors().col(2).transpose();
      k -= k.dot(axis) * axis;
      const Eigen::RowVector3d tangent = inner / double(innerCount) - center;  // into the sheet
      Eigen::RowVector3d tp = tangent - tangent.dot(k.normalized()) * k.normalized();
      if (set.size() < 2 || k.norm() < 1e-9 || tp.norm() <= 0.0) return e;  // nothing to turn
      k.normalize();
      tp.normalize();
      const Eigen::RowVector3d target = (outward - outward.dot(k) * k).normalized();
      e.direction = k;
      e.angle = std::atan2(k.dot(tp.cross(target)), tp.dot(target));
      return e;
    };
    const std::vector<double> fromB = geodesicDistances(sys, endB);
    std::vector<PinnedEnd> ends = {makeEnd(endA, fromA, cA, axis, -0.5 * pull),
                                   makeEnd(endB, fromB, cB, -axis, 0.5 * pull)};
    if (ends[0].angle != 0.0 && ends[1].angle != 0.0) {
      const Eigen::RowVector3d k = ends[0].direction;
      if (ends[1].direction.dot(k) < 0.0) {
        ends[1].direction = -ends[1].direction;
        ends[1].angle = -ends[1].angle;
      }
      // Total turning Θ of the sheet about k along a shortest path from A to B (a roll of 1.5
      // turns has |Θ| = 3π). Straight means Θ + φ_B − φ_A = 0; the atan2 angles only agree with
      // that modulo 2π, so the ends share the missing whole turns (unwinding the roll).
      std::uint32_t v = endB.front();
      for (std::uint32_t w : endB) {
        if ((x.row(w) - cB).squaredNorm() < (x.row(v) - cB).squaredNorm()) v = w;
      }
      std::vector<Eigen::RowVector3d> path;
      for (; v != std::numeric_limits<std::uint32_t>::max(); v = parent[v]) path.push_back(x.row(v));
      double turning = 0.0;
      Eigen::RowVector3d previous = Eigen::RowVector3d::Zero();
      for (std::size_t i = path.size() - 1; i > 0; --i) {  // from A to B
        Eigen::RowVector3d step = path[i - 1] - path[i];
        step -= step.dot(k) * k;
        if (step.norm() <= 0.0) continue;
        if (previous.norm() > 0.0) turning += std::atan2(k.dot(previous.cross(step)), previous.dot(step));
        previous = step;
      }
      const double total = turning + ends[1].angle - ends[0].angle;
      const double wholeTurns = std::round(total / (2.0 * kPi));
      // Each end keeps its direction modulo 2π: whole turns only, split as evenly as possible.
      const double turnsB = std::ceil(0.5 * wholeTurns), turnsA = wholeTurns - turnsB;
      ends[0].angle += 2.0 * kPi * turnsA;
      ends[1].angle -= 2.0 * kPi * turnsB;
      result.unfurlTurning = turning;
    }
    std::vector<std::int8_t> pinSide(n, 0);
    for (int side = 0; side < 2; ++side) {
      for (std::uint32_t v : ends[std::size_t(side)].vertices) pinSide[v] = std::int8_t(side + 1);
    }
    result.pinnedVertices = 0;
    for (std::size_t v = 0; v < n; ++v) result.pinnedVertices += pinSide[v] != 0;

    std::vector<double> diagonal(n);
    for (std::size_t v = 0; v < n; ++v) diagonal[v] = mass[v] * inertia;
    const double pinWeight = options.pinWeight * options.edgeStiffness;
    for (std::size_t v = 0; v < n; ++v) {
      if (pinSide[v]) diagonal[v] += pinWeight;
    }
    detail::SparseCholesky solver;
    factorize(solver, systemMatrix(sys, diagonal));
    const Points x0 = x;
    // Rodrigues rotation of p about unit k by angle a.
    auto rotate = [](const Eigen::RowVector3d& p, const Eigen::RowVector3d& k, double a) {
      return Eigen::RowVector3d(p * std::cos(a) + k.cross(p) * std::sin(a) + k * (k.dot(p) * (1.0 - std::cos(a))));
    };
    const int rampSteps = std::max(1, int(std::lround(options.unfurlRampFraction * options.unfurlSteps)));
    for (int step = 0; step < options.unfurlSteps; ++step) {
      const double t = std::min(1.0, double(step + 1) / double(rampSteps));
      const Points y = x + h * velocity;
      Points base(Eigen::Index(n), 3);
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1024), [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t v = r.begin(); v != r.end(); ++v) {
          const Eigen::Index i = Eigen::Index(v);
          base.row(i) = mass[v] * inertia * y.row(i);
          if (pinSide[v]) {
            const PinnedEnd& e = ends[std::size_t(pinSide[v] - 1)];
            const Eigen::RowVector3d local = x0.row(i) - e.center;
            const Eigen::RowVector3d turned = e.angle != 0.0 ? rotate(local, e.direction, t * e.angle) : local;
            base.row(i) += pinWeight * (e.center + turned + (t * e.shift) * axis);
          }
        }
      });
      Points next = y;
      for (int it = 0; it < options.localGlobalIterations; ++it) next = localGlobal(sys, solver, next, base);
      velocity = (keep / h) * (next - x);
      x = std::move(next);
      result.unfurlSteps = step + 1;
      progress.report(0.45 * double(step + 1) / double(options.unfurlSteps), "unfurl");
    }
  }
  result.energyAfterUnfurl = springEnergy(sys, x);
  result.unfurlSeconds = secondsSince(tUnfurl);

  // ---- Stage 2: collide with a frictionless plane.
  const auto tCollide = Clock::now();
  velocity.setZero();
  const PrincipalFrame frame = principalFrame(x, mass);
  {
    auto height = [&](Eigen::Index v) { return (x.row(v) - frame.center).dot(frame.normal); };
    double floor = std::numeric_limits<double>::infinity();
    for (Eigen::Index v = 0; v < x.rows(); ++v) floor = std::min(floor, height(v));
    if (options.collideSteps > 0) {
      std::vector<double> diagonal(n);
      for (std::size_t v = 0; v < n; ++v) diagonal[v] = mass[v] * inertia;
      detail::SparseCholesky solver;
      factorize(solver, systemMatrix(sys, diagonal));
      const Eigen::RowVector3d g = -(options.gravity * meanEdge) * frame.normal;
      const double tolerance = options.collideTolerance * meanEdge;
      for (int step = 0; step < options.collideSteps; ++step) {
        double top = 0.0;
        for (Eigen::Index v = 0; v < x.rows(); ++v) top = std::max(top, height(v) - floor);
        if (top <= tolerance) {
          result.collideSettled = true;
          break;
        }
        const Points y = (x + h * velocity).rowwise() + (h * h) * g;
        Points base(Eigen::Index(n), 3);
        for (std::size_t v = 0; v < n; ++v) base.row(Eigen::Index(v)) = mass[v] * inertia * y.row(Eigen::Index(v));
        Points next = y;
        for (int it = 0; it < options.localGlobalIterations; ++it) {
          next = localGlobal(sys, solver, next, base);
          // Contact: nothing crosses the plane (projection along its normal, frictionless).
          tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1024), [&](const tbb::blocked_range<std::size_t>& r) {
            for (std::size_t v = r.begin(); v != r.end(); ++v) {
              const Eigen::Index i = Eigen::Index(v);
              const double below = floor - (next.row(i) - frame.center).dot(frame.normal);
              if (below > 0.0) next.row(i) += below * frame.normal;
            }
          });
        }
        velocity = (keep / h) * (next - x);
        // Particles resting on the plane lose the normal part of their velocity.
        for (Eigen::Index v = 0; v < x.rows(); ++v) {
          const double hv = (next.row(v) - frame.center).dot(frame.normal) - floor;
          const double vn = velocity.row(v).dot(frame.normal);
          if (hv <= tolerance && vn < 0.0) velocity.row(v) -= vn * frame.normal;
        }
        x = std::move(next);
        result.collideSteps = step + 1;
        progress.report(0.45 + 0.1 * double(step + 1) / double(options.collideSteps), "collide");
      }
    }
  }
  result.collideSeconds = secondsSince(tCollide);

  // ---- Stage 3: expand/relax in the plane.
  const auto tRelax = Clock::now();
  Points p(Eigen::Index(n), 2);
  for (Eigen::Index v = 0; v < x.rows(); ++v) {
    const Eigen::RowVector3d d = x.row(v) - frame.center;
    p(v, 0) = d.dot(frame.axis);
    p(v, 1) = d.dot(frame.second);
  }
  // Orientation: mirror if most of the area is clockwise (the 3D front side faced away).
  {
    double signedArea = 0.0;
    for (const segment::Face& t : mesh.faces) {
      const Eigen::RowVector2d a = p.row(t[1]) - p.row(t[0]), b = p.row(t[2]) - p.row(t[0]);
      signedArea += a.x() * b.y() - a.y() * b.x();
    }
    if (signedArea < 0.0) {
      p.col(0) = -p.col(0);
      result.mirrored = true;
    }
  }
  result.energyAfterCollide = springEnergy(sys, p);
  double energy = result.energyAfterCollide;
  result.relaxEnergyHistory.push_back(energy);
  double scaleEnergy = 0.0;
  for (const Spring& s : sys.springs) scaleEnergy += s.k * s.rest * s.rest;
  const double absoluteStop = options.relaxAbsoluteEnergy * scaleEnergy;
  auto countFolds = [&](const Points& q) {
    std::size_t folds = 0;
    for (const segment::Face& t : mesh.faces) {
      const Eigen::RowVector2d a = q.row(t[1]) - q.row(t[0]), b = q.row(t[2]) - q.row(t[0]);
      folds += !(a.x() * b.y() - a.y() * b.x() > 0.0);
    }
    return folds;
  };
  result.flippedAfterCollide = countFolds(p);
  if (energy <= absoluteStop) {
    result.converged = true;
    result.relaxStop = RelaxStop::AbsoluteEnergy;
  }
  if (!result.converged && options.relaxIterations > 0) {
    const double hr = options.relaxTimeStep * h;
    const double proximal = 1.0 / (hr * hr);
    std::vector<double> diagonal(n);
    for (std::size_t v = 0; v < n; ++v) diagonal[v] = mass[v] * proximal;
    detail::SparseCholesky solver;
    factorize(solver, systemMatrix(sys, diagonal));
    for (int it = 0; it < options.relaxIterations; ++it) {
      Points base(Eigen::Index(n), 2);
      for (std::size_t v = 0; v < n; ++v) base.row(Eigen::Index(v)) = mass[v] * proximal * p.row(Eigen::Index(v));
      Points next = localGlobal(sys, solver, p, base);
      const double e = springEnergy(sys, next);
      if (!(e <= energy)) {  // rounding at the minimum (or NaN): keep the last iterate
        if (!std::isfinite(e)) throw SolverError("flattenMassSpring: relax stage produced non-finite positions");
        result.converged = true;
        result.relaxStop = RelaxStop::Stalled;
        break;
      }
      const double decrease = energy > 0.0 ? (energy - e) / energy : 0.0;
      p = std::move(next);
      energy = e;
      result.relaxEnergyHistory.push_back(energy);
      result.relaxIterations = it + 1;
      progress.report(0.55 + 0.45 * double(it + 1) / double(options.relaxIterations), "relax");
      if (decrease < options.relaxTolerance || energy <= absoluteStop) {
        result.converged = true;
        result.relaxStop = energy <= absoluteStop ? RelaxStop::AbsoluteEnergy : RelaxStop::Tolerance;
        break;
      }
    }
    if (!result.converged) result.relaxStop = RelaxStop::IterationCap;
  }
  result.flippedAfterRelax = countFolds(p);
  result.relaxSeconds = secondsSince(tRelax);

  result.uv.resize(n);
  for (std::size_t v = 0; v < n; ++v) {
    result.uv[v] = {p(Eigen::Index(v), 0), p(Eigen::Index(v), 1)};
    if (!isFinite(result.uv[v]))
      throw SolverError("flattenMassSpring: non-finite position at vertex " + std::to_string(v));
  }
  // ---- Stage 4: untangle what is still folded.
  if (options.untangle && result.flippedAfterRelax > 0) {
    const detail::UntangleReport u =
        detail::untangle(mesh, result.uv, options.untangleRings, options.untangleMaxRounds);
    result.untangleRounds = u.rounds;
    result.untangledVertices = u.movedVertices;
    for (std::size_t v = 0; v < n; ++v) p.row(Eigen::Index(v)) << result.uv[v].x, result.uv[v].y;
    energy = springEnergy(sys, p);
  }
  result.energy = energy;
  double sumSq = 0.0, maxError = 0.0;
  for (std::size_t s = 0; s < sys.edgeSprings; ++s) {
    const Spring& sp = sys.springs[s];
    const double rel = (norm(result.uv[sp.i] - result.uv[sp.j]) - sp.rest) / sp.rest;
    sumSq += rel * rel;
    maxError = std::max(maxError, std::abs(rel));
  }
  result.residual = std::sqrt(sumSq / double(sys.edgeSprings));
  result.maxEdgeError = maxError;
  for (std::size_t f = 0; f < mesh.faceCount(); ++f) {
    if (!(signedUvArea(mesh, result.uv, f) > 0.0)) ++result.flippedFaces;
  }
  progress.report(1.0, "relax");
  result.seconds = secondsSince(t0);
  return result;
}

}  // namespace unfurl::flatten
