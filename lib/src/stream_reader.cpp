#include "unfurl/core/stream_reader.hpp"

#include <sys/stat.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cstring>
#include <string>

#include "unfurl/core/error.hpp"

namespace unfurl {

StreamReader::StreamReader(std::filesystem::path path, std::size_t bufferSize) : m_path(std::move(path)) {
  struct stat st {};
  if (::stat(m_path.c_str(), &st) != 0) {
    throw IoError(fileMessage(m_path, errno == ENOENT ? "no such file" : std::strerror(errno)));
  }
  if (S_ISDIR(st.st_mode)) throw IoError(fileMessage(m_path, "is a folder, expected a file"));
  m_file = std::fopen(m_path.c_str(), "rb");
  if (!m_file) throw IoError(fileMessage(m_path, std::string("cannot open: ") + std::strerror(errno)));
  m_fileSize = std::uint64_t(st.st_size);
  // A small file gets a small buffer (fill() grows it if the file grows while being read).
  const std::uint64_t wanted = std::min<std::uint64_t>(std::max<std::size_t>(bufferSize, 4096), m_fileSize + 1);
  m_buffer.resize(std::max<std::size_t>(std::size_t(wanted), 4096));
}

StreamReader::~StreamReader() {
  if (m_file) std::fclose(m_file);
}

bool StreamReader::fill() {
  if (m_eof) return false;
  if (m_pos > 0) {
    std::memmove(m_buffer.data(), m_buffer.data() + m_pos, m_end - m_pos);
    m_consumedBefore += m_pos;
    m_end -= m_pos;
    m_pos = 0;
  }
  if (m_end == m_buffer.size()) {
    if (m_buffer.size() >= maxLineLength()) return false;
    m_buffer.resize(std::min(m_buffer.size() * 2, maxLineLength()));
  }
  const std::size_t got = std::fread(m_buffer.data() + m_end, 1, m_buffer.size() - m_end, m_file);
  if (got == 0) {
    if (std::ferror(m_file)) throw IoError(fileMessage(m_path, std::string("read failed: ") + std::strerror(errno)));
    m_eof = true;
    return false;
  }
  m_end += got;
  return true;
}

bool StreamReader::nextHeaderLine(std::string_view& line) {
  if (!nextLine(line)) return false;
  if (line.find('\0') != std::string_view::npos) failAtLine("a NUL byte in a header line (a header is text)");
  return true;
}

bool StreamReader::nextLine(std::string_view& line) {
  std::size_t scanFrom = m_pos;
  for (;;) {
    const char* begin = m_buffer.data() + m_pos;
    const void* nl = std::memchr(m_buffer.data() + scanFrom, '\n', m_end - scanFrom);
    if (nl) {
      const char* e = static_cast<const char*>(nl);
      std::size_t len = std::size_t(e - begin);
      m_pos += len + 1;
      if (len > 0 && begin[len - 1] == '\r') --len;
      line = std::string_view(begin, len);
      ++m_line;
      return true;
    }
    const std::size_t consumed = m_end - m_pos;
    if (!fill()) {
      if (m_end - m_pos >= maxLineLength()) {
        ++m_line;
        failAtLine("line longer than " + std::to_string(maxLineLength() >> 20) + " MiB (binary data?)");
      }
      if (m_pos == m_end) return false;  // end of file
      const char* b = m_buffer.data() + m_pos;
      std::size_t len = m_end - m_pos;
      m_pos = m_end;
      if (len > 0 && b[len - 1] == '\r') --len;
      line = std::string_view(b, len);
      ++m_line;
      return true;
    }
    scanFrom = m_pos + consumed;  // fill() moved the unread bytes to the front (m_pos == 0)
  }
}

std::size_t StreamReader::readSome(void* destination, std::size_t size) {
  auto* out = static_cast<char*>(destination);
  std::size_t done = 0;
  while (done < size) {
    if (m_pos == m_end && !fill()) break;
    const std::size_t n = std::min(size - done, m_end - m_pos);
    std::memcpy(out + done, m_buffer.data() + m_pos, n);
    m_pos += n;
    done += n;
  }
  return done;
}

void StreamReader::read(void* destination, std::size_t size, std::string_view what) {
  const std::uint64_t start = offset();
  if (readSome(destination, size) != size) {
    failAtByte("file is truncated: expected " + std::to_string(size) + " bytes of " + std::string(what) + ", found " +
                   std::to_string(m_fileSize - std::min(start, m_fileSize)),
               start);
  }
}

bool StreamReader::atEnd() { return m_pos == m_end && !fill(); }

void StreamReader::failAtLine(std::string_view what) const {
  throw InvalidInputError(lineMessage(m_path, m_line, what));
}

void StreamReader::failAtByte(std::string_view what, std::uint64_t offset) const {
  throw InvalidInputError(byteMessage(m_path, offset, what));
}

// --- tokens ---------------------------------------------------------------------------------------

std::string_view nextToken(std::string_view& text) noexcept {
  std::size_t i = 0;
  while (i < text.size() &&
         (text[i] == ' ' || text[i] == '\t' || text[i] == '\r' || text[i] == '\f' || text[i] == '\v'))
    ++i;
  std::size_t j = i;
  while (j < text.size() &&
         !(text[j] == ' ' || text[j] == '\t' || text[j] == '\r' || text[j] == '\f' || text[j] == '\v'))
    ++j;
  std::string_view token = text.substr(i, j - i);
  text.remove_prefix(j);
  return token;
}

namespace {
template <typename T>
bool parseWhole(std::string_view token, T& value) noexcept {
  if (!token.empty() && token.front() == '+') token.remove_prefix(1);
  if (token.empty()) return false;
  const char* end = token.data() + token.size();
  auto [ptr, ec] = std::from_chars(token.data(), end, value);
  return ec == std::errc() && ptr == end;
}
}  // namespace

bool parseNumber(std::string_view token, double& value) noexcept { return parseWhole(token, value); }
bool parseNumber(std::string_view token, float& value) noexcept { return parseWhole(token, value); }
bool parseNumber(std::string_view token, std::int64_t& value) noexcept { return parseWhole(token, value); }
bool parseNumber(std::string_view token, std::uint64_t& value) noexcept { return parseWhole(token, value); }

std::string quoteToken(std::string_view token) {
  std::string out = "'";
  const std::size_t n = std::min<std::size_t>(token.size(), 40);
  for (std::size_t i = 0; i < n; ++i) {
    const auto c = static_cast<unsigned char>(token[i]);
    if (c < 0x20 || c >= 0x7f) {
      static const char* hex = "0123456789abcdef";
      out += "\\x";
      out += hex[c >> 4];
      out += hex[c & 15];
    } else {
      out += char(c);
    }
  }
  if (token.size() > n) out += "...";
  out += "'";
  return out;
}

}  // namespace unfurl
