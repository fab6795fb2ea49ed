#pragma once
// Internal: what the two Embree users (segment/overlap.cpp and texture/surface_tracer.cpp) share:
// the denormal mode Embree wants in querying threads, device error capture and a cancellable BVH
// build progress. Header-only; no Embree type leaves the .cpp files that include it.
#include <embree3/rtcore.h>
#include <pmmintrin.h>
#include <xmmintrin.h>

#include <mutex>
#include <string>

#include "unfurl/core/progress.hpp"

namespace unfurl::detail {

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

/// The first error a device reported (rtcSetDeviceErrorFunction(device, onDeviceError, &errors)).
struct DeviceErrors {
  std::mutex mutex;
  std::string message;
};

inline void onDeviceError(void* user, RTCError code, const char* text) {
  auto* errors = static_cast<DeviceErrors*>(user);
  std::lock_guard<std::mutex> lock(errors->mutex);
  if (errors->message.empty()) {
    errors->message = "Embree error " + std::to_string(int(code)) + (text ? std::string(": ") + text : "");
  }
}

/// rtcSetSceneProgressMonitorFunction(scene, onBuildProgress, &buildProgress): reports the build
/// under `stage`; returning false when cancelled makes Embree stop (the caller then checks).
struct BuildProgress {
  const Progress* progress = nullptr;
  const char* stage = "BVH";
};

inline bool onBuildProgress(void* user, double fraction) {
  const auto* b = static_cast<const BuildProgress*>(user);
  if (b->progress->cancelled()) return false;
  try {
    b->progress->report(fraction, b->stage);
  } catch (...) {
    return false;  // cancelled while reporting
  }
  return true;
}

}  // namespace unfurl::detail
