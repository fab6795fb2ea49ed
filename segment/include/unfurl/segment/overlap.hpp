#pragma once
// Overlap between two surface segments in the same volume space: the points of A that also lie on
// B (their closest point on B within a tolerance, with agreeing face normals), sampled densely and
// evenly, each with its closest point on B; the overlap area measured on A and on B.
//
// A sample p of A (face fA) corresponds to the point q of B closest to p among the faces fB of B
// whose normal agrees with fA's (|n_A · n_B| ≥ cos(maxNormalAngleDeg), or n_A · n_B without
// ignoreOrientation; degenerate faces are skipped) when |p − q| ≤ tolerance and p does not lie
// beyond B's boundary: when q lies on a boundary edge or vertex of B (an edge with one face, or a
// non-manifold one), p − q must be along fB's normal (tangential part ≤ 1e-6 voxel); otherwise
// the sample lies past B's edge (the tolerance would otherwise add a tolerance-wide fringe around
// B to the overlap). Faces of B are looked up with Embree 3 point queries on a BVH of B (and of A
// for the measurement on B); the closest points are computed in double precision on the input
// coordinates, ties go to the lowest face index, so the result does not depend on the BVH.
//
// Sampling: a face of area α gets n = ⌈√α / spacing⌉ subdivisions per edge, i.e. n² congruent
// sub-triangles, and one sample at the centroid of each (offsetLattice: half-way to a corner): each sample stands for α
// / n² ≤ spacing² of area and the samples of a face sum to its area. The density follows the area only (a long sliver
// gets as few samples as a compact face of the same area).

#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "unfurl/core/math.hpp"
#include "unfurl/core/progress.hpp"
#include "unfurl/segment/mesh.hpp"

namespace unfurl::segment {

struct OverlapOptions {
  double tolerance = 2.0;           ///< voxels: the closest point on B must be at most this far
  double maxNormalAngleDeg = 30.0;  ///< normals (face normals) must agree within this angle
  bool ignoreOrientation = true;    ///< compare |n_A · n_B| (segments may be oriented oppositely)
  double spacing = 1.0;             ///< voxels between samples on A (even, deterministic sampling)
  /// Sample each sub-triangle half-way from its centroid to its first +u corner instead of at the
  /// centroid: a second lattice, offset by about half a spacing, none of whose points is a point of
  /// the default one (a held-out set for measurements of a fit made on the default lattice).
  bool offsetLattice = false;
  /// Samples on A plus samples on B above this are refused before any work (a spacing far below
  /// the mesh's scale); each correspondence takes about 120 bytes.
  std::size_t maxSamples = 100'000'000;
  Progress progress;  ///< stage "overlap"; cancellable
};

/// A point of A (face, barycentrics) and its closest point on B (face, barycentrics): apply any
/// parameterization of A / B to the barycentrics to get uv_A / uv_B.
struct Correspondence {
  Vec3d pointA, pointB;
  std::uint32_t faceA = 0, faceB = 0;
  std::array<double, 3> baryA{}, baryB{};  ///< weights of the face's corners faces[f][0..2]
  double distance = 0.0;                   ///< |pointA − pointB|
  double area = 0.0;                       ///< the area of A this sample stands for (voxels²)
};

struct OverlapResult {
  std::vector<Correspondence> correspondences;  ///< A → B, in a deterministic order (face of A, then lattice)
  double areaA = 0.0, areaB = 0.0;              ///< overlap area measured on A and on B (voxels²)
  double fractionA = 0.0, fractionB = 0.0;      ///< of each segment's total area
  double totalAreaA = 0.0, totalAreaB = 0.0;    ///< each segment's total area (voxels²)
  bool overlaps = false;                        ///< any correspondence at all
  std::size_t samplesA = 0;                     ///< samples taken on A
  std::size_t samplesB = 0;                     ///< samples taken on B (for areaB)
  double seconds = 0.0;
};

/// Non-overlapping segments give an empty result (overlaps = false), not an error. The same
/// result for any thread count.
/// \throw InvalidInputError for an invalid mesh (naming "segment A" or "segment B": a bad face
/// index, a non-finite vertex, no face of non-zero area) or bad options (non-finite or negative
/// tolerance, angle outside [0, 180], spacing ≤ 0, more samples than maxSamples); CancelledError.
OverlapResult findOverlap(const Mesh& a, const Mesh& b, const OverlapOptions& options = {});

/// uv at a face + barycentrics of a mesh's parameterization (uv per vertex).
/// \throw InvalidInputError if uv has not one entry per vertex or the face is out of range.
Vec2d interpolateUv(const Mesh& mesh, const std::vector<Vec2d>& uv, std::uint32_t face,
                    const std::array<double, 3>& bary);

}  // namespace unfurl::segment
