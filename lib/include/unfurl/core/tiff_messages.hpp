#pragma once
// libtiff opened with per-file message capture: its errors and warnings end up in our exception
// messages instead of on stderr. libtiff's handle type is declared opaquely (as tiffio.h does).

#include <filesystem>
#include <string>

typedef struct tiff TIFF;

namespace unfurl {

/// The first error and the first warning libtiff reported for one file.
struct TiffMessages {
  std::string error;
  std::string warning;
  /// The error, else the warning, else "libtiff gave no reason": for an exception message.
  std::string reason() const;
};

/// TIFFOpenExt with handlers that capture into `messages` (which must outlive the handle).
/// Returns nullptr when libtiff cannot open the file (the reason is in `messages`).
/// \throw OutOfMemoryError if libtiff cannot allocate its options.
TIFF* openTiffCapturing(const std::filesystem::path& path, const char* mode, TiffMessages* messages);

}  // namespace unfurl
