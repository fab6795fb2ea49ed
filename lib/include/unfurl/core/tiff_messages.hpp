#pragma once
// libtiff opened with per-file message capture: its errors and warnings end up in our exception
// messages instead of on stderr. libtiff's handle type is declared opaquely (as tiffio.h does).

#include <cstdint>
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

/// Checks, before anything of the image's size is allocated, that the current directory's strips
/// (or tiles) can hold `decodedBytes`: each lies within the file of `fileSize` bytes, and the
/// decoded size is within the largest expansion of the codec (1 for uncompressed data, 64 for
/// PackBits, 4096 for LZW, 1032 for Deflate; other codecs are not bounded). Returns what is wrong
/// ("" when plausible), e.g. "the strips hold 64 bytes, too few for 3200000000 bytes of uncompressed
/// data", so that a header declaring a huge image in a small file fails fast.
std::string tiffStorageProblem(TIFF* tiff, std::uint64_t fileSize, std::uint64_t decodedBytes);

}  // namespace unfurl
