#include "unfurl/core/tiff_messages.hpp"

#include <tiffio.h>

#include <cstdarg>
#include <cstdio>

#include "unfurl/core/error.hpp"

namespace unfurl {
namespace {

void captureInto(std::string& target, const char* module, const char* format, va_list args) {
  if (!target.empty()) return;
  char text[512];
  std::vsnprintf(text, sizeof(text), format, args);
  target = (module && *module) ? std::string(module) + ": " + text : std::string(text);
}

int captureTiffError(TIFF*, void* userData, const char* module, const char* format, va_list args) {
  if (auto* messages = static_cast<TiffMessages*>(userData)) captureInto(messages->error, module, format, args);
  return 1;  // handled: libtiff's process-wide handler (stderr) is not called
}

int captureTiffWarning(TIFF*, void* userData, const char* module, const char* format, va_list args) {
  if (auto* messages = static_cast<TiffMessages*>(userData)) captureInto(messages->warning, module, format, args);
  return 1;
}

}  // namespace

std::string TiffMessages::reason() const {
  if (!error.empty()) return error;
  if (!warning.empty()) return warning;
  return "libtiff gave no reason";
}

TIFF* openTiffCapturing(const std::filesystem::path& path, const char* mode, TiffMessages* messages) {
  TIFFOpenOptions* options = TIFFOpenOptionsAlloc();
  if (!options) throw OutOfMemoryError(fileMessage(path, "cannot allocate libtiff options"));
  TIFFOpenOptionsSetErrorHandlerExtR(options, captureTiffError, messages);
  TIFFOpenOptionsSetWarningHandlerExtR(options, captureTiffWarning, messages);
  TIFF* tiff = TIFFOpenExt(path.c_str(), mode, options);
  TIFFOpenOptionsFree(options);
  return tiff;
}

}  // namespace unfurl
