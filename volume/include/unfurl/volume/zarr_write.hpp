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
  int levels = 1;                         ///< pyramid levels including the full resolution (1–16)
  std::array<int, 3> chunks{64, 64, 64};  ///< z, y, x chunk shape (each 1–4096)
  ZarrCompression compression;
  ZarrDtype dtype = ZarrDtype::UInt8;
  double voxelSizeUm = 1.0;  ///< level 0; level k has 2^k times it
  /// x, y, z: the index (in the source's index space) of the store's first voxel, written as the
  /// level-0 OME translation (origin × voxel size), so that openZarrVolume places the voxels where
  /// the source had them (a crop keeps the scan's coordinates). Tools that ignore the translation
  /// see the store from its first voxel.
  std::array<int, 3> indexOrigin{0, 0, 0};
  bool overwrite = false;      ///< replace an existing OUT (only once the new one is complete)
  std::string name;            ///< multiscales "name" (default: the output's stem)
  int compressionThreads = 1;  ///< Blosc's internal threads
};

struct ZarrWriteResult {
  std::filesystem::path path;
  std::vector<std::array<int, 3>> levelDims;  ///< x, y, z per level
  std::array<int, 3> indexOrigin{0, 0, 0};    ///< ZarrVolumeOptions::indexOrigin as written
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

struct ZarrImageOptions {
  /// Chunk shape: layers, y, x (the layer count is ignored for a single image). Default as VC3D
  /// writes its layer stacks: every layer of a 128 × 128 tile in one chunk (the layer chunk is
  /// clamped to the layer count).
  std::array<int, 3> chunks{65536, 128, 128};
  /// Pyramid levels including the full resolution (1–16; fewer when the image is halved down to
  /// 1 × 1 first, see zarrImageLevels): level k+1 is the 2 × 2 (y, x) mean of level k's stored
  /// values (rounded to nearest and clamped for integers; a partial block at a far edge averages
  /// the pixels it has), every layer kept; a chunk's y and x sides must then be even.
  int levels = 1;
  ZarrCompression compression;
  ZarrDtype dtype = ZarrDtype::Float32;
  double pixelSizeUm = 1.0;     ///< y and x scale
  double layerSpacingUm = 1.0;  ///< z scale of a layer stack
  /// A JSON object (text) stored in .zattrs under "unfurl" (e.g. the render's options). Empty:
  /// none. 	hrow InvalidInputError if it is not a JSON object.
  std::string attributesJson;
  bool overwrite = false;
  std::string name;  ///< multiscales "name" (default: the output's stem)
  /// Several writers (processes) filling one store, e.g. a distributed render: empty (default):
  /// this writer's own OUT.partial-XXXX, checked and renamed by finish(). Otherwise the partial
  /// store all writers share: with sharedCreate the writer (one, first) creates the folder and
  /// writes the metadata (keeping chunks already there: a resumed run); without it the writer
  /// attaches to the existing folder and writes chunks only. Either way finish() neither checks
  /// that every pixel was written nor renames (publishZarrStore does, once all are done), and the
  /// destructor leaves the folder.
  std::filesystem::path sharedPartial;
  bool sharedCreate = false;
};

/// Renames a shared partial store (ZarrImageOptions::sharedPartial) onto `output` once every
/// writer is done. \throw IoError if output exists (and !overwrite) or the rename fails.
void publishZarrStore(const std::filesystem::path& partial, const std::filesystem::path& output, bool overwrite);

/// A rendered image as OME-Zarr (one level, array "0"): layers == 0 gives a 2-D array (axes y, x),
/// The levels a ZarrImageWriter of a width × height image writes when asked for `requested`:
/// level k is ceil(size / 2^k), and halving stops at 1 × 1.
int zarrImageLevels(int width, int height, int requested);

/// layers ≥ 1 a layer stack layers × height × width (axes z, y, x). Fed in blocks in any order
/// (e.g. render tiles, from several threads); each chunk is encoded and written (temporary name,
/// rename) as soon as all its pixels are in, so memory is the partially covered chunks only; with
/// levels, a finished chunk's 2 × 2 means go into the next level's chunk at once, which is written
/// when all of it is in.
/// finish() checks that every pixel was written and renames OUT.partial-XXXX to OUT.
class ZarrImageWriter {
public:
  ZarrImageWriter(const std::filesystem::path& output, int width, int height, int layers,
                  const ZarrImageOptions& options);
  ~ZarrImageWriter();  ///< without finish(): removes the partial folder
  ZarrImageWriter(const ZarrImageWriter&) = delete;
  ZarrImageWriter& operator=(const ZarrImageWriter&) = delete;

  /// Pixels [x0, x0 + w) × [y0, y0 + h) of layers [layer0, layer0 + layerCount): data is
  /// layerCount × h × w floats (x fastest). For a 2-D image layer0 = 0, layerCount = 1.
  /// 	hrow InvalidInputError for a block outside the image or a pixel written twice.
  void writeBlock(int x0, int y0, int w, int h, int layer0, int layerCount, const float* data);
  /// 	hrow InvalidInputError naming the first chunk with pixels never written.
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
