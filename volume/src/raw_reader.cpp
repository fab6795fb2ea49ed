#include "raw_reader.hpp"

#include <sys/stat.h>
#include <zlib.h>

#include <algorithm>
#include <bit>
#include <cerrno>
#include <climits>
#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <new>
#include <string>

#include "unfurl/core/error.hpp"
#include "unfurl/core/stream_reader.hpp"

namespace unfurl::volume::detail {
namespace {

namespace fs = std::filesystem;

/// Deflate cannot expand data by more than this factor (1032:1 is the format's limit), so a
/// compressed stream of n bytes decodes to at most n × 1032 bytes (plus headers of concatenated
/// members, far below the slack).
constexpr std::uint64_t kMaxDeflateRatio = 1032;
constexpr std::uint64_t kDeflateSlack = 1 << 16;

template <typename T>
T loadSwapped(const unsigned char* p) noexcept {
  if constexpr (sizeof(T) == 1) {
    return std::bit_cast<T>(*p);
  } else if constexpr (sizeof(T) == 2) {
    std::uint16_t u;
    std::memcpy(&u, p, 2);
    return std::bit_cast<T>(__builtin_bswap16(u));
  } else if constexpr (sizeof(T) == 4) {
    std::uint32_t u;
    std::memcpy(&u, p, 4);
    return std::bit_cast<T>(__builtin_bswap32(u));
  } else {
    std::uint64_t u;
    std::memcpy(&u, p, 8);
    return std::bit_cast<T>(__builtin_bswap64(u));
  }
}

template <typename T>
void convertTyped(const unsigned char* in, std::size_t count, bool swap, float* out) noexcept {
  if (swap && sizeof(T) > 1) {
    for (std::size_t i = 0; i < count; ++i) out[i] = static_cast<float>(loadSwapped<T>(in + i * sizeof(T)));
  } else {
    for (std::size_t i = 0; i < count; ++i) {
      T value;
      std::memcpy(&value, in + i * sizeof(T), sizeof(T));
      out[i] = static_cast<float>(value);
    }
  }
}

std::uint64_t statFileSize(const fs::path& path, const std::string& suffix) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) {
    throw IoError(fileMessage(path, (errno == ENOENT ? std::string("no such file") : std::strerror(errno)) + suffix));
  }
  if (S_ISDIR(st.st_mode)) throw IoError(fileMessage(path, "is a folder, expected a data file" + suffix));
  return std::uint64_t(st.st_size);
}

bool isSeparator(char c) noexcept { return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == ','; }

/// Whether `value` (parsed from text) is a valid sample of an integer `type`.
bool fitsInteger(double value, SampleType type) noexcept {
  if (std::floor(value) != value) return false;
  switch (type) {
    case SampleType::Int8: return value >= -128 && value <= 127;
    case SampleType::UInt8: return value >= 0 && value <= 255;
    case SampleType::Int16: return value >= -32768 && value <= 32767;
    case SampleType::UInt16: return value >= 0 && value <= 65535;
    case SampleType::Int32: return value >= -2147483648.0 && value <= 2147483647.0;
    case SampleType::UInt32: return value >= 0 && value <= 4294967295.0;
    default: return true;
  }
}

}  // namespace

// --- sample types -------------------------------------------------------------------------------

const char* sampleTypeName(SampleType type) noexcept {
  switch (type) {
    case SampleType::Int8: return "int8";
    case SampleType::UInt8: return "uint8";
    case SampleType::Int16: return "int16";
    case SampleType::UInt16: return "uint16";
    case SampleType::Int32: return "int32";
    case SampleType::UInt32: return "uint32";
    case SampleType::Float32: return "float32";
    case SampleType::Float64: return "float64";
  }
  return "unknown";
}

std::size_t sampleBytes(SampleType type) noexcept {
  switch (type) {
    case SampleType::Int8:
    case SampleType::UInt8: return 1;
    case SampleType::Int16:
    case SampleType::UInt16: return 2;
    case SampleType::Int32:
    case SampleType::UInt32:
    case SampleType::Float32: return 4;
    case SampleType::Float64: return 8;
  }
  return 1;
}

bool losesPrecisionAsFloat(SampleType type) noexcept {
  return type == SampleType::Int32 || type == SampleType::UInt32 || type == SampleType::Float64;
}

void setSampleType(SliceSourceInfo& info, SampleType type) {
  info.dtype = sampleTypeName(type);
  if (type == SampleType::Float64) {
    info.warnings.push_back(fileMessage(info.path,
                                        "float64 samples are converted to float32: values lose precision beyond 24 "
                                        "significant bits and magnitudes beyond 3.4e38 become infinite"));
  } else if (losesPrecisionAsFloat(type)) {
    info.warnings.push_back(fileMessage(info.path, std::string(sampleTypeName(type)) +
                                                       " samples are converted to float32: values beyond 2^24 "
                                                       "(16777216) in magnitude lose precision"));
  }
}

void convertSamples(const void* in, std::size_t count, SampleType type, bool bigEndian, float* out) noexcept {
  const auto* bytes = static_cast<const unsigned char*>(in);
  const bool swap = bigEndian != (std::endian::native == std::endian::big);
  switch (type) {
    case SampleType::Int8: convertTyped<std::int8_t>(bytes, count, swap, out); break;
    case SampleType::UInt8: convertTyped<std::uint8_t>(bytes, count, swap, out); break;
    case SampleType::Int16: convertTyped<std::int16_t>(bytes, count, swap, out); break;
    case SampleType::UInt16: convertTyped<std::uint16_t>(bytes, count, swap, out); break;
    case SampleType::Int32: convertTyped<std::int32_t>(bytes, count, swap, out); break;
    case SampleType::UInt32: convertTyped<std::uint32_t>(bytes, count, swap, out); break;
    case SampleType::Float32: convertTyped<float>(bytes, count, swap, out); break;
    case SampleType::Float64: convertTyped<double>(bytes, count, swap, out); break;
  }
}

void convertNativeSamples(const void* in, std::size_t count, SampleType type, float* out) noexcept {
  convertSamples(in, count, type, std::endian::native == std::endian::big, out);
}

// --- sizes ----------------------------------------------------------------------------------------

std::string sizeText(std::uint64_t width, std::uint64_t height, std::uint64_t depth) {
  return std::to_string(width) + " x " + std::to_string(height) + " x " + std::to_string(depth);
}

void checkVolumeSize(const fs::path& path, std::uint64_t width, std::uint64_t height, std::uint64_t depth) {
  const std::string sizes = "sizes " + sizeText(width, height, depth);
  if (width == 0 || height == 0 || depth == 0) {
    throw InvalidInputError(fileMessage(path, sizes + ": every size must be at least 1"));
  }
  constexpr std::uint64_t kIntMax = std::uint64_t(std::numeric_limits<int>::max());
  if (width > kIntMax || height > kIntMax || depth > kIntMax) {
    throw InvalidInputError(fileMessage(path, sizes + ": a size exceeds " + std::to_string(kIntMax)));
  }
  std::uint64_t slice = 0, voxels = 0;
  const bool overflow = __builtin_mul_overflow(width, height, &slice) || __builtin_mul_overflow(slice, depth, &voxels);
  if (overflow || voxels > kMaxVoxels) {
    throw InvalidInputError(fileMessage(path, sizes +
                                                  (overflow ? std::string(": the voxel count overflows 64 bits")
                                                            : " = " + std::to_string(voxels) + " voxels") +
                                                  ", more than the limit of 2^40 (" + std::to_string(kMaxVoxels) +
                                                  ") voxels"));
  }
  if (slice > kMaxSliceVoxels) {
    throw InvalidInputError(fileMessage(path, sizes + ": a slice of " + std::to_string(slice) +
                                                  " voxels exceeds the limit of 2^32 (" +
                                                  std::to_string(kMaxSliceVoxels) + ") voxels per slice"));
  }
}

// --- text helpers -----------------------------------------------------------------------------------

std::string lowerAscii(std::string_view text) {
  std::string lower(text);
  for (char& c : lower)
    if (c >= 'A' && c <= 'Z') c = char(c - 'A' + 'a');
  return lower;
}

std::string_view trimSpaces(std::string_view text) noexcept {
  const auto space = [](char c) { return c == ' ' || c == '\t' || c == '\r'; };
  while (!text.empty() && space(text.front())) text.remove_prefix(1);
  while (!text.empty() && space(text.back())) text.remove_suffix(1);
  return text;
}

void requireDataFile(const fs::path& dataPath, const fs::path& headerPath) {
  statFileSize(dataPath, headerPath.empty() || headerPath == dataPath ? std::string()
                                                                      : " (data file of " + headerPath.string() + ")");
}

std::uint64_t skipLines(const fs::path& path, std::uint64_t offset, std::uint64_t lines) {
  if (lines == 0) return offset;
  const std::unique_ptr<std::FILE, int (*)(std::FILE*)> owner(std::fopen(path.c_str(), "rb"), std::fclose);
  std::FILE* file = owner.get();
  if (!file) throw IoError(fileMessage(path, std::string("cannot open: ") + std::strerror(errno)));
  std::uint64_t found = 0, position = offset;
  bool ok = ::fseeko(file, off_t(offset), SEEK_SET) == 0;
  std::vector<char> buffer(std::size_t(1) << 16);
  while (ok && found < lines) {
    const std::size_t got = std::fread(buffer.data(), 1, buffer.size(), file);
    if (got == 0) break;
    for (std::size_t i = 0; i < got && found < lines; ++i) {
      if (buffer[i] == '\n') {
        ++found;
        if (found == lines) position += i + 1;
      }
    }
    if (found < lines) position += got;
  }
  if (found < lines) {
    throw IoError(fileMessage(
        path, "line skip " + std::to_string(lines) + ": the data has only " + std::to_string(found) + " lines"));
  }
  return position;
}

// --- RawSliceReader ---------------------------------------------------------------------------------

struct RawSliceReader::Inflater {
  z_stream stream{};
  bool initialized = false;
  bool ended = false;                  // the last member's end was reached
  bool gzip = false;                   // the stream has a gzip header (else zlib)
  std::vector<unsigned char> scratch;  // decoded bytes that are discarded

  Inflater() = default;
  Inflater(const Inflater&) = delete;
  Inflater& operator=(const Inflater&) = delete;
  ~Inflater() {
    if (initialized) inflateEnd(&stream);
  }
};

RawSliceReader::RawSliceReader(RawLayout layout) : m_layout(std::move(layout)) {
  const RawLayout& l = m_layout;
  checkVolumeSize(l.headerPath.empty() ? l.dataPath : l.headerPath, std::uint64_t(std::max(l.width, 0)),
                  std::uint64_t(std::max(l.height, 0)), std::uint64_t(std::max(l.depth, 0)));
  m_sliceSamples = std::uint64_t(l.width) * std::uint64_t(l.height);
  m_sliceBytes = m_sliceSamples * sampleBytes(l.type);
  m_layout.chunkBytes = std::max(m_layout.chunkBytes, sampleBytes(l.type));
  m_layout.chunkBytes -= m_layout.chunkBytes % sampleBytes(l.type);
  m_fileSize = statFileSize(l.dataPath, whereFrom());
  const std::uint64_t needed = m_sliceBytes * std::uint64_t(l.depth);

  if (l.encoding == DataEncoding::Raw) {
    if (l.dataAtEnd) {
      if (needed > m_fileSize) failTruncated("the file holds " + std::to_string(m_fileSize) + " bytes");
      m_layout.offset = m_fileSize - needed;
    } else {
      if (l.offset > m_fileSize) {
        throw IoError(fileMessage(l.dataPath, "the data should start at byte " + std::to_string(l.offset) +
                                                  ", past the end of the file (" + std::to_string(m_fileSize) +
                                                  " bytes)" + whereFrom()));
      }
      if (m_fileSize - l.offset < needed) {
        failTruncated("the data holds " + std::to_string(m_fileSize - l.offset) + " bytes");
      }
    }
  } else {
    if (l.offset > m_fileSize) {
      throw IoError(fileMessage(l.dataPath, "the data should start at byte " + std::to_string(l.offset) +
                                                ", past the end of the file (" + std::to_string(m_fileSize) +
                                                " bytes)" + whereFrom()));
    }
    const std::uint64_t stored = m_fileSize - l.offset;
    if (l.encoding == DataEncoding::Zlib) {
      std::uint64_t compressed = stored;
      if (l.compressedBytes) {
        if (*l.compressedBytes > stored) {
          failTruncated("the compressed data size is " + std::to_string(*l.compressedBytes) +
                        " bytes but the file holds " + std::to_string(stored) + " bytes of data");
        }
        compressed = *l.compressedBytes;
      }
      const std::uint64_t wanted = needed + l.skipDecoded;
      if (compressed < (wanted - std::min(wanted, kDeflateSlack)) / kMaxDeflateRatio) {
        failTruncated(std::to_string(compressed) + " compressed bytes can hold at most " +
                      std::to_string(compressed * kMaxDeflateRatio + kDeflateSlack) + " bytes");
      }
    } else {
      // Every number takes at least one character and one separator (the last needs none).
      const std::uint64_t samples = m_sliceSamples * std::uint64_t(l.depth);
      if (stored / 2 + 1 < samples) {
        throw IoError(fileMessage(l.dataPath, "truncated: header says " + sizeText(l.width, l.height, l.depth) +
                                                  " samples but " + std::to_string(stored) +
                                                  " bytes of text hold at most " + std::to_string(stored / 2 + 1) +
                                                  whereFrom()));
      }
    }
  }
  openFile();
}

RawSliceReader::~RawSliceReader() = default;

void RawSliceReader::openFile() {
  m_file.reset(std::fopen(m_layout.dataPath.c_str(), "rb"));
  if (!m_file.get()) {
    throw IoError(fileMessage(m_layout.dataPath, std::string("cannot open: ") + std::strerror(errno) + whereFrom()));
  }
  seekTo(m_layout.offset);
}

void RawSliceReader::seekTo(std::uint64_t offset) {
  if (::fseeko(m_file.get(), off_t(offset), SEEK_SET) != 0) {
    throw IoError(fileMessage(m_layout.dataPath, "cannot seek to byte " + std::to_string(offset) + ": " +
                                                     std::strerror(errno) + whereFrom()));
  }
}

std::string RawSliceReader::describe() const {
  const RawLayout& l = m_layout;
  return "header says " + sizeText(l.width, l.height, l.depth) + " " + sampleTypeName(l.type) + " (" +
         std::to_string(m_sliceBytes * std::uint64_t(l.depth)) + " bytes)";
}

std::string RawSliceReader::whereFrom() const {
  const RawLayout& l = m_layout;
  if (l.headerPath.empty() || l.headerPath == l.dataPath) return "";
  return " (data file of " + l.headerPath.string() + ")";
}

void RawSliceReader::failTruncated(const std::string& what) const {
  throw IoError(fileMessage(m_layout.dataPath, "truncated: " + describe() + " but " + what + whereFrom()));
}

void RawSliceReader::readSlice(int z, float* out) {
  const RawLayout& l = m_layout;
  if (m_failed) {
    throw IoError(
        fileMessage(l.dataPath, "cannot read slice " + std::to_string(z) + ": an earlier read failed" + whereFrom()));
  }
  if (z < m_nextZ || z >= l.depth) {
    throw InternalError(fileMessage(l.dataPath, "readSlice(" + std::to_string(z) +
                                                    "): slices must be read in "
                                                    "increasing z within [0, " +
                                                    std::to_string(l.depth) + "); the next readable slice is " +
                                                    std::to_string(m_nextZ)));
  }
  const std::size_t bytesPerSample = sampleBytes(l.type);
  const std::size_t chunk = l.chunkBytes;
  try {
    if (m_raw.empty() && l.encoding != DataEncoding::Ascii) m_raw.resize(std::min<std::uint64_t>(chunk, m_sliceBytes));
  } catch (const std::bad_alloc&) {
    throw OutOfMemoryError(fileMessage(l.dataPath, "not enough memory for a read buffer"));
  }
  const int skipSlices = z - m_nextZ;
  m_failed = true;  // until the slice is complete: a failure leaves the stream position unknown

  switch (l.encoding) {
    case DataEncoding::Raw: {
      const std::uint64_t start = l.offset + std::uint64_t(z) * m_sliceBytes;
      seekTo(start);
      std::uint64_t done = 0;
      while (done < m_sliceBytes) {
        const std::size_t n = std::size_t(std::min<std::uint64_t>(m_raw.size(), m_sliceBytes - done));
        const std::size_t got = std::fread(m_raw.data(), 1, n, m_file.get());
        if (got != n) {
          const std::string reason =
              std::ferror(m_file.get()) ? std::string(std::strerror(errno)) : "the file got shorter";
          throw IoError(fileMessage(l.dataPath, "cannot read slice " + std::to_string(z) + " at byte " +
                                                    std::to_string(start + done + got) + ": " + reason + whereFrom()));
        }
        convertSamples(m_raw.data(), n / bytesPerSample, l.type, l.bigEndian, out + done / bytesPerSample);
        done += n;
      }
      break;
    }
    case DataEncoding::Zlib: {
      if (m_decoded == 0 && l.skipDecoded > 0) inflateBytes(nullptr, l.skipDecoded);
      if (skipSlices > 0) inflateBytes(nullptr, std::uint64_t(skipSlices) * m_sliceBytes);
      std::vector<unsigned char> decoded(std::size_t(std::min<std::uint64_t>(chunk, m_sliceBytes)));
      std::uint64_t done = 0;
      while (done < m_sliceBytes) {
        const std::size_t n = std::size_t(std::min<std::uint64_t>(decoded.size(), m_sliceBytes - done));
        inflateBytes(decoded.data(), n);
        convertSamples(decoded.data(), n / bytesPerSample, l.type, l.bigEndian, out + done / bytesPerSample);
        done += n;
      }
      break;
    }
    case DataEncoding::Ascii: {
      if (skipSlices > 0) parseNumbers(nullptr, std::uint64_t(skipSlices) * m_sliceSamples);
      parseNumbers(out, m_sliceSamples);
      break;
    }
  }
  m_nextZ = z + 1;
  m_failed = false;
}

void RawSliceReader::inflateBytes(unsigned char* destination, std::uint64_t size) {
  const RawLayout& l = m_layout;
  if (!m_inflater) {
    m_inflater = std::make_unique<Inflater>();
    if (inflateInit2(&m_inflater->stream, 15 + 32) != Z_OK) {
      throw OutOfMemoryError(fileMessage(l.dataPath, "cannot initialize zlib"));
    }
    m_inflater->initialized = true;
  }
  Inflater& inf = *m_inflater;
  z_stream& s = inf.stream;
  const std::uint64_t limit = l.compressedBytes ? *l.compressedBytes : m_fileSize - l.offset;
  const std::uint64_t totalBytes = m_sliceBytes * std::uint64_t(l.depth) + l.skipDecoded;
  const auto streamName = [&] { return std::string(inf.gzip ? "gzip" : "zlib"); };
  const auto refill = [&]() -> bool {
    if (m_compressedRead >= limit) return false;
    const std::size_t n = std::size_t(std::min<std::uint64_t>(m_raw.size(), limit - m_compressedRead));
    const std::size_t got = std::fread(m_raw.data(), 1, n, m_file.get());
    if (got == 0) {
      if (std::ferror(m_file.get())) {
        throw IoError(fileMessage(l.dataPath, std::string("read failed: ") + std::strerror(errno) + whereFrom()));
      }
      return false;
    }
    if (m_compressedRead == 0) inf.gzip = got >= 2 && m_raw[0] == 0x1f && m_raw[1] == 0x8b;
    m_compressedRead += got;
    s.next_in = m_raw.data();
    s.avail_in = uInt(got);
    return true;
  };

  std::uint64_t produced = 0;
  while (produced < size) {
    if (inf.ended) {
      failTruncated("the " + streamName() + " data holds " + std::to_string(m_decoded) + " bytes");
    }
    if (s.avail_in == 0 && !refill()) {
      throw IoError(fileMessage(l.dataPath, "truncated " + streamName() + " stream: it ends after " +
                                                std::to_string(m_decoded) + " of the " + std::to_string(totalBytes) +
                                                " bytes the header implies (" + sizeText(l.width, l.height, l.depth) +
                                                " " + sampleTypeName(l.type) + ")" + whereFrom()));
    }
    unsigned char* target = destination;
    std::size_t room = std::size_t(std::min<std::uint64_t>(size - produced, std::uint64_t(1) << 30));
    if (!target) {
      if (inf.scratch.empty()) inf.scratch.resize(std::min<std::size_t>(l.chunkBytes, std::size_t(1) << 20));
      target = inf.scratch.data();
      room = std::min(room, inf.scratch.size());
    } else {
      target += produced;
    }
    s.next_out = target;
    s.avail_out = uInt(room);
    const int rc = inflate(&s, Z_NO_FLUSH);
    const std::size_t got = room - s.avail_out;
    produced += got;
    m_decoded += got;
    if (rc == Z_STREAM_END) {
      // A gzip file may hold several members one after another: go on with the next if one follows.
      if (s.avail_in == 0) refill();
      if (s.avail_in >= 2 && s.next_in[0] == 0x1f && s.next_in[1] == 0x8b) {
        inflateReset(&s);
      } else {
        inf.ended = true;
      }
    } else if (rc == Z_MEM_ERROR) {
      throw OutOfMemoryError(fileMessage(l.dataPath, "zlib ran out of memory" + whereFrom()));
    } else if (rc == Z_DATA_ERROR || rc == Z_NEED_DICT || rc == Z_STREAM_ERROR) {
      throw IoError(fileMessage(l.dataPath, "corrupt " + streamName() + " data after " + std::to_string(m_decoded) +
                                                " decoded bytes: " + (s.msg ? s.msg : "invalid stream") + whereFrom()));
    }
    // Z_OK and Z_BUF_ERROR: go on (more input or more room is needed).
  }
}

bool RawSliceReader::fillText() {
  if (m_textEof) return false;
  m_text.erase(0, m_textPos);
  m_textPos = 0;
  const std::size_t old = m_text.size();
  m_text.resize(old + std::max<std::size_t>(m_layout.chunkBytes, 64));
  const std::size_t got = std::fread(m_text.data() + old, 1, m_text.size() - old, m_file.get());
  m_text.resize(old + got);
  if (got == 0) {
    if (std::ferror(m_file.get())) {
      throw IoError(fileMessage(m_layout.dataPath, std::string("read failed: ") + std::strerror(errno) + whereFrom()));
    }
    m_textEof = true;
    return false;
  }
  return true;
}

void RawSliceReader::parseNumbers(float* out, std::uint64_t count) {
  const RawLayout& l = m_layout;
  constexpr std::size_t kMaxToken = 1024;
  for (std::uint64_t i = 0; i < count; ++i) {
    // Skip separators, then find the end of the token (reading more text as needed).
    for (;;) {
      while (m_textPos < m_text.size() && isSeparator(m_text[m_textPos])) ++m_textPos;
      if (m_textPos < m_text.size() || !fillText()) break;
    }
    std::size_t end = m_textPos;
    for (;;) {
      while (end < m_text.size() && !isSeparator(m_text[end])) ++end;
      if (end < m_text.size() || end - m_textPos > kMaxToken) break;
      const std::size_t length = end - m_textPos;
      if (!fillText()) break;
      end = m_textPos + length;  // fillText moved the unread text to the front
    }
    if (end == m_textPos) {
      const std::uint64_t samples = m_sliceSamples * std::uint64_t(l.depth);
      throw IoError(fileMessage(l.dataPath, "truncated: header says " + sizeText(l.width, l.height, l.depth) +
                                                " samples (" + std::to_string(samples) + ") but the text holds " +
                                                std::to_string(m_parsed) + whereFrom()));
    }
    const std::string_view token(m_text.data() + m_textPos, end - m_textPos);
    double value = 0.0;
    const bool isInteger = l.type != SampleType::Float32 && l.type != SampleType::Float64;
    if (!parseNumber(token, value) || (isInteger && !fitsInteger(value, l.type))) {
      throw InvalidInputError(fileMessage(l.dataPath, "sample " + std::to_string(m_parsed) + ": " + quoteToken(token) +
                                                          " is not a " + sampleTypeName(l.type) + " number" +
                                                          whereFrom()));
    }
    if (out) out[i] = static_cast<float>(value);
    m_textPos = end;
    ++m_parsed;
  }
}

// --- the source -----------------------------------------------------------------------------------

namespace {

class RawSource final : public SliceSource {
public:
  RawSource(SliceSourceInfo info, RawLayout layout) : m_reader(std::move(layout)) { m_info = std::move(info); }
  void readSlice(int z, float* out) override { m_reader.readSlice(z, out); }

private:
  RawSliceReader m_reader;
};

}  // namespace

bool namesSeveralFiles(std::string_view value) {
  if (value == "LIST" || value.substr(0, 5) == "LIST ") return true;
  if (value.find('%') == std::string_view::npos) return false;
  std::string_view rest = value;
  int tokens = 0;
  while (!nextToken(rest).empty()) ++tokens;
  return tokens >= 4;
}

std::unique_ptr<SliceSource> makeRawSource(SliceSourceInfo info, RawLayout layout) {
  info.width = layout.width;
  info.height = layout.height;
  info.depth = layout.depth;
  return std::make_unique<RawSource>(std::move(info), std::move(layout));
}

}  // namespace unfurl::volume::detail
