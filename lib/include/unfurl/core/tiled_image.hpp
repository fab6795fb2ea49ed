#pragma once
// Streaming tiled image writers (tiled TIFF / BigTIFF, tiled and multi-part tiled OpenEXR) and small readers for
// tests and tools. A writer holds an open temporary file "<dir>/.<name>.tmp-<pid>-<n>" and at most one tile
// of pixels: tiles are handed over in any order (each exactly once), commit() checks that every tile
// arrived and renames the finished file onto the target; destruction without commit() removes the
// temporary, so a cancelled or failed render leaves nothing.
//
// Tiles are square, tileSize × tileSize; tile (tx, ty) covers pixels [tx·T, min(W, (tx+1)·T)) ×
// [ty·T, min(H, (ty+1)·T)), row 0 = top. Edge tiles are given clipped; the writers pad them as the
// format needs. One channel (grey / "Y").
//
// Determinism: the same tiles in the same order give identical file bytes. Both formats store tiles
// in the order they were written (an index table points at them), so a different order gives a
// different file with identical pixels; the renderer writes from one serial in-order stage.
//
// Not thread-safe: one writer is used by one thread at a time (the renderer's serial write stage).

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "unfurl/core/image.hpp"

namespace unfurl {

/// How samples are stored. TIFF: UInt8, UInt16, Float32. EXR: Float16 (half), Float32.
enum class TileSampleType { UInt8, UInt16, Float32, Float16 };
enum class TiffCompression { None, Lzw, Deflate };
enum class ExrCompression { None, Zip, Piz };

/// Text stored with an image. TIFF: ImageDescription holds one JSON object with the key/values as
/// string members plus "description" (when not empty); Software = "unfurl <version>". EXR: each
/// key/value is a string attribute, the description is the standard "comments" attribute and
/// "software" = "unfurl <version>".
struct ImageMetadata {
  std::string description;
  std::map<std::string, std::string> values;  ///< sorted: deterministic output
};

/// Limits checked before anything is created: width, height ≥ 1 and ≤ 2^31 − 1, at most
/// kMaxTiledPixels pixels and kMaxTiles tiles; tileSize a multiple of 16 in [16, 4096].
inline constexpr std::int64_t kMaxTiledPixels = std::int64_t(1) << 38;
inline constexpr std::int64_t kMaxTiles = std::int64_t(1) << 24;

struct TiledTiffOptions {
  int tileSize = 256;
  int channels = 1;  ///< only 1 is supported
  TileSampleType sampleType = TileSampleType::UInt16;
  TiffCompression compression = TiffCompression::Deflate;
  /// Classic TIFF addresses at most 4 GB: BigTIFF is used when tiffNeedsBigTiff() says the file may
  /// exceed that (worst-case compressed size), or always when this is set.
  bool forceBigTiff = false;
  ImageMetadata metadata;
};

/// True when a file of this size and encoding may exceed classic TIFF's 4 GB (uncompressed padded
/// tiles × the codec's worst-case expansion + the tile tables + 1 MB).
bool tiffNeedsBigTiff(std::int64_t width, std::int64_t height, const TiledTiffOptions& options) noexcept;

/// A tiled TIFF being written: PHOTOMETRIC minisblack, SAMPLEFORMAT UINT / IEEEFP, horizontal
/// predictor (2) for integer LZW/Deflate and floating-point predictor (3) for float LZW/Deflate.
class TiledTiffWriter {
public:
  /// \throw InvalidInputError for bad sizes, tile size, channel count, sample type or metadata;
  /// IoError if the folder does not exist or the file cannot be created.
  TiledTiffWriter(std::filesystem::path path, std::int64_t width, std::int64_t height, TiledTiffOptions options);
  ~TiledTiffWriter();
  TiledTiffWriter(const TiledTiffWriter&) = delete;
  TiledTiffWriter& operator=(const TiledTiffWriter&) = delete;

  int tilesX() const noexcept;
  int tilesY() const noexcept;
  bool bigTiff() const noexcept;

  /// Writes tile (tx, ty): `data` holds its clipped width × height samples of the sample type, rows
  /// `rowStride` bytes apart (≥ clipped width × sample size).
  /// \throw InvalidInputError for a tile out of range, written twice, or a short rowStride;
  /// IoError if libtiff fails (the writer is then unusable and commit() fails).
  void writeTile(int tx, int ty, const void* data, std::size_t rowStride);
  /// \throw InvalidInputError naming the number of tiles never written (the temporary is removed);
  /// IoError if closing or renaming fails.
  void commit();

private:
  struct Impl;
  std::unique_ptr<Impl> m_impl;
};

struct TiledExrOptions {
  int tileSize = 256;
  int channels = 1;  ///< only 1 is supported: channel "Y"
  TileSampleType sampleType = TileSampleType::Float16;
  ExrCompression compression = ExrCompression::Zip;
  ImageMetadata metadata;
};

/// A tiled OpenEXR file being written (one level, LineOrder RANDOM_Y so tiles go to the file as
/// they come). Input samples are always float; Float16 files store them as half.
class TiledExrWriter {
public:
  /// \throw InvalidInputError for bad sizes, tile size, channel count, sample type or metadata (a
  /// key that names a standard header attribute); IoError if the file cannot be created.
  TiledExrWriter(std::filesystem::path path, std::int64_t width, std::int64_t height, TiledExrOptions options);
  ~TiledExrWriter();
  TiledExrWriter(const TiledExrWriter&) = delete;
  TiledExrWriter& operator=(const TiledExrWriter&) = delete;

  int tilesX() const noexcept;
  int tilesY() const noexcept;

  /// Writes tile (tx, ty): clipped width × height floats, rows `rowStride` bytes apart.
  void writeTile(int tx, int ty, const float* data, std::size_t rowStride);
  void commit();

private:
  struct Impl;
  std::unique_ptr<Impl> m_impl;
};

/// One part of a multi-part EXR file.
struct ExrPartOptions {
  std::string name;  ///< the part's "name" attribute: non-empty, unique in the file
  TileSampleType sampleType = TileSampleType::Float16;
  ExrCompression compression = ExrCompression::Zip;
  ImageMetadata metadata;  ///< as TiledExrOptions::metadata, per part
};

/// A multi-part tiled OpenEXR file being written (OpenEXR 2+ multi-part; every part a one-level
/// tiled image of the same size and tile size with one channel "Y", LineOrder RANDOM_Y). The tiles
/// of all parts go to the file in the order they are written, so the same calls give the same bytes.
/// Same temporary-file, commit and error rules as TiledExrWriter; commit() needs every tile of
/// every part. Memory: one tile.
class MultiPartExrWriter {
public:
  /// \throw InvalidInputError for bad sizes or tile size, no parts or more than 10000, an empty or
  /// repeated part name, a bad sample type or metadata key (naming the part); IoError if the file
  /// cannot be created.
  MultiPartExrWriter(std::filesystem::path path, std::int64_t width, std::int64_t height, int tileSize,
                     std::vector<ExrPartOptions> parts);
  ~MultiPartExrWriter();
  MultiPartExrWriter(const MultiPartExrWriter&) = delete;
  MultiPartExrWriter& operator=(const MultiPartExrWriter&) = delete;

  int partCount() const noexcept;
  int tilesX() const noexcept;
  int tilesY() const noexcept;

  /// Writes tile (tx, ty) of part `part`: clipped width × height floats, rows `rowStride` bytes apart.
  /// \throw InvalidInputError for a part or tile out of range, a tile written twice or a short
  /// rowStride; IoError if writing fails (the writer is then unusable).
  void writeTile(int part, int tx, int ty, const float* data, std::size_t rowStride);
  /// \throw InvalidInputError naming the first part with missing tiles (the temporary is removed);
  /// IoError if closing or renaming fails.
  void commit();

private:
  struct Impl;
  std::unique_ptr<Impl> m_impl;
};

/// What readTiffAsFloat found in a TIFF's first image.
struct TiffInfo {
  std::int64_t width = 0, height = 0;
  int tileWidth = 0, tileHeight = 0;  ///< 0 for a stripped file
  TileSampleType sampleType = TileSampleType::UInt8;
  TiffCompression compression = TiffCompression::None;
  bool bigTiff = false;
  std::string software;
  /// From ImageDescription: its JSON object's string members ("description" → description), or the
  /// whole text as description when it is not a JSON object.
  ImageMetadata metadata;
};

/// Reads a one-channel uint8 / uint16 / float32 TIFF (tiled or stripped) as float samples (values
/// unchanged: 65535 stays 65535). \throw IoError if missing or unreadable; InvalidInputError for an
/// unsupported layout; OutOfMemoryError beyond 2^28 pixels (a test and tool helper, not a streamer).
ImageF readTiffAsFloat(const std::filesystem::path& path, TiffInfo* info = nullptr);

struct ExrInfo {
  int parts = 1;     ///< parts in the file (1 for a single-part file)
  std::string name;  ///< the part's "name" attribute (empty for a single-part file without one)
  std::int64_t width = 0, height = 0;
  int tileWidth = 0, tileHeight = 0;  ///< 0 for a scanline file
  TileSampleType sampleType = TileSampleType::Float16;
  ExrCompression compression = ExrCompression::None;  ///< None also for codecs other than ZIP/PIZ
  std::string software;
  /// "comments" → description, "software" → software, other string attributes (but "name" and
  /// "type") → values.
  ImageMetadata metadata;
};

/// Reads the "Y" channel of part `part` (0-based, in file order) of an OpenEXR file, single- or
/// multi-part, as float. Same errors and limit as readTiffAsFloat; InvalidInputError for a part
/// out of range (naming the file's part count).
ImageF readExr(const std::filesystem::path& path, ExrInfo* info = nullptr, int part = 0);

}  // namespace unfurl
