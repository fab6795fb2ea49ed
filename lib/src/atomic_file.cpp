#include "unfurl/core/atomic_file.hpp"

#include <fcntl.h>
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

TemporaryOutput::TemporaryOutput(std::filesystem::path target) : m_target(std::move(target)) {
  namespace fs = std::filesystem;
  if (m_target.empty()) throw IoError("empty output path");
  fs::path dir = m_target.parent_path();
  if (dir.empty()) dir = ".";
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) {
    throw IoError(fileMessage(m_target, "output folder does not exist: '" + dir.string() + "'"));
  }
  if (fs::is_directory(m_target, ec)) throw IoError(fileMessage(m_target, "output path is a folder"));
  // Exclusive creation: a leftover temporary of an earlier process with the same pid is skipped.
  for (int attempt = 0;; ++attempt) {
    std::string name = ".";  // built with += (GCC 12 warns falsely about "." + std::string&&)
    name += m_target.filename().string();
    name += ".tmp-" + std::to_string(::getpid()) + "-" + std::to_string(g_counter++);
    m_temporary = dir / name;
    const int fd = ::open(m_temporary.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
    if (fd >= 0) {
      ::close(fd);
      break;
    }
    if (errno != EEXIST || attempt > 100) {
      throw IoError(fileMessage(m_target, "cannot create output file: " + errnoText()));
    }
  }
  m_pending = true;
}

TemporaryOutput::~TemporaryOutput() { discard(); }

void TemporaryOutput::discard() noexcept {
  if (!m_pending) return;
  m_pending = false;
  std::error_code ec;
  std::filesystem::remove(m_temporary, ec);
}

void TemporaryOutput::commit() {
  if (!m_pending) throw InternalError(fileMessage(m_target, "commit of a discarded or committed output"));
  std::error_code ec;
  std::filesystem::rename(m_temporary, m_target, ec);
  if (ec) {
    discard();
    throw IoError(fileMessage(m_target, "cannot rename the finished output into place: " + ec.message()));
  }
  m_pending = false;
}

AtomicFile::AtomicFile(std::filesystem::path target) : m_output(std::move(target)) {
  m_file = std::fopen(m_output.path().c_str(), "wb");
  if (!m_file) throw IoError(fileMessage(m_output.target(), "cannot create output file: " + errnoText()));
}

AtomicFile::~AtomicFile() {
  if (m_file) std::fclose(m_file);  // the temporary is removed by m_output
}

void AtomicFile::write(const void* data, std::size_t size) {
  if (!m_file) throw InternalError(fileMessage(target(), "write after commit"));
  if (size && std::fwrite(data, 1, size, m_file) != size) {
    throw IoError(fileMessage(target(), "write failed: " + errnoText()));
  }
}

void AtomicFile::commit() {
  if (!m_file) throw InternalError(fileMessage(target(), "commit called twice"));
  const bool flushed = std::fflush(m_file) == 0 && !std::ferror(m_file);
  const int flushErrno = errno;
  const bool closed = std::fclose(m_file) == 0;
  m_file = nullptr;
  if (!flushed || !closed) {
    m_output.discard();
    throw IoError(fileMessage(target(), std::string("write failed: ") + std::strerror(flushed ? errno : flushErrno)));
  }
  m_output.commit();
}

void writeTextFile(const std::filesystem::path& path, std::string_view text) {
  AtomicFile file(path);
  file.write(text);
  file.commit();
}

}  // namespace unfurl
