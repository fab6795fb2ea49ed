// SurfaceTracer: Embree 3 scene of triangle meshes, single rays and 8-wide packets.

#include "unfurl/texture/surface_tracer.hpp"

#include <embree3/rtcore.h>

#include <cmath>
#include <mutex>
#include <string>

#include "embree_support.hpp"
#include "unfurl/core/error.hpp"

namespace unfurl::texture {

using unfurl::detail::DenormalsOff;
using unfurl::detail::DeviceErrors;
using unfurl::detail::onBuildProgress;
using unfurl::detail::onDeviceError;

struct SurfaceTracer::Impl {
  DeviceErrors errors;
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  std::size_t surfaces = 0;
  float selfOffset = 0.25f;

  ~Impl() {
    if (scene) rtcReleaseScene(scene);
    if (device) rtcReleaseDevice(device);
  }

  void check(const char* what) {
    std::lock_guard<std::mutex> lock(errors.mutex);
    if (!errors.message.empty()) throw InternalError(std::string(what) + ": " + errors.message);
  }
};

SurfaceTracer::SurfaceTracer(const std::vector<const segment::Mesh*>& meshes, const SurfaceTracerOptions& options)
    : m_impl(std::make_unique<Impl>()) {
  if (!(options.selfOffset >= 0.0) || !std::isfinite(options.selfOffset)) {
    throw InvalidInputError("SurfaceTracerOptions::selfOffset must be finite and >= 0");
  }
  Impl& impl = *m_impl;
  impl.selfOffset = float(options.selfOffset);
  impl.surfaces = meshes.size();
  const std::string config = options.threads > 0 ? "threads=" + std::to_string(options.threads) : "";
  impl.device = rtcNewDevice(config.empty() ? nullptr : config.c_str());
  if (!impl.device) throw InternalError("Embree: cannot create a device");
  rtcSetDeviceErrorFunction(impl.device, onDeviceError, &impl.errors);
  impl.scene = rtcNewScene(impl.device);
  rtcSetSceneBuildQuality(impl.scene, RTC_BUILD_QUALITY_HIGH);
  rtcSetSceneFlags(impl.scene, RTC_SCENE_FLAG_ROBUST);
  for (std::size_t m = 0; m < meshes.size(); ++m) {
    const segment::Mesh& mesh = *meshes[m];
    if (mesh.faceCount() == 0) throw InvalidInputError("surface " + std::to_string(m) + " has no faces");
    RTCGeometry geometry = rtcNewGeometry(impl.device, RTC_GEOMETRY_TYPE_TRIANGLE);
    auto* vertices = static_cast<float*>(rtcSetNewGeometryBuffer(geometry, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                                 3 * sizeof(float), mesh.vertexCount()));
    auto* indices = static_cast<unsigned*>(rtcSetNewGeometryBuffer(geometry, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                                   3 * sizeof(unsigned), mesh.faceCount()));
    if (!vertices || !indices) {
      rtcReleaseGeometry(geometry);
      impl.check("Embree geometry buffers");
      throw OutOfMemoryError("Embree: cannot allocate the buffers of surface " + std::to_string(m));
    }
    for (std::size_t v = 0; v < mesh.vertexCount(); ++v) {
      const Vec3d& p = mesh.positions[v];
      if (!isFinite(p)) {
        rtcReleaseGeometry(geometry);
        throw InvalidInputError("surface " + std::to_string(m) + ": vertex " + std::to_string(v) +
                                " has a non-finite coordinate");
      }
      vertices[3 * v] = float(p.x);
      vertices[3 * v + 1] = float(p.y);
      vertices[3 * v + 2] = float(p.z);
    }
    for (std::size_t f = 0; f < mesh.faceCount(); ++f) {
      for (int k = 0; k < 3; ++k) indices[3 * f + std::size_t(k)] = unsigned(mesh.faces[f][std::size_t(k)]);
    }
    rtcCommitGeometry(geometry);
    rtcAttachGeometryByID(impl.scene, geometry, unsigned(m));
    rtcReleaseGeometry(geometry);
  }
  const Progress progress = options.progress;
  unfurl::detail::BuildProgress build{&progress, "surface BVH"};
  rtcSetSceneProgressMonitorFunction(impl.scene, onBuildProgress, &build);
  {
    DenormalsOff denormals;
    rtcCommitScene(impl.scene);
  }
  rtcSetSceneProgressMonitorFunction(impl.scene, nullptr, nullptr);
  progress.check();
  {
    std::lock_guard<std::mutex> lock(impl.errors.mutex);
    // A cancelled build reports RTC_ERROR_CANCELLED; anything else is a failure.
    if (!impl.errors.message.empty()) throw InternalError("Embree scene build: " + impl.errors.message);
  }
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
    rtcIntersect1(m_impl->scene, &context, &rh);
    if (rh.hit.geomID != RTC_INVALID_GEOMETRY_ID) {
      out.distance = rh.ray.tfar;
      out.surface = std::int32_t(rh.hit.geomID);
      out.face = std::int32_t(rh.hit.primID);
    }
  }
}

}  // namespace unfurl::texture
