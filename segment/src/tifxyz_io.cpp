// VC3D's tifxyz surface folders: x.tif, y.tif, z.tif (float32 grids), meta.json, optional mask.tif.
//
// Reading checks everything a wrong folder gets wrong in practice: sample types, equal sizes,
// finite values, and above all that meta.json's `scale` matches the grid step actually measured
// between neighbouring cells. Writing goes to a temporary sibling folder renamed into place.

#include <tiffio.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <system_error>
#include <vector>

#include "unfurl/core/atomic_file.hpp"
#include "unfurl/core/error.hpp"
#include "unfurl/core/log.hpp"
#include "unfurl/core/stream_reader.hpp"
#include "unfurl/core/tiff_messages.hpp"
#include "unfurl/segment/tifxyz.hpp"

namespace unfurl::segment {
namespace {

namespace fs = std::filesystem;

/// Grids larger than this are refused before anything is allocated (24 bytes per cell in memory).
constexpr std::uint64_t kMaxCells = std::uint64_t(1) << 30;
/// meta.json larger than this is not a tifxyz meta file.
constexpr std::uint64_t kMaxMetaBytes = std::uint64_t(16) << 20;
/// The scale check measures at most this many neighbour distances per direction (rows are sampled
/// evenly beyond that), which keeps it cheap on huge grids.
constexpr std::size_t kMaxStepSamples = std::size_t(1) << 21;
/// Strips written are about this many bytes.
constexpr std::size_t kWriteStripBytes = std::size_t(1) << 20;

std::string formatNumber(double value) {
  char text[32];
  std::snprintf(text, sizeof(text), "%.6g", value);
  return text;
}

std::string sizeText(std::uint64_t width, std::uint64_t height) {
  return std::to_string(width) + " x " + std::to_string(height);
}

void addWarning(std::vector<std::string>* warnings, std::string message) {
  if (warnings) {
    warnings->push_back(std::move(message));
  } else {
    logWarning(message);
  }
}

// --- libtiff with per-file error capture -----------------------------------------------------------

/// One single-channel TIFF image being read, row band by row band (strips or tiles).
/// Not thread-safe.
class TiffReader {
public:
  explicit TiffReader(fs::path path) : m_path(std::move(path)) {
    std::error_code ec;
    if (!fs::exists(m_path, ec)) throw IoError(fileMessage(m_path, "no such file"));
    if (fs::is_directory(m_path, ec)) throw IoError(fileMessage(m_path, "is a folder, expected a TIFF file"));
    if (std::FILE* probe = std::fopen(m_path.c_str(), "rb")) {
      std::fclose(probe);
    } else {
      throw IoError(fileMessage(m_path, std::string("cannot open: ") + std::strerror(errno)));
    }
    m_tiff = openTiffCapturing(m_path, "r", &m_messages);
    if (!m_tiff) throw InvalidInputError(fileMessage(m_path, "not a readable TIFF file: " + lastMessage()));
    std::uint32_t width = 0, height = 0;
    if (!TIFFGetField(m_tiff, TIFFTAG_IMAGEWIDTH, &width) || !TIFFGetField(m_tiff, TIFFTAG_IMAGELENGTH, &height) ||
        width == 0 || height == 0) {
      close();
      throw InvalidInputError(fileMessage(m_path, "TIFF has no image size (or an empty one)"));
    }
    m_width = width;
    m_height = height;
    TIFFGetFieldDefaulted(m_tiff, TIFFTAG_BITSPERSAMPLE, &m_bits);
    TIFFGetFieldDefaulted(m_tiff, TIFFTAG_SAMPLESPERPIXEL, &m_samples);
    TIFFGetFieldDefaulted(m_tiff, TIFFTAG_SAMPLEFORMAT, &m_format);
  }
  ~TiffReader() { close(); }
  TiffReader(const TiffReader&) = delete;
  TiffReader& operator=(const TiffReader&) = delete;

  const fs::path& path() const { return m_path; }
  std::uint32_t width() const { return m_width; }
  std::uint32_t height() const { return m_height; }
  std::uint16_t bits() const { return m_bits; }
  std::uint16_t samples() const { return m_samples; }
  std::uint16_t sampleFormat() const { return m_format; }
  std::string sizeString() const { return sizeText(m_width, m_height); }

  /// Checks that the strips or tiles can hold the image the header declares, before a buffer of its
  /// size is allocated. \throw InvalidInputError naming the file (a huge image in a small file).
  void checkStorage() const {
    const std::uint64_t bytes = std::uint64_t(m_width) * m_height * m_samples * ((m_bits + 7u) / 8u);
    std::error_code ec;
    const std::uint64_t fileSize = fs::file_size(m_path, ec);
    if (const std::string problem = tiffStorageProblem(m_tiff, ec ? 0 : fileSize, bytes); !problem.empty()) {
      throw InvalidInputError(
          fileMessage(m_path, "corrupt or truncated TIFF of " + sizeString() + " pixels: " + problem));
    }
  }

  /// "float32", "uint16", "int8", ... (with " x N channels" for several samples per pixel).
  std::string typeString() const {
    std::string kind = m_format == SAMPLEFORMAT_IEEEFP ? "float"
                       : m_format == SAMPLEFORMAT_INT  ? "int"
                       : m_format == SAMPLEFORMAT_UINT ? "uint"
                                                       : "format" + std::to_string(m_format) + "_";
    kind += std::to_string(m_bits);
    if (m_samples != 1) kind += " x " + std::to_string(m_samples) + " channels";
    return kind;
  }

  /// Decodes the image and calls fn(row, const T* values) for every row where wanted(row) is true;
  /// strips and tile rows without a wanted row are not decoded. T must match the sample type.
  template <typename T, typename Wanted, typename Fn>
  void forEachRow(Wanted&& wanted, Fn&& fn) {
    const std::size_t width = m_width;
    if (!TIFFIsTiled(m_tiff)) {
      std::uint32_t rowsPerStrip = 0;
      TIFFGetFieldDefaulted(m_tiff, TIFFTAG_ROWSPERSTRIP, &rowsPerStrip);
      if (rowsPerStrip == 0 || rowsPerStrip > m_height) rowsPerStrip = m_height;
      std::vector<T> strip(std::size_t(rowsPerStrip) * width);
      for (std::uint32_t row0 = 0; row0 < m_height; row0 += rowsPerStrip) {
        const std::uint32_t rows = std::min(rowsPerStrip, m_height - row0);
        if (!anyWanted(wanted, row0, rows)) continue;
        const tmsize_t expected = tmsize_t(std::size_t(rows) * width * sizeof(T));
        const tstrip_t index = TIFFComputeStrip(m_tiff, row0, 0);
        const tmsize_t got = TIFFReadEncodedStrip(m_tiff, index, strip.data(), expected);
        if (got != expected) {
          fail("cannot decode strip " + std::to_string(index) + " (rows " + std::to_string(row0) + " to " +
               std::to_string(row0 + rows - 1) + ")");
        }
        for (std::uint32_t r = 0; r < rows; ++r)
          if (wanted(row0 + r)) fn(row0 + r, strip.data() + std::size_t(r) * width);
      }
      return;
    }
    std::uint32_t tileWidth = 0, tileHeight = 0;
    if (!TIFFGetField(m_tiff, TIFFTAG_TILEWIDTH, &tileWidth) ||
        !TIFFGetField(m_tiff, TIFFTAG_TILELENGTH, &tileHeight) || tileWidth == 0 || tileHeight == 0) {
      fail("tiled TIFF without a tile size");
    }
    const std::size_t tileValues = std::size_t(tileWidth) * tileHeight;
    std::vector<T> tile(tileValues);
    std::vector<T> band(std::size_t(std::min(tileHeight, m_height)) * width);
    for (std::uint32_t row0 = 0; row0 < m_height; row0 += tileHeight) {
      const std::uint32_t rows = std::min(tileHeight, m_height - row0);
      if (!anyWanted(wanted, row0, rows)) continue;
      for (std::uint32_t col0 = 0; col0 < m_width; col0 += tileWidth) {
        const ttile_t index = TIFFComputeTile(m_tiff, col0, row0, 0, 0);
        const tmsize_t expected = tmsize_t(tileValues * sizeof(T));
        if (TIFFReadEncodedTile(m_tiff, index, tile.data(), expected) != expected) {
          fail("cannot decode tile " + std::to_string(index) + " (column " + std::to_string(col0) + ", row " +
               std::to_string(row0) + ")");
        }
        const std::size_t cols = std::min(tileWidth, m_width - col0);
        for (std::uint32_t r = 0; r < rows; ++r) {
          std::memcpy(band.data() + std::size_t(r) * width + col0, tile.data() + std::size_t(r) * tileWidth,
                      cols * sizeof(T));
        }
      }
      for (std::uint32_t r = 0; r < rows; ++r)
        if (wanted(row0 + r)) fn(row0 + r, band.data() + std::size_t(r) * width);
    }
  }

private:
  template <typename Wanted>
  static bool anyWanted(Wanted& wanted, std::uint32_t row0, std::uint32_t rows) {
    for (std::uint32_t r = 0; r < rows; ++r)
      if (wanted(row0 + r)) return true;
    return false;
  }
  std::string lastMessage() const {
    return m_messages.error.empty() ? std::string("unknown libtiff error") : m_messages.error;
  }
  [[noreturn]] void fail(const std::string& what) const {
    throw InvalidInputError(fileMessage(m_path, what + ": " + lastMessage()));
  }
  void close() {
    if (m_tiff) TIFFClose(m_tiff);
    m_tiff = nullptr;
  }

  fs::path m_path;
  TiffMessages m_messages;  // libtiff's first error (its address is handed to libtiff)
  TIFF* m_tiff = nullptr;
  std::uint32_t m_width = 0, m_height = 0;
  std::uint16_t m_bits = 1, m_samples = 1, m_format = SAMPLEFORMAT_UINT;
};

// --- meta.json ------------------------------------------------------------------------------------

struct TifxyzMeta {
  std::array<double, 2> scale{1, 1};
  std::string uuid;
};

TifxyzMeta readMeta(const fs::path& path, std::vector<std::string>* warnings) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw IoError(fileMessage(path, "no such file (a tifxyz folder needs meta.json)"));
  StreamReader in(path);
  if (in.fileSize() > kMaxMetaBytes) {
    throw InvalidInputError(
        fileMessage(path, "is " + std::to_string(in.fileSize()) + " bytes, too large for a tifxyz meta.json"));
  }
  std::string text(std::size_t(in.fileSize()), '\0');
  text.resize(in.readSome(text.data(), text.size()));
  nlohmann::json json;
  try {
    json = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw InvalidInputError(fileMessage(path, std::string("not valid JSON: ") + e.what()));
  }
  if (!json.is_object()) throw InvalidInputError(fileMessage(path, "expected a JSON object"));
  TifxyzMeta meta;
  const auto format = json.find("format");
  if (format == json.end()) throw InvalidInputError(fileMessage(path, "no \"format\" (expected \"tifxyz\")"));
  if (!format->is_string() || format->get<std::string>() != "tifxyz") {
    throw InvalidInputError(fileMessage(path, "\"format\" is " + format->dump() + ", expected \"tifxyz\""));
  }
  const auto scale = json.find("scale");
  if (scale == json.end()) {
    throw InvalidInputError(fileMessage(path, "no \"scale\" (expected [sx, sy], grid cells per voxel)"));
  }
  if (!scale->is_array() || scale->size() != 2 || !(*scale)[0].is_number() || !(*scale)[1].is_number()) {
    throw InvalidInputError(
        fileMessage(path, "\"scale\" is " + scale->dump() + ", expected [sx, sy] (two numbers, grid cells per voxel)"));
  }
  for (int i = 0; i < 2; ++i) {
    meta.scale[std::size_t(i)] = (*scale)[std::size_t(i)].get<double>();
    if (!std::isfinite(meta.scale[std::size_t(i)]) || !(meta.scale[std::size_t(i)] > 0.0)) {
      throw InvalidInputError(
          fileMessage(path, "\"scale\" is " + scale->dump() + ": both entries must be positive finite numbers"));
    }
  }
  if (const auto uuid = json.find("uuid"); uuid != json.end()) {
    if (uuid->is_string()) {
      meta.uuid = uuid->get<std::string>();
    } else {
      addWarning(warnings, fileMessage(path, "ignored \"uuid\": not a string"));
    }
  }
  return meta;
}

// --- grid checks ------------------------------------------------------------------------------------

double median(std::vector<double>& values) {
  const std::size_t mid = values.size() / 2;
  std::nth_element(values.begin(), values.begin() + std::ptrdiff_t(mid), values.end());
  const double upper = values[mid];
  if (values.size() % 2 == 1) return upper;
  const double lower = *std::max_element(values.begin(), values.begin() + std::ptrdiff_t(mid));
  return 0.5 * (lower + upper);
}

/// Median distance between valid neighbours along columns (axis 0) or rows (axis 1); 0 if none.
double measureStep(const TifxyzGrid& grid, int axis) {
  const std::size_t w = std::size_t(grid.width), h = std::size_t(grid.height);
  const std::size_t pairsPerRow = axis == 0 ? (w > 0 ? w - 1 : 0) : w;
  const std::size_t pairRows = axis == 0 ? h : (h > 0 ? h - 1 : 0);
  if (pairsPerRow == 0 || pairRows == 0) return 0.0;
  const std::size_t rowsWanted = std::max<std::size_t>(1, kMaxStepSamples / pairsPerRow);
  const std::size_t rowStride = std::max<std::size_t>(1, (pairRows + rowsWanted - 1) / rowsWanted);
  const std::size_t offset = axis == 0 ? 1 : w;
  std::vector<double> distances;
  for (std::size_t r = 0; r < pairRows; r += rowStride) {
    for (std::size_t c = 0; c < pairsPerRow; ++c) {
      const std::size_t i = r * w + c;
      if (grid.valid[i] && grid.valid[i + offset]) distances.push_back(norm(grid.points[i + offset] - grid.points[i]));
    }
  }
  return distances.empty() ? 0.0 : median(distances);
}

void checkScale(const fs::path& metaPath, TifxyzGrid& grid, const ReadOptions& options,
                std::vector<std::string>* warnings) {
  const double tolerance = options.tifxyzScaleTolerance;
  if (!std::isfinite(tolerance) || !(tolerance >= 1.0)) {
    throw InvalidInputError("tifxyz scale tolerance must be a finite number >= 1, got " + formatNumber(tolerance));
  }
  const char* axisName[2] = {"columns", "rows"};
  bool mismatch = false;
  std::string details;
  for (int axis = 0; axis < 2; ++axis) {
    const std::size_t a = std::size_t(axis);
    grid.measuredStep[a] = measureStep(grid, axis);
    if (grid.measuredStep[a] == 0.0) {
      // Either no neighbouring valid cells, or all neighbours coincide (then the ratio test fails).
      bool anyPair = false;
      const std::size_t w = std::size_t(grid.width), h = std::size_t(grid.height);
      const std::size_t off = axis == 0 ? 1 : w;
      for (std::size_t r = 0; r < (axis == 0 ? h : h - 1) && !anyPair; ++r)
        for (std::size_t c = 0; c < (axis == 0 ? w - 1 : w) && !anyPair; ++c)
          anyPair = grid.valid[r * w + c] && grid.valid[r * w + c + off];
      if (!anyPair) {
        addWarning(warnings, fileMessage(metaPath, std::string("cannot check \"scale\" along ") + axisName[axis] +
                                                       ": no neighbouring valid cells"));
        continue;
      }
    }
    const double declared = 1.0 / grid.scale[a];
    const double ratio = grid.measuredStep[a] / declared;
    if (ratio < 1.0 / tolerance || ratio > tolerance) mismatch = true;
    if (!details.empty()) details += ", ";
    details += formatNumber(grid.measuredStep[a]) + " along " + axisName[axis];
  }
  if (!mismatch) return;
  std::string suggestion;
  for (int axis = 0; axis < 2; ++axis) {
    const std::size_t a = std::size_t(axis);
    const double suggested = grid.measuredStep[a] > 0.0 ? 1.0 / grid.measuredStep[a] : grid.scale[a];
    suggestion += (axis == 0 ? "[" : ", ") + formatNumber(suggested);
  }
  suggestion += "]";
  const std::string message =
      "\"scale\" [" + formatNumber(grid.scale[0]) + ", " + formatNumber(grid.scale[1]) + "] implies a grid step of [" +
      formatNumber(1.0 / grid.scale[0]) + ", " + formatNumber(1.0 / grid.scale[1]) +
      "] voxels, but the measured median step between neighbouring cells is " + details + " (tolerance factor " +
      formatNumber(tolerance) + "); a scale of " + suggestion + " would fit";
  if (options.tifxyzCheckScale) {
    throw InvalidInputError(fileMessage(metaPath, message + " (refused: the strict scale check is on)"));
  }
  addWarning(warnings,
             fileMessage(metaPath, message + " (accepted: the geometry is the xyz values; the scale only sets the "
                                             "grid's own raster, where --tifxyz-scale declared|measured chooses)"));
}

/// Shape and contents checks shared by the mesh conversion and the writer.
void validateGrid(const TifxyzGrid& grid, const std::string& what) {
  if (grid.width < 0 || grid.height < 0) {
    throw InvalidInputError(what + ": negative grid size " + std::to_string(grid.width) + " x " +
                            std::to_string(grid.height));
  }
  const std::uint64_t cells = std::uint64_t(grid.width) * std::uint64_t(grid.height);
  if (grid.points.size() != cells || grid.valid.size() != cells) {
    throw InvalidInputError(what + ": a " + sizeText(std::uint64_t(grid.width), std::uint64_t(grid.height)) +
                            " grid needs " + std::to_string(cells) + " points and validity flags, got " +
                            std::to_string(grid.points.size()) + " and " + std::to_string(grid.valid.size()));
  }
  for (int i = 0; i < 2; ++i) {
    if (!std::isfinite(grid.scale[std::size_t(i)]) || !(grid.scale[std::size_t(i)] > 0.0)) {
      throw InvalidInputError(what + ": grid scale must be positive and finite, got [" + formatNumber(grid.scale[0]) +
                              ", " + formatNumber(grid.scale[1]) + "]");
    }
  }
  for (std::size_t i = 0; i < grid.points.size(); ++i) {
    if (grid.valid[i] && !isFinite(grid.points[i])) {
      throw InvalidInputError(what + ": valid cell (col " + std::to_string(i % std::size_t(grid.width)) + ", row " +
                              std::to_string(i / std::size_t(grid.width)) + ") is not finite");
    }
  }
}

// --- writing ---------------------------------------------------------------------------------------

template <typename T>
void writeTiff(const fs::path& path, int width, int height, std::uint16_t sampleFormat, const T* values) {
  TiffMessages messages;
  const std::uint64_t bytes = std::uint64_t(width) * std::uint64_t(height) * sizeof(T);
  TIFF* tiff = openTiffCapturing(path, bytes > (std::uint64_t(1) << 31) ? "w8" : "w", &messages);
  const std::string& message = messages.error;
  if (!tiff) throw IoError(fileMessage(path, "cannot create TIFF: " + message));
  const std::size_t rowBytes = std::size_t(width) * sizeof(T);
  const std::uint32_t rowsPerStrip =
      std::uint32_t(std::clamp<std::size_t>(kWriteStripBytes / rowBytes, 1, std::size_t(height)));
  bool ok = TIFFSetField(tiff, TIFFTAG_IMAGEWIDTH, std::uint32_t(width)) &&
            TIFFSetField(tiff, TIFFTAG_IMAGELENGTH, std::uint32_t(height)) &&
            TIFFSetField(tiff, TIFFTAG_BITSPERSAMPLE, std::uint16_t(8 * sizeof(T))) &&
            TIFFSetField(tiff, TIFFTAG_SAMPLESPERPIXEL, std::uint16_t(1)) &&
            TIFFSetField(tiff, TIFFTAG_SAMPLEFORMAT, sampleFormat) &&
            TIFFSetField(tiff, TIFFTAG_PHOTOMETRIC, PHOTOMETRIC_MINISBLACK) &&
            TIFFSetField(tiff, TIFFTAG_PLANARCONFIG, PLANARCONFIG_CONTIG) &&
            TIFFSetField(tiff, TIFFTAG_COMPRESSION, COMPRESSION_NONE) &&
            TIFFSetField(tiff, TIFFTAG_ROWSPERSTRIP, rowsPerStrip);
  for (std::uint32_t row0 = 0; ok && row0 < std::uint32_t(height); row0 += rowsPerStrip) {
    const std::uint32_t rows = std::min(rowsPerStrip, std::uint32_t(height) - row0);
    const tmsize_t size = tmsize_t(std::size_t(rows) * rowBytes);
    // libtiff does not modify the data of uncompressed strips in the native byte order.
    void* data = const_cast<T*>(values + std::size_t(row0) * std::size_t(width));
    ok = TIFFWriteEncodedStrip(tiff, TIFFComputeStrip(tiff, row0, 0), data, size) == size;
  }
  ok = ok && TIFFFlush(tiff);
  TIFFClose(tiff);
  if (!ok) throw IoError(fileMessage(path, "cannot write TIFF: " + (message.empty() ? "write failed" : message)));
}

std::atomic<unsigned> g_folderCounter{0};

/// Removes a temporary folder on destruction unless released.
class FolderGuard {
public:
  explicit FolderGuard(fs::path path) : m_path(std::move(path)) {}
  ~FolderGuard() {
    if (!m_path.empty()) {
      std::error_code ec;
      fs::remove_all(m_path, ec);
    }
  }
  FolderGuard(const FolderGuard&) = delete;
  FolderGuard& operator=(const FolderGuard&) = delete;
  void release() { m_path.clear(); }

private:
  fs::path m_path;
};

}  // namespace

TifxyzGrid readTifxyzGrid(const std::filesystem::path& folder, const ReadOptions& options,
                          std::vector<std::string>* warnings) {
  std::error_code ec;
  if (!fs::exists(folder, ec)) throw IoError(fileMessage(folder, "no such tifxyz folder"));
  if (!fs::is_directory(folder, ec)) {
    throw IoError(fileMessage(folder, "is not a folder (a tifxyz surface is a folder with x.tif, y.tif, z.tif)"));
  }
  const Progress& progress = options.progress;
  const fs::path metaPath = folder / "meta.json";
  const TifxyzMeta meta = readMeta(metaPath, warnings);

  TiffReader x(folder / "x.tif"), y(folder / "y.tif"), z(folder / "z.tif");
  for (TiffReader* t : {&x, &y, &z}) {
    if (t->samples() != 1 || t->bits() != 32 || t->sampleFormat() != SAMPLEFORMAT_IEEEFP) {
      throw InvalidInputError(
          fileMessage(t->path(), "sample type is " + t->typeString() + ", expected float32 (one channel)"));
    }
  }
  for (TiffReader* t : {&y, &z}) {
    if (t->width() != x.width() || t->height() != x.height()) {
      throw InvalidInputError(fileMessage(
          t->path(), "is " + t->sizeString() + " cells, but " + x.path().string() + " is " + x.sizeString()));
    }
  }
  // The TIFFs must hold their declared sizes (a lying header is malformed, not too big).
  for (const TiffReader* t : {&x, &y, &z}) t->checkStorage();
  const std::uint64_t cells = std::uint64_t(x.width()) * x.height();
  if (cells > kMaxCells) {
    throw OutOfMemoryError(fileMessage(x.path(), "grid of " + x.sizeString() + " = " + std::to_string(cells) +
                                                     " cells exceeds the limit of " + std::to_string(kMaxCells) +
                                                     " cells"));
  }

  std::optional<TiffReader> mask;
  std::uint32_t maskFactorX = 1, maskFactorY = 1;
  if (fs::exists(folder / "mask.tif", ec)) {
    mask.emplace(folder / "mask.tif");
    const bool integer = mask->sampleFormat() == SAMPLEFORMAT_UINT;
    if (mask->samples() != 1 || !integer || (mask->bits() != 8 && mask->bits() != 16)) {
      throw InvalidInputError(fileMessage(
          mask->path(), "sample type is " + mask->typeString() + ", expected uint8 or uint16 (one channel)"));
    }
    if (mask->width() % x.width() != 0 || mask->height() % x.height() != 0 ||
        mask->width() / x.width() != mask->height() / x.height()) {
      throw InvalidInputError(fileMessage(mask->path(), "is " + mask->sizeString() + " pixels, but the grid (" +
                                                            x.path().string() + ") is " + x.sizeString() +
                                                            " cells: expected the same size or an integer multiple"));
    }
    mask->checkStorage();
    maskFactorX = mask->width() / x.width();
    maskFactorY = mask->height() / x.height();
  }

  TifxyzGrid grid;
  grid.width = int(x.width());
  grid.height = int(x.height());
  grid.scale = meta.scale;
  grid.uuid = meta.uuid.empty() ? folder.filename().string() : meta.uuid;
  const std::size_t w = x.width();
  try {
    grid.points.resize(std::size_t(cells));
    grid.valid.assign(std::size_t(cells), 1);
    double Vec3d::*members[3] = {&Vec3d::x, &Vec3d::y, &Vec3d::z};
    TiffReader* planes[3] = {&x, &y, &z};
    for (int k = 0; k < 3; ++k) {
      progress.report(k / 4.0, "reading tifxyz");
      TiffReader& plane = *planes[k];
      double Vec3d::*member = members[k];
      plane.forEachRow<float>(
          [](std::uint32_t) { return true; },
          [&](std::uint32_t row, const float* values) {
            Vec3d* out = grid.points.data() + std::size_t(row) * w;
            for (std::size_t c = 0; c < w; ++c) {
              if (!std::isfinite(values[c])) {
                throw InvalidInputError(fileMessage(plane.path(), "cell (col " + std::to_string(c) + ", row " +
                                                                      std::to_string(row) + ") is " +
                                                                      (std::isnan(values[c]) ? "NaN" : "infinite")));
              }
              out[c].*member = values[c];
            }
          });
    }
    for (std::size_t i = 0; i < grid.points.size(); ++i) {
      const Vec3d& p = grid.points[i];
      if (p.x == -1.0 && p.y == -1.0 && p.z == -1.0) grid.valid[i] = 0;
    }
    if (mask) {
      progress.report(0.75, "reading tifxyz");
      const std::uint32_t centreY = maskFactorY / 2, centreX = maskFactorX / 2;
      const auto wanted = [&](std::uint32_t row) { return row % maskFactorY == centreY; };
      const auto apply = [&](std::uint32_t row, const auto* values) {
        std::uint8_t* valid = grid.valid.data() + std::size_t(row / maskFactorY) * w;
        for (std::size_t c = 0; c < w; ++c)
          if (values[c * maskFactorX + centreX] == 0) valid[c] = 0;
      };
      if (mask->bits() == 8) {
        mask->forEachRow<std::uint8_t>(wanted, apply);
      } else {
        mask->forEachRow<std::uint16_t>(wanted, apply);
      }
      for (std::size_t i = 0; i < grid.points.size(); ++i)
        if (!grid.valid[i]) grid.points[i] = {-1.0, -1.0, -1.0};
    }
  } catch (const std::bad_alloc&) {
    throw OutOfMemoryError(fileMessage(folder, "not enough memory for a " + x.sizeString() + " tifxyz grid"));
  }
  checkScale(metaPath, grid, options, warnings);
  progress.report(1.0, "reading tifxyz");
  return grid;
}

std::array<double, 2> tifxyzAppliedScale(const TifxyzGrid& grid, TifxyzScale uvScale) {
  std::array<double, 2> s = grid.scale;
  if (uvScale == TifxyzScale::Measured) {
    for (std::size_t a = 0; a < 2; ++a)
      if (grid.measuredStep[a] > 0.0 && std::isfinite(grid.measuredStep[a])) s[a] = 1.0 / grid.measuredStep[a];
  }
  return s;
}

const char* tifxyzScaleName(TifxyzScale scale) noexcept {
  return scale == TifxyzScale::Measured ? "measured" : "declared";
}

TifxyzScale parseTifxyzScale(const std::string& name) {
  if (name == "declared") return TifxyzScale::Declared;
  if (name == "measured") return TifxyzScale::Measured;
  throw InvalidInputError("tifxyz scale must be declared or measured, got '" + name + "'");
}

Mesh tifxyzGridToMesh(const TifxyzGrid& grid, TifxyzScale uvScale) {
  validateGrid(grid, "tifxyz grid");
  const std::array<double, 2> scale = tifxyzAppliedScale(grid, uvScale);
  const std::size_t w = std::size_t(grid.width), h = std::size_t(grid.height);
  constexpr std::uint32_t kUnused = std::numeric_limits<std::uint32_t>::max();
  std::vector<std::uint32_t> index(w * h, kUnused);
  const auto quadValid = [&](std::size_t r, std::size_t c) {
    const std::size_t i = r * w + c;
    return grid.valid[i] && grid.valid[i + 1] && grid.valid[i + w] && grid.valid[i + w + 1];
  };
  std::size_t quads = 0;
  for (std::size_t r = 0; r + 1 < h; ++r) {
    for (std::size_t c = 0; c + 1 < w; ++c) {
      if (!quadValid(r, c)) continue;
      const std::size_t i = r * w + c;
      index[i] = index[i + 1] = index[i + w] = index[i + w + 1] = 0;
      ++quads;
    }
  }
  Mesh mesh;
  const std::size_t used = std::size_t(std::count(index.begin(), index.end(), 0u));
  mesh.positions.reserve(used);
  mesh.uvs.reserve(used);
  std::uint32_t next = 0;
  for (std::size_t i = 0; i < index.size(); ++i) {
    if (index[i] == kUnused) continue;
    index[i] = next++;
    mesh.positions.push_back(grid.points[i]);
    mesh.uvs.push_back({double(i % w) / scale[0], double(i / w) / scale[1]});
  }
  mesh.faces.reserve(2 * quads);
  for (std::size_t r = 0; r + 1 < h; ++r) {
    for (std::size_t c = 0; c + 1 < w; ++c) {
      if (!quadValid(r, c)) continue;
      const std::size_t i = r * w + c;
      mesh.faces.push_back({index[i], index[i + 1], index[i + w + 1]});
      mesh.faces.push_back({index[i], index[i + w + 1], index[i + w]});
    }
  }
  return mesh;
}

ReadResult readTifxyz(const std::filesystem::path& path, const ReadOptions& options) {
  ReadResult result;
  result.format = MeshFormat::Tifxyz;
  ReadOptions gridOptions = options;
  gridOptions.progress = options.progress.sub(0.0, 0.9);
  const TifxyzGrid grid = readTifxyzGrid(path, gridOptions, &result.warnings);
  result.mesh = tifxyzGridToMesh(grid, options.tifxyzScale);
  ReadResult::TifxyzScaleUse use;
  use.used = options.tifxyzScale;
  use.declared = grid.scale;
  for (std::size_t a = 0; a < 2; ++a) use.measured[a] = grid.measuredStep[a] > 0.0 ? 1.0 / grid.measuredStep[a] : 0.0;
  use.applied = tifxyzAppliedScale(grid, options.tifxyzScale);
  if (options.tifxyzScale == TifxyzScale::Measured && (use.measured[0] == 0.0 || use.measured[1] == 0.0)) {
    result.warnings.push_back(fileMessage(path, "no measured grid step along " +
                                                    std::string(use.measured[0] == 0.0 ? "columns" : "rows") +
                                                    ": the declared scale is used there"));
  }
  result.tifxyzScale = use;
  result.sourceFaces = result.mesh.faces.size();
  if (result.mesh.faces.empty()) {
    std::size_t valid = 0;
    for (const std::uint8_t v : grid.valid) valid += v ? 1 : 0;
    throw InvalidInputError(fileMessage(path, "no valid quads: " + std::to_string(valid) + " of the " +
                                                  sizeText(std::uint64_t(grid.width), std::uint64_t(grid.height)) +
                                                  " cells are valid, but no 2 x 2 block of them is"));
  }
  options.progress.report(1.0, "reading tifxyz");
  return result;
}

void writeTifxyz(const std::filesystem::path& folder, const TifxyzGrid& grid) {
  validateGrid(grid, folder.string());
  const std::size_t cells = grid.points.size();
  if (cells > kMaxCells) {
    throw OutOfMemoryError(fileMessage(folder, "grid of " + std::to_string(cells) + " cells exceeds the limit of " +
                                                   std::to_string(kMaxCells) + " cells"));
  }
  Box3d bbox;
  for (std::size_t i = 0; i < cells; ++i)
    if (grid.valid[i]) bbox.add(grid.points[i]);
  if (bbox.empty()) throw InvalidInputError(fileMessage(folder, "the grid has no valid cells: nothing to write"));

  fs::path target = folder.lexically_normal();
  if (target.filename().empty()) target = target.parent_path();  // "a/b/" → "a/b"
  const std::string name = target.filename().string();
  if (name.empty() || name == "." || name == "..") throw IoError(fileMessage(folder, "not a usable folder name"));
  fs::path parent = target.parent_path();
  if (parent.empty()) parent = ".";
  std::error_code ec;
  fs::create_directories(parent, ec);
  if (ec) throw IoError(fileMessage(parent, "cannot create the output folder: " + ec.message()));
  if (fs::exists(target, ec) && !fs::is_directory(target, ec)) {
    throw IoError(fileMessage(target, "exists and is not a folder"));
  }
  const std::string tag = std::to_string(::getpid()) + "-" + std::to_string(g_folderCounter++);
  const fs::path temporary = parent / ("." + name + ".tmp-" + tag);
  FolderGuard guard(temporary);
  fs::create_directory(temporary, ec);
  if (ec) throw IoError(fileMessage(temporary, "cannot create a temporary folder: " + ec.message()));

  try {
    std::vector<float> plane(cells);
    double Vec3d::*members[3] = {&Vec3d::x, &Vec3d::y, &Vec3d::z};
    const char* names[3] = {"x.tif", "y.tif", "z.tif"};
    for (int k = 0; k < 3; ++k) {
      for (std::size_t i = 0; i < cells; ++i) plane[i] = grid.valid[i] ? float(grid.points[i].*members[k]) : -1.0f;
      writeTiff(temporary / names[k], grid.width, grid.height, SAMPLEFORMAT_IEEEFP, plane.data());
    }
    plane = {};
    std::vector<std::uint8_t> mask(cells);
    for (std::size_t i = 0; i < cells; ++i) mask[i] = grid.valid[i] ? 255 : 0;
    writeTiff(temporary / "mask.tif", grid.width, grid.height, SAMPLEFORMAT_UINT, mask.data());
  } catch (const std::bad_alloc&) {
    throw OutOfMemoryError(fileMessage(folder, "not enough memory to write a " +
                                                   sizeText(std::uint64_t(grid.width), std::uint64_t(grid.height)) +
                                                   " tifxyz grid"));
  }
  nlohmann::json meta;
  meta["format"] = "tifxyz";
  meta["type"] = "seg";
  meta["uuid"] = grid.uuid.empty() ? name : grid.uuid;
  meta["bbox"] = {{bbox.min.x, bbox.min.y, bbox.min.z}, {bbox.max.x, bbox.max.y, bbox.max.z}};
  meta["scale"] = {grid.scale[0], grid.scale[1]};
  writeTextFile(temporary / "meta.json", meta.dump(2) + "\n");

  // Swap the finished folder into place; an existing folder is moved aside first and removed only
  // once the new one is in place (restored if that fails).
  if (fs::exists(target, ec)) {
    const fs::path old = parent / ("." + name + ".old-" + tag);
    fs::rename(target, old, ec);
    if (ec) throw IoError(fileMessage(target, "cannot move the existing folder aside: " + ec.message()));
    fs::rename(temporary, target, ec);
    if (ec) {
      std::error_code restore;
      fs::rename(old, target, restore);
      throw IoError(fileMessage(target, "cannot rename the finished folder into place: " + ec.message()));
    }
    guard.release();
    fs::remove_all(old, ec);
    if (ec) logWarning(fileMessage(old, "could not remove the previous version of the folder: " + ec.message()));
    return;
  }
  fs::rename(temporary, target, ec);
  if (ec) throw IoError(fileMessage(target, "cannot rename the finished folder into place: " + ec.message()));
  guard.release();
}

}  // namespace unfurl::segment
