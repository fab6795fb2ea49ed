#include "unfurl/texture/dependency_info.hpp"

#include <OpenEXR/OpenEXRConfig.h>
#include <embree3/rtcore.h>

#include <string>

#include "unfurl/core/error.hpp"

namespace unfurl::texture {

std::vector<DependencyVersion> dependencyVersions() {
  RTCDevice device = rtcNewDevice("threads=1");
  if (!device) throw InternalError("Embree: cannot create a device");
  const auto major = rtcGetDeviceProperty(device, RTC_DEVICE_PROPERTY_VERSION_MAJOR);
  const auto minor = rtcGetDeviceProperty(device, RTC_DEVICE_PROPERTY_VERSION_MINOR);
  const auto patch = rtcGetDeviceProperty(device, RTC_DEVICE_PROPERTY_VERSION_PATCH);
  rtcReleaseDevice(device);
  return {{"Embree", std::to_string(major) + "." + std::to_string(minor) + "." + std::to_string(patch)},
          {"OpenEXR", OPENEXR_VERSION_STRING}};
}

}  // namespace unfurl::texture
