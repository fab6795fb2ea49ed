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

std::string tiffStorageProblem(TIFF* tiff, std::uint64_t fileSize, std::uint64_t decodedBytes) {
  const bool tiled = TIFFIsTiled(tiff) != 0;
  const char* kind = tiled ? "tiles" : "strips";
  const std::uint64_t count = tiled ? TIFFNumberOfTiles(tiff) : TIFFNumberOfStrips(tiff);
  if (count == 0) return std::string("no ") + kind;
  // Each strip's offset and byte count take at least 4 bytes each somewhere in the file (libtiff
  // chops a big uncompressed strip into rows, so a lying single strip shows up below instead).
  if (count > (std::uint64_t(1) << 20) && count > fileSize / 8) {
    return "declares " + std::to_string(count) + " " + kind + ", more than a file of " + std::to_string(fileSize) +
           " bytes can list";
  }
  std::uint16_t compression = COMPRESSION_NONE;
  TIFFGetFieldDefaulted(tiff, TIFFTAG_COMPRESSION, &compression);
  std::uint64_t ratio = 0, slack = 1024;  // 0: no bound known for the codec
  const char* codec = "";
  switch (compression) {
    case COMPRESSION_NONE: ratio = 1, slack = 0, codec = "uncompressed"; break;
    case COMPRESSION_PACKBITS: ratio = 64, codec = "PackBits"; break;
    case COMPRESSION_LZW: ratio = 4096, codec = "LZW"; break;
    case COMPRESSION_ADOBE_DEFLATE:
    case COMPRESSION_DEFLATE: ratio = 1032, codec = "Deflate"; break;
    default:
      // No ratio bound known; a scheme libtiff cannot decode would fail only after the image's
      // buffers are allocated.
      if (!TIFFIsCODECConfigured(compression)) {
        return "compression scheme " + std::to_string(compression) + " is not one this libtiff decodes";
      }
      break;
  }
  std::uint64_t stored = 0;
  for (std::uint64_t i = 0; i < count; ++i) {
    int error = 0;
    const std::uint64_t offset = TIFFGetStrileOffsetWithErr(tiff, std::uint32_t(i), &error);
    const std::uint64_t bytes = error ? 0 : TIFFGetStrileByteCountWithErr(tiff, std::uint32_t(i), &error);
    if (error) return std::string("cannot read the offsets of its ") + kind;
    if (offset > fileSize || bytes > fileSize - offset) {
      return std::string(tiled ? "tile " : "strip ") + std::to_string(i) + " (" + std::to_string(bytes) +
             " bytes at byte " + std::to_string(offset) + ") lies past the end of the file (" +
             std::to_string(fileSize) + " bytes)";
    }
    stored += bytes;
    if (ratio == 0 || stored >= (decodedBytes + ratio - 1) / ratio) return "";  // enough: stop early
  }
  if (ratio == 0 || stored * ratio + slack >= decodedBytes) return "";
  return "the " + std::string(kind) + " hold " + std::to_string(stored) + " bytes, too few for " +
         std::to_string(decodedBytes) + " bytes of " + codec + " data";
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
