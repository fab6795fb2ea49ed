#pragma once
// Internal: what the NRRD, MetaImage and TIFF sources share. Sample types and their conversion to
// float (byte swap included), the size limits every header is checked against before anything is
// allocated, and a streamed reader of z-slices stored one after another in a raw, zlib/gzip or
// ASCII data file. Nothing here holds more than one chunk of the data file. No OpenVDB.

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "slice_source.hpp"

namespace unfurl::volume::detail {

enum class SampleType { Int8, UInt8, Int16, UInt16, Int32, UInt32, Float32, Float64 };

/// "int8", "uint8", ..., "float32", "float64" (the SliceSourceInfo::dtype spelling).
const char* sampleTypeName(SampleType type) noexcept;
std::size_t sampleBytes(SampleType type) noexcept;
/// True for the types whose values float does not hold exactly (32-bit integers, float64).
bool losesPrecisionAsFloat(SampleType type) noexcept;

/// Sets info.dtype and, for 32-bit integers and float64, adds the precision warning to
/// info.warnings.
void setSampleType(SliceSourceInfo& info, SampleType type);

/// Converts `count` samples stored at `in` (in big-endian byte order if `bigEndian`, little-endian
/// otherwise; `in` needs no alignment) to float. Integers of up to 16 bits convert exactly.
void convertSamples(const void* in, std::size_t count, SampleType type, bool bigEndian, float* out) noexcept;
/// The same for samples in the machine's byte order (what libtiff hands out).
void convertNativeSamples(const void* in, std::size_t count, SampleType type, float* out) noexcept;

/// Volumes larger than this many voxels are refused before any allocation.
constexpr std::uint64_t kMaxVoxels = std::uint64_t(1) << 40;
/// Slices larger than this many voxels are refused too (a slice is held in memory as floats).
constexpr std::uint64_t kMaxSliceVoxels = std::uint64_t(1) << 32;

/// Checks header sizes (each > 0 and within int, the slice and the volume within the limits above,
/// the product computed without overflow). \throw InvalidInputError fileMessage(path, ...) naming
/// the sizes and the limit.
void checkVolumeSize(const std::filesystem::path& path, std::uint64_t width, std::uint64_t height, std::uint64_t depth);

/// "64 x 64 x 32".
std::string sizeText(std::uint64_t width, std::uint64_t height, std::uint64_t depth);

enum class DataEncoding {
  Raw,    ///< samples as bytes
  Zlib,   ///< one zlib or gzip stream (detected from its header; concatenated gzip members too)
  Ascii,  ///< numbers as text separated by white space or commas
};

/// Where and how the samples of a volume are stored: width × height × depth samples, x fastest,
/// one z-slice after another.
struct RawLayout {
  std::filesystem::path dataPath;    ///< the file holding the samples
  std::filesystem::path headerPath;  ///< the header naming it (the same file for attached data)
  DataEncoding encoding = DataEncoding::Raw;
  SampleType type = SampleType::UInt8;
  bool bigEndian = false;
  int width = 0, height = 0, depth = 0;
  /// Byte offset in the data file where the stored (possibly compressed) data begins.
  std::uint64_t offset = 0;
  /// Raw only: the samples are the last bytes of the file, `offset` is ignored (NRRD byte skip -1,
  /// MetaImage HeaderSize -1).
  bool dataAtEnd = false;
  /// Zlib only: decoded bytes to skip before the first sample (NRRD byte skip with gzip).
  std::uint64_t skipDecoded = 0;
  /// Zlib only: the compressed stream is at most this many bytes (MetaImage CompressedDataSize).
  std::optional<std::uint64_t> compressedBytes;
  /// Bytes read from the file at a time (tests make it small to exercise chunk boundaries).
  std::size_t chunkBytes = std::size_t(4) << 20;
};

/// Reads the slices of a RawLayout in increasing z (gaps allowed; raw data seeks over them,
/// compressed and text data decode and discard). Opening checks that the data file exists and,
/// for raw data, that it holds every byte the header implies.
/// Not thread-safe: one reader per thread.
class RawSliceReader {
public:
  /// \throw IoError (missing data file, "truncated: header says ..."), InvalidInputError.
  explicit RawSliceReader(RawLayout layout);
  ~RawSliceReader();
  RawSliceReader(const RawSliceReader&) = delete;
  RawSliceReader& operator=(const RawSliceReader&) = delete;

  const RawLayout& layout() const noexcept { return m_layout; }
  /// Writes slice z as width × height floats. \throw IoError for truncated or corrupt data,
  /// InvalidInputError for text that is not a number, InternalError when z does not increase.
  void readSlice(int z, float* out);

private:
  void openFile();
  void seekTo(std::uint64_t offset);
  /// Zlib: decodes exactly `size` bytes into `destination` (nullptr: discard).
  void inflateBytes(unsigned char* destination, std::uint64_t size);
  /// Ascii: parses `count` numbers into `out` (nullptr: discard).
  void parseNumbers(float* out, std::uint64_t count);
  bool fillText();
  std::string describe() const;   // "header says 64 x 64 x 32 uint16 (262144 bytes)"
  std::string whereFrom() const;  // " (data file of header.nhdr)" or ""
  [[noreturn]] void failTruncated(const std::string& what) const;

  struct FileCloser {
    void operator()(std::FILE* file) const noexcept { std::fclose(file); }
  };
  struct Inflater;

  RawLayout m_layout;
  std::unique_ptr<std::FILE, FileCloser> m_file;
  std::uint64_t m_fileSize = 0;
  std::uint64_t m_sliceSamples = 0, m_sliceBytes = 0;
  int m_nextZ = 0;                   // the first slice readSlice may be asked for
  bool m_failed = false;             // a read threw: the stream position is unknown
  std::vector<unsigned char> m_raw;  // one chunk of stored bytes
  // Zlib state (a z_stream behind a pointer keeps zlib.h out of this header).
  std::unique_ptr<Inflater> m_inflater;
  std::uint64_t m_decoded = 0;         // decoded bytes handed out so far (skip included)
  std::uint64_t m_compressedRead = 0;  // compressed bytes read from the file so far
  // Ascii state.
  std::string m_text;
  std::size_t m_textPos = 0;
  bool m_textEof = false;
  std::uint64_t m_parsed = 0;  // numbers parsed so far
};

/// A SliceSource over a RawSliceReader (what NRRD and MetaImage open).
std::unique_ptr<SliceSource> makeRawSource(SliceSourceInfo info, RawLayout layout);

/// \throw IoError "<data>: no such file (data file of <header>)" when the data file is missing or a
/// folder.
void requireDataFile(const std::filesystem::path& dataPath, const std::filesystem::path& headerPath);

/// Scans `lines` newlines forward from `offset` in `path`; returns the offset after the last.
/// \throw IoError if the file ends first.
std::uint64_t skipLines(const std::filesystem::path& path, std::uint64_t offset, std::uint64_t lines);

/// True when a data-file value names several files (NRRD's "LIST" and "<format> <min> <max> <step>
/// [<subdim>]" forms, MetaImage's LIST and printf patterns), which unfurl does not read.
bool namesSeveralFiles(std::string_view value);

/// Lower-case ASCII copy.
std::string lowerAscii(std::string_view text);
/// `text` without leading and trailing spaces, tabs and '\r'.
std::string_view trimSpaces(std::string_view text) noexcept;

}  // namespace unfurl::volume::detail
