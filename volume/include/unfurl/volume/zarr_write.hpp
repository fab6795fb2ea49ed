#pragma once
// Writing OME-Zarr (Zarr v2 arrays, OME-NGFF 0.4 "multiscales" metadata), streaming: volumes are
// fed slice by slice and written one slab of chunk-depth slices at a time per pyramid level, so
// memory is one slab per level, not the volume. Everything is written inside OUT.partial-XXXX
// (each chunk to a temporary name, then renamed) and the folder is renamed to OUT at the end: a
// failed or cancelled write leaves no store that looks complete.

#include <array>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "unfurl/core/progress.hpp"
#include "unfurl/volume/ingest.hpp"

namespace unfurl::volume {

enum class ZarrDtype { UInt8, UInt16, Float32 };

/// "uint8", "uint16", "float32". \throw InvalidInputError for anything else.
ZarrDtype zarrDtypeFromName(const std::string& name);
const char* zarrDtypeName(ZarrDtype dtype);

struct ZarrCompression {
  /// "none" (chunks stored raw, compressor null) or a Blosc compressor: "zstd", "lz4", "lz4hc",
  /// "zlib", "blosclz".
  std::string codec = "zstd";
  int level = 3;                ///< 0–9
  std::string shuffle = "bit";  ///< "none", "byte", "bit"
};

/// Parses "--compressor" text: "none", "zstd", "zstd:5", "lz4:1:byte" (codec[:level[:shuffle]]).
/// \throw InvalidInputError naming the part that is wrong.
ZarrCompression parseZarrCompression(const std::string& text);

struct ZarrVolumeOptions {
  int levels = 1;                          ///< pyramid levels including the full resolution (1–16)
  std::array<int, 3> chunks{64, 64, 64};   ///< z, y, x chunk shape (each 1–4096)
  ZarrCompression compression;
  ZarrDtype dtype = ZarrDtype::UInt8;
  double voxelSizeUm = 1.0;                ///< level 0; level k has 2^k times it
  bool overwrite = false;                  ///< replace an existing OUT (only once the new one is complete)
  std::string name;                        ///< multiscales "name" (default: the output's stem)
  int compressionThreads = 1;              ///< Blosc's internal threads
};

struct ZarrWriteResult {
  std::filesystem::path path;
  std::vector<std::array<int, 3>> levelDims;  ///< x, y, z per level
  std::uint64_t chunksWritten = 0;
  std::uint64_t bytesWritten = 0;  ///< chunk payloads on disk
  std::uint64_t bytesRaw = 0;      ///< the same uncompressed
};

/// Writes an OME-Zarr volume, fed one z-slice at a time (width × height floats, x fastest).
/// Level k+1 is the 2×2×2 mean of level k's stored values (rounded to nearest and clamped for
/// integer dtypes; a partial block at a far edge averages the voxels it has); level k's
/// dimensions are ceil(dims / 2^k). Arrays are "0", "1", ...; axes z, y, x in micrometer; chunk
/// keys use "/" (dimension_separator); edge chunks are stored whole (padded with fill value 0).
class ZarrVolumeWriter {
public:
  /// dims: x, y, z. \throw InvalidInputError for bad options, IoError if OUT exists (and
  /// !overwrite) or its folder is not writable.
  ZarrVolumeWriter(const std::filesystem::path& output, std::array<int, 3> dims, const ZarrVolumeOptions& options);
  ~ZarrVolumeWriter();  ///< without finish(): removes the partial folder
  ZarrVolumeWriter(const ZarrVolumeWriter&) = delete;
  ZarrVolumeWriter& operator=(const ZarrVolumeWriter&) = delete;

  /// The next slice (z = 0, 1, ... in order). Values are converted to the dtype (rounded to
  /// nearest and clamped for integers; NaN → 0).
  void addSlice(const float* slice);
  /// After the last slice: writes the remaining slabs and renames the folder into place.
  ZarrWriteResult finish();

private:
  struct Impl;
  std::unique_ptr<Impl> m_impl;
};

struct ZarrIngestResult {
  SourceInfo source;
  ZarrWriteResult zarr;
  int slicesRead = 0;
  double seconds = 0.0;
  std::vector<std::string> warnings;
};

/// `unfurl ingest SRC -o OUT.zarr`: a TIFF stack, NRRD or MetaImage (ingest.hpp's sources) into
/// OME-Zarr. Honours ingest.crop and ingest.voxelSizeUm; ingest.threshold and ingest.downsample
/// are refused (InvalidInputError: use levels for a pyramid). The dtype is the source's for
/// uint8 / uint16 sources, float32 otherwise (options.dtype is ignored). Progress stages: "read".
/// \throw InvalidInputError, IoError, CancelledError (leaving no OUT).
ZarrIngestResult ingestToZarr(const std::filesystem::path& source, const std::filesystem::path& output,
                              const IngestOptions& ingest, const ZarrVolumeOptions& options,
                              const Progress& progress = {});

}  // namespace unfurl::volume
