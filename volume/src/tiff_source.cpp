// TIFF slice sources: a folder of single-page slices (sorted by the number in their names), a
// Volume Cartographer volume folder (the same plus meta.json) or one multi-page TIFF.
//
// Slices are opened only when readSlice asks for them; the first slice's header is read at open and
// every other slice's header is checked against it when the slice is read. libtiff's messages go to
// a handler attached to each TIFF handle (TIFFOpenExt), which captures them for the exception
// message instead of printing them: nothing process-wide is changed, and concurrent readers in
// different threads each capture their own messages.

#include <sys/stat.h>
#include <tiffio.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "raw_reader.hpp"
#include "slice_source.hpp"
#include "unfurl/core/error.hpp"
#include "unfurl/core/tiff_messages.hpp"

namespace unfurl::volume::detail {
namespace {

namespace fs = std::filesystem;

/// meta.json larger than this is not a Volume Cartographer meta file.
constexpr std::uintmax_t kMaxMetaBytes = std::uintmax_t(16) << 20;
/// Digit runs longer than this are not slice numbers.
constexpr std::size_t kMaxNumberDigits = 18;

/// One open TIFF file whose libtiff messages are captured. Not movable (libtiff holds the address
/// of the messages).
class TiffFile {
public:
  explicit TiffFile(fs::path path) : m_path(std::move(path)) {
    struct stat st {};
    if (::stat(m_path.c_str(), &st) != 0) {
      throw IoError(fileMessage(m_path, errno == ENOENT ? "no such file" : std::strerror(errno)));
    }
    if (S_ISDIR(st.st_mode)) throw IoError(fileMessage(m_path, "is a folder, expected a TIFF file"));
    if (std::FILE* probe = std::fopen(m_path.c_str(), "rb")) {
      std::fclose(probe);
    } else {
      throw IoError(fileMessage(m_path, std::string("cannot open: ") + std::strerror(errno)));
    }
    // "m": no memory mapping, so a file truncated under us is a read error, not a SIGBUS.
    m_size = std::uint64_t(st.st_size);
    m_tiff = openTiffCapturing(m_path, "rm", &m_messages);
    if (!m_tiff) {
      throw IoError(fileMessage(m_path, (st.st_size == 0 ? std::string("empty file, not a TIFF: ")
                                                         : std::string("not a readable TIFF file: ")) +
                                            message()));
    }
  }
  ~TiffFile() {
    if (m_tiff) TIFFClose(m_tiff);
  }
  TiffFile(const TiffFile&) = delete;
  TiffFile& operator=(const TiffFile&) = delete;

  TIFF* get() const noexcept { return m_tiff; }
  const fs::path& path() const noexcept { return m_path; }
  /// Bytes in the file when it was opened.
  std::uint64_t size() const noexcept { return m_size; }
  /// libtiff's first error (or warning) since the last clear, for an exception message.
  std::string message() const { return m_messages.reason(); }
  void clearMessages() { m_messages = {}; }

private:
  fs::path m_path;
  TiffMessages m_messages;
  TIFF* m_tiff = nullptr;
  std::uint64_t m_size = 0;
};

/// What readSlice needs from a TIFF directory (image).
struct TiffHeader {
  std::uint32_t width = 0, height = 0;
  SampleType type = SampleType::UInt8;
  bool tiled = false;
  std::uint32_t rowsPerStrip = 0;
  std::uint32_t tileWidth = 0, tileHeight = 0;

  std::string sizeString() const { return std::to_string(width) + " x " + std::to_string(height); }
  std::string description() const { return sizeString() + " " + sampleTypeName(type); }
};

std::string typeDescription(std::uint16_t format, std::uint16_t bits) {
  switch (format) {
    case SAMPLEFORMAT_UINT:
    case SAMPLEFORMAT_VOID: return "uint" + std::to_string(bits);
    case SAMPLEFORMAT_INT: return "int" + std::to_string(bits);
    case SAMPLEFORMAT_IEEEFP: return "float" + std::to_string(bits);
    case SAMPLEFORMAT_COMPLEXINT: return "complex int" + std::to_string(bits);
    case SAMPLEFORMAT_COMPLEXIEEEFP: return "complex float" + std::to_string(bits);
  }
  return "sample format " + std::to_string(format) + " of " + std::to_string(bits) + " bits";
}

/// Reads the current directory's header. `what` names the image in messages ("page 3 of "...).
/// \throw InvalidInputError for what unfurl cannot read (several samples per pixel, odd types).
TiffHeader readHeader(TiffFile& file, const std::string& where) {
  TIFF* tiff = file.get();
  const auto fail = [&](const std::string& what) { throw InvalidInputError(fileMessage(file.path(), where + what)); };
  TiffHeader h;
  if (!TIFFGetField(tiff, TIFFTAG_IMAGEWIDTH, &h.width) || !TIFFGetField(tiff, TIFFTAG_IMAGELENGTH, &h.height)) {
    fail("TIFF without an image size");
  }
  if (h.width == 0 || h.height == 0) fail("empty TIFF image (" + h.sizeString() + ")");
  std::uint16_t bits = 1, samples = 1, format = SAMPLEFORMAT_UINT;
  TIFFGetFieldDefaulted(tiff, TIFFTAG_BITSPERSAMPLE, &bits);
  TIFFGetFieldDefaulted(tiff, TIFFTAG_SAMPLESPERPIXEL, &samples);
  TIFFGetFieldDefaulted(tiff, TIFFTAG_SAMPLEFORMAT, &format);
  if (samples != 1) fail(std::to_string(samples) + " samples per pixel; need 1 (greyscale)");
  std::uint16_t photometric = PHOTOMETRIC_MINISBLACK;
  if (TIFFGetField(tiff, TIFFTAG_PHOTOMETRIC, &photometric) && photometric == PHOTOMETRIC_PALETTE) {
    fail("palette (colour-mapped) image; need greyscale intensities");
  }
  std::optional<SampleType> type;
  if (format == SAMPLEFORMAT_UINT || format == SAMPLEFORMAT_VOID) {
    if (bits == 8) type = SampleType::UInt8;
    if (bits == 16) type = SampleType::UInt16;
    if (bits == 32) type = SampleType::UInt32;
  } else if (format == SAMPLEFORMAT_INT) {
    if (bits == 8) type = SampleType::Int8;
    if (bits == 16) type = SampleType::Int16;
    if (bits == 32) type = SampleType::Int32;
  } else if (format == SAMPLEFORMAT_IEEEFP) {
    if (bits == 32) type = SampleType::Float32;
    if (bits == 64) type = SampleType::Float64;
  }
  if (!type) {
    fail("sample type " + typeDescription(format, bits) +
         " is not supported (unfurl reads 8, 16 and 32-bit integers and 32 or 64-bit floats)");
  }
  h.type = *type;
  h.tiled = TIFFIsTiled(tiff) != 0;
  if (h.tiled) {
    if (!TIFFGetField(tiff, TIFFTAG_TILEWIDTH, &h.tileWidth) ||
        !TIFFGetField(tiff, TIFFTAG_TILELENGTH, &h.tileHeight) || h.tileWidth == 0 || h.tileHeight == 0) {
      fail("tiled TIFF without a tile size");
    }
    // A tile may overhang the image, but not by absurd amounts (its buffer is allocated).
    const std::uint64_t tileVoxels = std::uint64_t(h.tileWidth) * h.tileHeight;
    const std::uint64_t imageVoxels = std::uint64_t(h.width) * h.height;
    if (tileVoxels > std::max<std::uint64_t>(4 * imageVoxels, std::uint64_t(1) << 22)) {
      fail("tiles of " + std::to_string(h.tileWidth) + " x " + std::to_string(h.tileHeight) +
           " pixels are out of proportion to the " + h.sizeString() + " image");
    }
  } else {
    TIFFGetFieldDefaulted(tiff, TIFFTAG_ROWSPERSTRIP, &h.rowsPerStrip);
    if (h.rowsPerStrip == 0 || h.rowsPerStrip > h.height) h.rowsPerStrip = h.height;
  }
  // A header declaring a huge image in a small file fails here, before a slice buffer is allocated.
  const std::uint64_t bytes = std::uint64_t(h.width) * h.height * sampleBytes(h.type);
  if (const std::string problem = tiffStorageProblem(tiff, file.size(), bytes); !problem.empty()) {
    throw IoError(fileMessage(file.path(), where + "corrupt or truncated TIFF of " + h.sizeString() + " " +
                                               sampleTypeName(h.type) + " pixels: " + problem));
  }
  return h;
}

/// Decodes the current directory (described by `h`) into width × height floats.
/// \throw IoError naming the file, the strip or tile and libtiff's reason.
void readImage(TiffFile& file, const TiffHeader& h, const std::string& where, std::vector<unsigned char>& buffer,
               float* out) {
  TIFF* tiff = file.get();
  const std::size_t bytes = sampleBytes(h.type);
  const std::size_t width = h.width;
  file.clearMessages();
  try {
    if (!h.tiled) {
      buffer.resize(std::size_t(h.rowsPerStrip) * width * bytes);
      for (std::uint32_t row0 = 0; row0 < h.height; row0 += h.rowsPerStrip) {
        const std::uint32_t rows = std::min(h.rowsPerStrip, h.height - row0);
        const tmsize_t expected = tmsize_t(std::size_t(rows) * width * bytes);
        const tstrip_t strip = TIFFComputeStrip(tiff, row0, 0);
        if (TIFFReadEncodedStrip(tiff, strip, buffer.data(), expected) != expected) {
          throw IoError(fileMessage(file.path(), where + "cannot decode strip " + std::to_string(strip) + " (rows " +
                                                     std::to_string(row0) + " to " + std::to_string(row0 + rows - 1) +
                                                     "), corrupt or truncated TIFF: " + file.message()));
        }
        convertNativeSamples(buffer.data(), std::size_t(rows) * width, h.type, out + std::size_t(row0) * width);
      }
      return;
    }
    const std::size_t tileRowBytes = std::size_t(h.tileWidth) * bytes;
    const tmsize_t tileBytes = tmsize_t(tileRowBytes * h.tileHeight);
    buffer.resize(std::size_t(tileBytes));
    for (std::uint32_t row0 = 0; row0 < h.height; row0 += h.tileHeight) {
      const std::uint32_t rows = std::min(h.tileHeight, h.height - row0);
      for (std::uint32_t col0 = 0; col0 < h.width; col0 += h.tileWidth) {
        const ttile_t tile = TIFFComputeTile(tiff, col0, row0, 0, 0);
        if (TIFFReadEncodedTile(tiff, tile, buffer.data(), tileBytes) != tileBytes) {
          throw IoError(fileMessage(file.path(), where + "cannot decode tile " + std::to_string(tile) + " (column " +
                                                     std::to_string(col0) + ", row " + std::to_string(row0) +
                                                     "), corrupt or truncated TIFF: " + file.message()));
        }
        const std::size_t cols = std::min(h.tileWidth, h.width - col0);  // edge tiles are cropped
        for (std::uint32_t r = 0; r < rows; ++r) {
          convertNativeSamples(buffer.data() + r * tileRowBytes, cols, h.type,
                               out + (std::size_t(row0) + r) * width + col0);
        }
      }
    }
  } catch (const std::bad_alloc&) {
    throw OutOfMemoryError(fileMessage(file.path(), where + "not enough memory for a strip or tile buffer"));
  }
}

void checkZ(const SliceSourceInfo& info, int z, int& nextZ) {
  if (z < nextZ || z >= info.depth) {
    throw InternalError(fileMessage(info.path, "readSlice(" + std::to_string(z) +
                                                   "): slices must be read in "
                                                   "increasing z within [0, " +
                                                   std::to_string(info.depth) + ")"));
  }
  nextZ = z + 1;
}

// --- folder of slices ------------------------------------------------------------------------------

struct SliceFile {
  std::uint64_t number = 0;
  fs::path path;
};

bool isTiffName(const fs::path& path) {
  const std::string ext = lowerAscii(path.extension().string());
  return ext == ".tif" || ext == ".tiff";
}

/// The last run of digits in the file's stem ("slice_0010" → 10).
std::optional<std::uint64_t> sliceNumber(const fs::path& path, const fs::path& folder) {
  const std::string stem = path.stem().string();
  std::size_t end = stem.size();
  while (end > 0 && !(stem[end - 1] >= '0' && stem[end - 1] <= '9')) --end;
  std::size_t begin = end;
  while (begin > 0 && stem[begin - 1] >= '0' && stem[begin - 1] <= '9') --begin;
  if (begin == end) return std::nullopt;
  std::size_t first = begin;
  while (first + 1 < end && stem[first] == '0') ++first;  // leading zeros
  if (end - first > kMaxNumberDigits) {
    throw InvalidInputError(fileMessage(folder, "slice " + path.filename().string() + ": the number in its name has " +
                                                    std::to_string(end - first) + " digits, too many for a slice"));
  }
  return std::stoull(stem.substr(first, end - first));
}

std::vector<SliceFile> listSlices(const fs::path& folder) {
  std::vector<SliceFile> slices;
  std::error_code ec;
  fs::directory_iterator it(folder, ec);
  if (ec) throw IoError(fileMessage(folder, "cannot list the folder: " + ec.message()));
  for (const fs::directory_entry& entry : it) {
    const fs::path& path = entry.path();
    const std::string name = path.filename().string();
    if (name.empty() || name[0] == '.') continue;  // hidden files (e.g. macOS "._0001.tif")
    if (!isTiffName(path)) continue;
    std::error_code typeError;
    if (!entry.is_regular_file(typeError)) continue;
    const std::optional<std::uint64_t> number = sliceNumber(path, folder);
    if (!number) {
      throw InvalidInputError(fileMessage(path,
                                          "has no number in its name, so its place in the slice stack is unknown "
                                          "(slices are ordered by the last number in their names)"));
    }
    slices.push_back({*number, path});
  }
  if (slices.empty()) throw InvalidInputError(fileMessage(folder, "no TIFF slices (*.tif, *.tiff) in the folder"));
  std::sort(slices.begin(), slices.end(), [](const SliceFile& a, const SliceFile& b) {
    return a.number != b.number ? a.number < b.number : a.path.filename() < b.path.filename();
  });
  for (std::size_t i = 1; i < slices.size(); ++i) {
    const SliceFile& a = slices[i - 1];
    const SliceFile& b = slices[i];
    const std::string names = a.path.filename().string() + " and " + b.path.filename().string();
    if (a.number == b.number) {
      throw InvalidInputError(fileMessage(folder, "two slices numbered " + std::to_string(a.number) + ": " + names));
    }
    if (b.number != a.number + 1) {
      const std::string missing = b.number == a.number + 2 ? "missing slice " + std::to_string(a.number + 1)
                                                           : "missing slices " + std::to_string(a.number + 1) + " to " +
                                                                 std::to_string(b.number - 1);
      throw InvalidInputError(fileMessage(folder, missing + " between " + names));
    }
  }
  return slices;
}

/// Volume Cartographer's meta.json: the keys this source checks or uses.
struct VcMeta {
  std::optional<std::int64_t> width, height, slices;
  std::optional<double> voxelSize;
};

VcMeta readVcMeta(const fs::path& path, std::vector<std::string>& warnings) {
  std::error_code ec;
  const std::uintmax_t size = fs::file_size(path, ec);
  if (ec) throw IoError(fileMessage(path, "cannot read: " + ec.message()));
  if (size > kMaxMetaBytes) {
    throw InvalidInputError(fileMessage(path, "is " + std::to_string(size) + " bytes, too large for a meta.json"));
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(fileMessage(path, std::string("cannot open: ") + std::strerror(errno)));
  std::ostringstream text;
  text << in.rdbuf();
  nlohmann::json json;
  try {
    json = nlohmann::json::parse(text.str());
  } catch (const nlohmann::json::exception& e) {
    throw InvalidInputError(fileMessage(path, std::string("not valid JSON: ") + e.what()));
  }
  if (!json.is_object()) throw InvalidInputError(fileMessage(path, "expected a JSON object"));
  VcMeta meta;
  const auto integer = [&](const char* key, std::optional<std::int64_t>& value) {
    const auto it = json.find(key);
    if (it == json.end()) return;
    if (!it->is_number_integer() || it->get<std::int64_t>() <= 0) {
      throw InvalidInputError(
          fileMessage(path, std::string("\"") + key + "\" is " + it->dump() + ", expected a positive integer"));
    }
    value = it->get<std::int64_t>();
  };
  integer("width", meta.width);
  integer("height", meta.height);
  integer("slices", meta.slices);
  if (const auto it = json.find("voxelsize"); it != json.end()) {
    if (!it->is_number()) {
      throw InvalidInputError(fileMessage(path, "\"voxelsize\" is " + it->dump() + ", expected a number (µm)"));
    }
    const double v = it->get<double>();
    if (std::isfinite(v) && v > 0.0) {
      meta.voxelSize = v;
    } else {
      warnings.push_back(fileMessage(path, "ignored \"voxelsize\" " + it->dump() + ": not a positive size"));
    }
  }
  return meta;
}

class TiffStackSource final : public SliceSource {
public:
  explicit TiffStackSource(const fs::path& folder) {
    m_info.path = folder;
    m_info.format = "tiff-stack";
    const std::vector<SliceFile> slices = listSlices(folder);
    m_files.reserve(slices.size());
    for (const SliceFile& s : slices) m_files.push_back(s.path);
    {
      TiffFile first(m_files.front());
      m_first = readHeader(first, "");
    }
    checkVolumeSize(m_files.front(), m_first.width, m_first.height, m_files.size());
    m_info.width = int(m_first.width);
    m_info.height = int(m_first.height);
    m_info.depth = int(m_files.size());
    setSampleType(m_info, m_first.type);

    const fs::path metaPath = folder / "meta.json";
    std::error_code ec;
    if (fs::exists(metaPath, ec)) {
      const VcMeta meta = readVcMeta(metaPath, m_info.warnings);
      const std::string firstName = m_files.front().filename().string();
      const auto mismatch = [&](const char* key, std::int64_t said, std::int64_t actual) {
        throw InvalidInputError(fileMessage(metaPath, std::string("says ") + key + " " + std::to_string(said) +
                                                          ", but " + firstName + " is " + m_first.sizeString() + " (" +
                                                          std::to_string(actual) + ")"));
      };
      if (meta.width && *meta.width != m_info.width) mismatch("width", *meta.width, m_info.width);
      if (meta.height && *meta.height != m_info.height) mismatch("height", *meta.height, m_info.height);
      if (meta.slices && *meta.slices != m_info.depth) {
        throw InvalidInputError(fileMessage(metaPath, "says " + std::to_string(*meta.slices) +
                                                          " slices, but the folder holds " +
                                                          std::to_string(m_info.depth) + " TIFF slices (" + firstName +
                                                          " to " + m_files.back().filename().string() + ")"));
      }
      m_info.voxelSizeUm = meta.voxelSize;
    }
  }

  void readSlice(int z, float* out) override {
    checkZ(m_info, z, m_nextZ);
    const fs::path& path = m_files[std::size_t(z)];
    TiffFile file(path);
    const TiffHeader h = readHeader(file, "");
    if (h.width != m_first.width || h.height != m_first.height || h.type != m_first.type) {
      throw InvalidInputError(fileMessage(path, "slice is " + h.description() + ", but the first slice (" +
                                                    m_files.front().filename().string() + ") is " +
                                                    m_first.description()));
    }
    readImage(file, h, "", m_buffer, out);
  }

private:
  std::vector<fs::path> m_files;
  TiffHeader m_first;
  std::vector<unsigned char> m_buffer;
  int m_nextZ = 0;
};

// --- one multi-page TIFF -----------------------------------------------------------------------------

class MultiPageTiffSource final : public SliceSource {
public:
  explicit MultiPageTiffSource(const fs::path& path) : m_file(path) {
    m_info.path = path;
    m_info.format = "tiff-multipage";
    const tdir_t pages = TIFFNumberOfDirectories(m_file.get());
    m_first = readHeader(m_file, pages > 1 ? "page 0: " : "");
    checkVolumeSize(path, m_first.width, m_first.height, pages);
    m_info.width = int(m_first.width);
    m_info.height = int(m_first.height);
    m_info.depth = int(pages);
    setSampleType(m_info, m_first.type);
  }

  void readSlice(int z, float* out) override {
    checkZ(m_info, z, m_nextZ);
    const std::string where = "page " + std::to_string(z) + ": ";
    if (z != m_current) {
      m_file.clearMessages();
      const bool ok =
          z == m_current + 1 ? TIFFReadDirectory(m_file.get()) == 1 : TIFFSetDirectory(m_file.get(), tdir_t(z)) == 1;
      if (!ok) {
        throw IoError(fileMessage(
            m_info.path, where + "cannot read the page's directory (corrupt or truncated TIFF): " + m_file.message()));
      }
      m_current = z;
    }
    const TiffHeader h = readHeader(m_file, where);
    if (h.width != m_first.width || h.height != m_first.height || h.type != m_first.type) {
      throw InvalidInputError(
          fileMessage(m_info.path, where + "is " + h.description() + ", but page 0 is " + m_first.description()));
    }
    readImage(m_file, h, where, m_buffer, out);
  }

private:
  TiffFile m_file;
  TiffHeader m_first;
  std::vector<unsigned char> m_buffer;
  int m_current = 0;  // the directory libtiff has read
  int m_nextZ = 0;
};

}  // namespace

std::unique_ptr<SliceSource> openTiffSource(const std::filesystem::path& path) {
  std::error_code ec;
  const fs::file_status status = fs::status(path, ec);
  if (!fs::exists(status)) throw IoError(fileMessage(path, "no such file or folder"));
  if (fs::is_directory(status)) return std::make_unique<TiffStackSource>(path);
  return std::make_unique<MultiPageTiffSource>(path);
}

}  // namespace unfurl::volume::detail
