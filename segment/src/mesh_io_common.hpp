#pragma once
// Internal helpers shared by the OBJ, OFF and STL readers and writers: progress by bytes, text
// checks, shortest round-trip number output into an AtomicFile, unit normals. Not installed.

#include <cfloat>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <string>
#include <string_view>

#include "unfurl/core/atomic_file.hpp"
#include "unfurl/core/error.hpp"
#include "unfurl/core/math.hpp"
#include "unfurl/core/progress.hpp"
#include "unfurl/core/stream_reader.hpp"
#include "unfurl/segment/mesh.hpp"

namespace unfurl::segment::detail {

/// Reports the fraction of a file consumed, at most once per kStepBytes (and once at the end).
/// Cancellation surfaces as CancelledError from update()/finish().
class ByteProgress {
public:
  static constexpr std::uint64_t kStepBytes = std::uint64_t(4) << 20;

  ByteProgress(const Progress& progress, std::uint64_t totalBytes, std::string_view stage)
      : m_progress(progress), m_total(totalBytes), m_stage(stage) {
    m_progress.report(0.0, m_stage);
  }
  /// `offset`: bytes consumed so far.
  void update(std::uint64_t offset) {
    if (offset >= m_next) {
      m_next = offset + kStepBytes;
      m_progress.report(m_total ? double(offset) / double(m_total) : 1.0, m_stage);
    }
  }
  void finish() const { m_progress.report(1.0, m_stage); }

private:
  Progress m_progress;
  std::uint64_t m_total;
  std::uint64_t m_next = kStepBytes;
  std::string_view m_stage;
};

/// Position of the first byte that does not belong in a text file (a control byte other than tab,
/// CR, FF, VT), or npos. Bytes >= 0x80 (UTF-8 in names and comments) are text.
inline std::size_t findBinaryByte(std::string_view line) noexcept {
  for (std::size_t i = 0; i < line.size(); ++i) {
    const auto c = static_cast<unsigned char>(line[i]);
    if (c < 0x20 && c != '\t' && c != '\r' && c != '\f' && c != '\v') return i;
  }
  return std::string_view::npos;
}

/// Throws InvalidInputError naming the line if it holds binary bytes.
inline void requireTextLine(const std::filesystem::path& path, std::size_t lineNumber, std::string_view line) {
  const std::size_t bad = findBinaryByte(line);
  if (bad != std::string_view::npos) {
    static const char* hex = "0123456789abcdef";
    const auto c = static_cast<unsigned char>(line[bad]);
    std::string what = "byte 0x";
    what += hex[c >> 4];
    what += hex[c & 15];
    what += " at column " + std::to_string(bad + 1) + ": not a text file (binary data)";
    throw InvalidInputError(lineMessage(path, lineNumber, what));
  }
}

/// Removes a UTF-8 byte order mark at the start of the first line.
inline void stripUtf8Bom(std::string_view& line) noexcept {
  if (line.size() >= 3 && line.compare(0, 3, "\xEF\xBB\xBF") == 0) line.remove_prefix(3);
}

/// Squared lengths within this of 1 are unit length up to rounding: such normals are kept as they
/// are, so that a written normal reads back bit-exactly instead of being renormalized.
inline constexpr double kUnitLengthSlack = 8.0 * DBL_EPSILON;

/// `n` scaled to unit length (zero stays zero); already-unit vectors are returned unchanged.
inline Vec3d unitNormal(Vec3d n) {
  const double n2 = squaredNorm(n);
  if (std::fabs(n2 - 1.0) <= kUnitLengthSlack) return n;
  return normalized(n);
}

/// Checks a mesh before writing: valid indices and finite positions, and finite normals and uvs
/// when they are written (files with NaN or Inf could not be read back).
/// \throw InvalidInputError naming the file and the vertex.
inline void requireWritableMesh(const std::filesystem::path& path, const Mesh& mesh, bool normals, bool uvs) {
  mesh.validate(path.string());
  const auto fail = [&path](const char* what, std::size_t v) {
    throw InvalidInputError(fileMessage(path, "cannot write vertex " + std::to_string(v) + ": non-finite " + what));
  };
  for (std::size_t v = 0; v < mesh.positions.size(); ++v) {
    if (!isFinite(mesh.positions[v])) fail("position", v);
  }
  for (std::size_t v = 0; normals && v < mesh.normals.size(); ++v) {
    if (!isFinite(mesh.normals[v])) fail("normal", v);
  }
  for (std::size_t v = 0; uvs && v < mesh.uvs.size(); ++v) {
    if (!isFinite(mesh.uvs[v])) fail("texture coordinate", v);
  }
}

/// Buffered text output into an AtomicFile, numbers in the shortest form that reads back exactly.
/// Not thread-safe.
class TextWriter {
public:
  static constexpr std::size_t kFlushBytes = std::size_t(1) << 20;

  explicit TextWriter(AtomicFile& file) : m_file(file) { m_buffer.reserve(kFlushBytes + 1024); }

  void put(std::string_view text) { m_buffer.append(text); }
  void put(char c) { m_buffer.push_back(c); }
  void putNumber(double value) { appendChars(value); }
  void putNumber(float value) { appendChars(value); }
  void putNumber(std::uint64_t value) { appendChars(value); }
  /// Ends a line and flushes when the buffer is full.
  void endLine() {
    m_buffer.push_back('\n');
    if (m_buffer.size() >= kFlushBytes) flush();
  }
  void flush() {
    m_file.write(m_buffer);
    m_buffer.clear();
  }

private:
  template <typename T>
  void appendChars(T value) {
    char text[64];
    const auto result = std::to_chars(text, text + sizeof(text), value);
    m_buffer.append(text, result.ptr);
  }

  AtomicFile& m_file;
  std::string m_buffer;
};

}  // namespace unfurl::segment::detail
