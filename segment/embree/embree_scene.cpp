#include "embree_scene.hpp"

#include "unfurl/core/error.hpp"

namespace unfurl::embree {

Device::Device(const std::string& config) {
  m_device = rtcNewDevice(config.empty() ? nullptr : config.c_str());
  if (!m_device) throw InternalError("Embree: cannot create a device");
  rtcSetDeviceErrorFunction(m_device, onError, &m_errors);
}

Device::~Device() {
  if (m_device) rtcReleaseDevice(m_device);
}

void Device::onError(void* user, RTCError code, const char* text) {
  auto* errors = static_cast<Errors*>(user);
  std::lock_guard<std::mutex> lock(errors->mutex);
  if (errors->message.empty()) {
    errors->message = "Embree error " + std::to_string(int(code)) + (text ? std::string(": ") + text : "");
  }
}

void Device::check(const std::string& what) {
  std::lock_guard<std::mutex> lock(m_errors.mutex);
  if (!m_errors.message.empty()) throw InternalError(what + ": " + m_errors.message);
}

Scene newScene(Device& device) {
  Scene scene(rtcNewScene(device.get()));
  if (!scene) {
    device.check("Embree scene");
    throw InternalError("Embree: cannot create a scene");
  }
  return scene;
}

void attachTriangles(Device& device, RTCScene scene, const segment::Mesh& mesh, const Vec3d& origin, unsigned id,
                     const std::string& name, NonFinite nonFinite) {
  RTCGeometry geometry = rtcNewGeometry(device.get(), RTC_GEOMETRY_TYPE_TRIANGLE);
  if (!geometry) {
    device.check("Embree geometry");
    throw InternalError("Embree: cannot create a geometry");
  }
  auto* vertices = static_cast<float*>(rtcSetNewGeometryBuffer(geometry, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                               3 * sizeof(float), mesh.vertexCount()));
  auto* indices = static_cast<unsigned*>(rtcSetNewGeometryBuffer(geometry, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                                 3 * sizeof(unsigned), mesh.faceCount()));
  if (!vertices || !indices) {
    rtcReleaseGeometry(geometry);
    device.check("Embree geometry buffers");
    throw OutOfMemoryError("Embree: cannot allocate the buffers of " + name);
  }
  for (std::size_t v = 0; v < mesh.vertexCount(); ++v) {
    const Vec3d& p = mesh.positions[v];
    if (!isFinite(p) && nonFinite == NonFinite::Refuse) {
      rtcReleaseGeometry(geometry);
      throw InvalidInputError(name + ": vertex " + std::to_string(v) + " has a non-finite coordinate");
    }
    const Vec3d q = isFinite(p) ? p - origin : Vec3d{};
    vertices[3 * v] = float(q.x);
    vertices[3 * v + 1] = float(q.y);
    vertices[3 * v + 2] = float(q.z);
  }
  for (std::size_t f = 0; f < mesh.faceCount(); ++f) {
    for (int k = 0; k < 3; ++k) indices[3 * f + std::size_t(k)] = unsigned(mesh.faces[f][std::size_t(k)]);
  }
  rtcCommitGeometry(geometry);
  rtcAttachGeometryByID(scene, geometry, id);
  rtcReleaseGeometry(geometry);
}

namespace {

struct BuildProgress {
  const Progress* progress = nullptr;
  const char* stage = "BVH";
};

// Returning false when cancelled makes Embree stop the build (the caller then checks).
bool onBuildProgress(void* user, double fraction) {
  const auto* b = static_cast<const BuildProgress*>(user);
  if (b->progress->cancelled()) return false;
  try {
    b->progress->report(fraction, b->stage);
  } catch (...) {
    return false;  // cancelled while reporting
  }
  return true;
}

}  // namespace

void commitScene(Device& device, RTCScene scene, const Progress& progress, const char* stage, const std::string& what) {
  BuildProgress build{&progress, stage};
  rtcSetSceneProgressMonitorFunction(scene, onBuildProgress, &build);
  {
    DenormalsOff denormals;
    rtcCommitScene(scene);
  }
  rtcSetSceneProgressMonitorFunction(scene, nullptr, nullptr);
  progress.check();
  device.check(what);  // a cancelled build reports an error too
}

std::string version() {
  const Device device("threads=1");
  const auto major = rtcGetDeviceProperty(device.get(), RTC_DEVICE_PROPERTY_VERSION_MAJOR);
  const auto minor = rtcGetDeviceProperty(device.get(), RTC_DEVICE_PROPERTY_VERSION_MINOR);
  const auto patch = rtcGetDeviceProperty(device.get(), RTC_DEVICE_PROPERTY_VERSION_PATCH);
  return std::to_string(major) + "." + std::to_string(minor) + "." + std::to_string(patch);
}

}  // namespace unfurl::embree
