#pragma once
// Ray queries against a set of surface segments (Embree behind a pimpl): from a point on a sheet,
// how far along ±normal is the next surface — the neighbouring wrap — so that a neighbourhood can be
// clamped to stay inside the sheet, and the sheet spacing can be mapped.

#include <cstdint>
#include <limits>
#include <memory>
#include <vector>

#include "unfurl/core/math.hpp"
#include "unfurl/core/progress.hpp"
#include "unfurl/segment/mesh.hpp"

namespace unfurl::texture {

struct SurfaceTracerOptions {
  /// Hits closer than this to a ray's origin are ignored (voxels): the surface a ray starts on.
  double selfOffset = 0.25;
  int threads = 0;    ///< Embree build threads (0 = all cores)
  Progress progress;  ///< BVH build progress; cancelling stops the build (CancelledError)
};

struct RayHit {
  float distance = std::numeric_limits<float>::infinity();  ///< infinity: the ray missed
  std::int32_t surface = -1;                                ///< index of the mesh hit, −1 on a miss
  std::int32_t face = -1;                                   ///< face of that mesh
};

/// A BVH over one or more meshes (index space, voxels), built once in the constructor.
/// Thread safety: trace() is const and may be called from several threads at once.
class SurfaceTracer {
public:
  /// \throw InvalidInputError for a mesh with non-finite vertices or no faces; InternalError if
  /// Embree fails (with its message); CancelledError.
  explicit SurfaceTracer(const std::vector<const segment::Mesh*>& meshes, const SurfaceTracerOptions& options = {});
  ~SurfaceTracer();
  SurfaceTracer(const SurfaceTracer&) = delete;
  SurfaceTracer& operator=(const SurfaceTracer&) = delete;

  /// The first surface hit along origin + t·direction for t ∈ (selfOffset, maxDistance]
  /// (direction need not be unit; distances are in units of |direction| = 1 after normalizing).
  RayHit trace(const Vec3d& origin, const Vec3d& direction, double maxDistance) const;
  /// The same for `count` rays (origins[i], directions[i]); a non-finite origin or a zero
  /// direction gives a miss.
  void trace(const Vec3d* origins, const Vec3d* directions, std::size_t count, double maxDistance, RayHit* hits) const;

  std::size_t surfaceCount() const noexcept;

private:
  struct Impl;
  std::unique_ptr<Impl> m_impl;
};

}  // namespace unfurl::texture
