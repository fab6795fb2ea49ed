#pragma once
// Streaming input for the file readers: a chunked buffer over a file that hands out lines (text
// formats) or raw bytes (binary formats, or the binary body after a text header). Nothing holds
// the whole file. Errors name the file and the line or byte offset.

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <string_view>
#include <vector>

namespace unfurl {

/// Not thread-safe: one reader per thread.
class StreamReader {
public:
  /// Opens `path` for reading. \throw IoError if it is missing, a directory or unreadable.
  explicit StreamReader(std::filesystem::path path, std::size_t bufferSize = std::size_t(1) << 20);
  ~StreamReader();
  StreamReader(const StreamReader&) = delete;
  StreamReader& operator=(const StreamReader&) = delete;

  /// The next line without its "\n" or "\r\n"; false at end of file. The view is valid until the
  /// next call. \throw InvalidInputError for a line longer than maxLineLength().
  bool nextLine(std::string_view& line);
  /// nextLine() for the lines of a text header: \throw InvalidInputError naming the line for a NUL
  /// byte (it would cut a file name the header gives, and any message naming it, short).
  bool nextHeaderLine(std::string_view& line);
  /// Copies exactly `size` bytes. \throw InvalidInputError("truncated ...") if the file ends first.
  void read(void* destination, std::size_t size, std::string_view what = "data");
  /// Reads up to `size` bytes; returns how many (0 at end of file).
  std::size_t readSome(void* destination, std::size_t size);
  /// True when every byte has been consumed.
  bool atEnd();

  /// 1-based number of the line last returned by nextLine() (0 before the first).
  std::size_t lineNumber() const noexcept { return m_line; }
  /// Byte offset of the next unread byte.
  std::uint64_t offset() const noexcept { return m_consumedBefore + m_pos; }
  std::uint64_t fileSize() const noexcept { return m_fileSize; }
  /// Bytes not yet consumed.
  std::uint64_t remaining() const noexcept { return m_fileSize - offset(); }
  const std::filesystem::path& path() const noexcept { return m_path; }

  static constexpr std::size_t maxLineLength() { return std::size_t(64) << 20; }

  /// Throws InvalidInputError "<path>: line <n>: <what>".
  [[noreturn]] void failAtLine(std::string_view what) const;
  /// Throws InvalidInputError "<path>: byte <offset>: <what>".
  [[noreturn]] void failAtByte(std::string_view what, std::uint64_t offset) const;
  [[noreturn]] void failAtByte(std::string_view what) const { failAtByte(what, offset()); }

private:
  bool fill();  // moves unread bytes to the front and reads more; false if nothing was added

  std::filesystem::path m_path;
  std::FILE* m_file = nullptr;
  std::vector<char> m_buffer;
  std::size_t m_pos = 0, m_end = 0;
  std::uint64_t m_consumedBefore = 0;  // file offset of m_buffer[0]
  std::uint64_t m_fileSize = 0;
  std::size_t m_line = 0;
  bool m_eof = false;
};

// --- Token parsing for text formats -------------------------------------------------------------

/// Removes and returns the next token delimited by spaces, tabs or '\r' (empty at end).
std::string_view nextToken(std::string_view& text) noexcept;
/// Whole-token number parsing (no trailing characters allowed); accepts a leading '+'.
/// Non-finite values ("nan", "inf") parse; callers decide whether they are allowed.
bool parseNumber(std::string_view token, double& value) noexcept;
bool parseNumber(std::string_view token, float& value) noexcept;
bool parseNumber(std::string_view token, std::int64_t& value) noexcept;
bool parseNumber(std::string_view token, std::uint64_t& value) noexcept;
/// Quotes a token for an error message, cut to 40 characters and with control bytes escaped.
std::string quoteToken(std::string_view token);

}  // namespace unfurl
