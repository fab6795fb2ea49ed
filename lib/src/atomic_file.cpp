#include "unfurl/core/atomic_file.hpp"

#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <string>
#include <system_error>

#include "unfurl/core/error.hpp"

namespace unfurl {
namespace {
std::atomic<unsigned> g_counter{0};

std::string errnoText() { return std::strerror(errno); }
}  // namespace

AtomicFile::AtomicFile(std::filesystem::path target) : m_target(std::move(target)) {
  namespace fs = std::filesystem;
  if (m_target.empty()) throw IoError("empty output path");
  fs::path dir = m_target.parent_path();
  if (dir.empty()) dir = ".";
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) {
    throw IoError(fileMessage(m_target, "output folder '" + dir.string() + "' does not exist"));
  }
  if (fs::is_directory(m_target, ec)) {
    throw IoError(fileMessage(m_target, "output path is a folder"));
  }
  std::string name = ".";
  name += m_target.filename().string();
  name += ".tmp-";
  name += std::to_string(::getpid());
  name += '-';
  name += std::to_string(g_counter++);
  m_temporary = dir / name;
  m_file = std::fopen(m_temporary.c_str(), "wb");
  if (!m_file) throw IoError(fileMessage(m_target, "cannot create output file: " + errnoText()));
  std::setvbuf(m_file, nullptr, _IOFBF, std::size_t(1) << 20);
}

AtomicFile::~AtomicFile() {
  if (m_file) {
    std::fclose(m_file);
    std::error_code ec;
    std::filesystem::remove(m_temporary, ec);
  }
}

void AtomicFile::write(const void* data, std::size_t size) {
  if (!m_file) throw InternalError(fileMessage(m_target, "write after commit"));
  if (size && std::fwrite(data, 1, size, m_file) != size) {
    throw IoError(fileMessage(m_target, "write failed: " + errnoText()));
  }
}

void AtomicFile::commit() {
  if (!m_file) throw InternalError(fileMessage(m_target, "commit called twice"));
  const bool flushed = std::fflush(m_file) == 0 && !std::ferror(m_file);
  const int flushErrno = errno;
  const bool closed = std::fclose(m_file) == 0;
  m_file = nullptr;
  std::error_code ec;
  if (!flushed || !closed) {
    std::filesystem::remove(m_temporary, ec);
    throw IoError(fileMessage(m_target, std::string("write failed: ") + std::strerror(flushed ? errno : flushErrno)));
  }
  std::filesystem::rename(m_temporary, m_target, ec);
  if (ec) {
    std::filesystem::remove(m_temporary, ec);
    throw IoError(fileMessage(m_target, "cannot rename the finished output into place: " + ec.message()));
  }
}

void writeTextFile(const std::filesystem::path& path, std::string_view text) {
  AtomicFile file(path);
  file.write(text);
  file.commit();
}

}  // namespace unfurl
