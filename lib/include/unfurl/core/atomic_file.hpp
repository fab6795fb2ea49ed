#pragma once
// Outputs are written under a temporary name next to the target and renamed when complete, so a
// failed or cancelled run leaves nothing half-written.

#include <cstdio>
#include <filesystem>
#include <string_view>

namespace unfurl {

/// A temporary file "<dir>/.<name>.tmp-<pid>-<n>" created (exclusively, empty) next to the target,
/// for writers that open files by name (libtiff, OpenEXR, OpenVDB) and for AtomicFile. commit()
/// renames it onto the target; destruction without commit() removes it.
/// Not thread-safe: one writer per instance.
class TemporaryOutput {
public:
  /// \throw IoError if the folder does not exist, the target is a folder or the file cannot be created.
  explicit TemporaryOutput(std::filesystem::path target);
  ~TemporaryOutput();
  TemporaryOutput(const TemporaryOutput&) = delete;
  TemporaryOutput& operator=(const TemporaryOutput&) = delete;

  const std::filesystem::path& target() const noexcept { return m_target; }
  const std::filesystem::path& path() const noexcept { return m_temporary; }
  /// Renames onto the target. \throw IoError (the temporary is removed).
  void commit();
  /// Removes the temporary now (after a failure).
  void discard() noexcept;

private:
  std::filesystem::path m_target;
  std::filesystem::path m_temporary;
  bool m_pending = false;
};

/// A file being written: open() creates "<dir>/.<name>.tmp-<pid>-<n>"; commit() flushes, closes
/// and renames it onto the target; destruction without commit() removes the temporary.
/// Not thread-safe: one writer per instance.
class AtomicFile {
public:
  /// \throw IoError if the directory does not exist or the temporary cannot be created.
  explicit AtomicFile(std::filesystem::path target);
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  /// The C stream to write to (buffered). Valid until commit().
  std::FILE* stream() const noexcept { return m_file; }
  /// Writes bytes. \throw IoError on a short write (disk full...).
  void write(const void* data, std::size_t size);
  void write(std::string_view text) { write(text.data(), text.size()); }
  /// Flushes, closes and renames onto the target. \throw IoError if any step fails.
  void commit();

  const std::filesystem::path& target() const noexcept { return m_output.target(); }
  const std::filesystem::path& temporaryPath() const noexcept { return m_output.path(); }

private:
  TemporaryOutput m_output;
  std::FILE* m_file = nullptr;
};

/// Writes a whole text file atomically.
void writeTextFile(const std::filesystem::path& path, std::string_view text);

}  // namespace unfurl
