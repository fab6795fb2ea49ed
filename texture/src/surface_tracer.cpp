// SurfaceTracer: Embree 3 scene of triangle meshes, single rays and 8-wide packets.

#include "unfurl/texture/surface_tracer.hpp"

#include <cmath>
#include <string>

#include "embree_scene.hpp"  // Embree, through the internal target
#include "unfurl/core/error.hpp"

namespace unfurl::texture {

using embree::DenormalsOff;

struct SurfaceTracer::Impl {
  explicit Impl(const std::string& config) : device(config) {}
  embree::Device device;  // declared first: released after the scene
  embree::Scene scene;
  std::size_t surfaces = 0;
  float selfOffset = 0.25f;
};

SurfaceTracer::SurfaceTracer(const std::vector<const segment::Mesh*>& meshes, const SurfaceTracerOptions& options) {
  if (!(options.selfOffset >= 0.0) || !std::isfinite(options.selfOffset)) {
    throw InvalidInputError("SurfaceTracerOptions::selfOffset must be finite and >= 0");
  }
  m_impl = std::make_unique<Impl>(options.threads > 0 ? "threads=" + std::to_string(options.threads) : "");
  Impl& impl = *m_impl;
  impl.selfOffset = float(options.selfOffset);
  impl.surfaces = meshes.size();
  impl.scene = embree::newScene(impl.device);
  rtcSetSceneBuildQuality(impl.scene.get(), RTC_BUILD_QUALITY_HIGH);
  rtcSetSceneFlags(impl.scene.get(), RTC_SCENE_FLAG_ROBUST);
  for (std::size_t m = 0; m < meshes.size(); ++m) {
    const segment::Mesh& mesh = *meshes[m];
    if (mesh.faceCount() == 0) throw InvalidInputError("surface " + std::to_string(m) + " has no faces");
    embree::attachTriangles(impl.device, impl.scene.get(), mesh, Vec3d{}, unsigned(m), "surface " + std::to_string(m),
                            embree::NonFinite::Refuse);
  }
  // A cancelled build reports RTC_ERROR_CANCELLED; anything else is a failure.
  embree::commitScene(impl.device, impl.scene.get(), options.progress, "surface BVH", "Embree scene build");
}

SurfaceTracer::~SurfaceTracer() = default;

std::size_t SurfaceTracer::surfaceCount() const noexcept { return m_impl->surfaces; }

RayHit SurfaceTracer::trace(const Vec3d& origin, const Vec3d& direction, double maxDistance) const {
  RayHit hit;
  trace(&origin, &direction, 1, maxDistance, &hit);
  return hit;
}

void SurfaceTracer::trace(const Vec3d* origins, const Vec3d* directions, std::size_t count, double maxDistance,
                          RayHit* hits) const {
  DenormalsOff denormals;
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  const float tfar = float(maxDistance);
  for (std::size_t i = 0; i < count; ++i) {
    RayHit& out = hits[i];
    out = RayHit{};
    const Vec3d d = normalized(directions[i]);
    if (!isFinite(origins[i]) || d == Vec3d{} || !(tfar > m_impl->selfOffset)) continue;
    RTCRayHit rh{};
    rh.ray.org_x = float(origins[i].x);
    rh.ray.org_y = float(origins[i].y);
    rh.ray.org_z = float(origins[i].z);
    rh.ray.dir_x = float(d.x);
    rh.ray.dir_y = float(d.y);
    rh.ray.dir_z = float(d.z);
    rh.ray.tnear = m_impl->selfOffset;
    rh.ray.tfar = tfar;
    rh.ray.mask = 0xffffffffu;
    rh.ray.flags = 0;
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect1(m_impl->scene.get(), &context, &rh);
    if (rh.hit.geomID != RTC_INVALID_GEOMETRY_ID) {
      out.distance = rh.ray.tfar;
      out.surface = std::int32_t(rh.hit.geomID);
      out.face = std::int32_t(rh.hit.primID);
    }
  }
}

}  // namespace unfurl::texture
