#pragma once
// Internal target unfurl_embree: what the two Embree users (segment/src/overlap.cpp and
// texture/src/surface_tracer.cpp) share — a device that captures its first error, triangle meshes
// copied into a scene, a cancellable BVH build with progress, and the denormal mode Embree wants in
// querying threads. Embree's types appear only here and in those two .cpp files; this header is on
// no public include path (docs/ARCHITECTURE.md).
#include <embree3/rtcore.h>
#include <pmmintrin.h>
#include <xmmintrin.h>

#include <memory>
#include <mutex>
#include <string>

#include "unfurl/core/math.hpp"
#include "unfurl/core/progress.hpp"
#include "unfurl/segment/mesh.hpp"

namespace unfurl::embree {

/// Flush-to-zero / denormals-are-zero for the scope (Embree's recommendation for performance and
/// consistent results), restoring the thread's mode after.
class DenormalsOff {
public:
  DenormalsOff() : m_saved(_mm_getcsr()) {
    _MM_SET_FLUSH_ZERO_MODE(_MM_FLUSH_ZERO_ON);
    _MM_SET_DENORMALS_ZERO_MODE(_MM_DENORMALS_ZERO_ON);
  }
  ~DenormalsOff() { _mm_setcsr(m_saved); }
  DenormalsOff(const DenormalsOff&) = delete;
  DenormalsOff& operator=(const DenormalsOff&) = delete;

private:
  unsigned m_saved;
};

/// An Embree device that keeps the first error it reports. Thread safety: check() and the error
/// callback may run on several threads.
class Device {
public:
  /// `config` as rtcNewDevice takes it ("threads=2"; empty: Embree's defaults).
  /// \throw InternalError when Embree cannot create a device.
  explicit Device(const std::string& config = {});
  ~Device();
  Device(const Device&) = delete;
  Device& operator=(const Device&) = delete;

  RTCDevice get() const noexcept { return m_device; }
  /// \throw InternalError "<what>: <Embree's first error>" if the device reported one.
  void check(const std::string& what);

private:
  struct Errors {
    std::mutex mutex;
    std::string message;
  };
  static void onError(void* user, RTCError code, const char* text);
  RTCDevice m_device = nullptr;
  Errors m_errors;
};

struct SceneRelease {
  void operator()(RTCScene scene) const noexcept { rtcReleaseScene(scene); }
};
/// Owned by a unique_ptr: a constructor that throws (a cancelled build) still releases it.
using Scene = std::unique_ptr<RTCSceneTy, SceneRelease>;

/// A new empty scene. \throw InternalError (with the device's error) when Embree cannot make one.
Scene newScene(Device& device);

/// How attachTriangles treats a vertex with a non-finite coordinate.
enum class NonFinite {
  Refuse,  ///< InvalidInputError "<name>: vertex <v> has a non-finite coordinate"
  Zero,    ///< stored as `origin` (for vertices no face references, which callers checked)
};

/// Copies `mesh` into `scene` as triangle geometry `id`, every vertex as float(position − origin).
/// \throw OutOfMemoryError "Embree: cannot allocate the buffers of <name>"; InternalError when
/// Embree cannot create the geometry; InvalidInputError (NonFinite::Refuse).
void attachTriangles(Device& device, RTCScene scene, const segment::Mesh& mesh, const Vec3d& origin, unsigned id,
                     const std::string& name, NonFinite nonFinite);

/// Builds the scene's BVH, reporting progress under `stage`; a cancelled Progress stops the build.
/// \throw CancelledError (progress.check()), then InternalError "<what>: <Embree's error>".
void commitScene(Device& device, RTCScene scene, const Progress& progress, const char* stage, const std::string& what);

/// Embree's version as "major.minor.patch" (from a one-thread device).
/// \throw InternalError when Embree cannot create a device.
std::string version();

}  // namespace unfurl::embree
