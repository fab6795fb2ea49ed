#pragma once
// Typed errors with status codes. Every failure the library reports is an unfurl::Error (or a
// subclass) whose status() says what kind of failure it was; the C API and the CLI map the status
// to codes. Non-convergence of an iterative method is a result field, never an exception.

#include <filesystem>
#include <stdexcept>
#include <string>
#include <string_view>

namespace unfurl {

/// What kind of failure an Error is. Values are stable (append only): the C API and the CLI's
/// exit codes are derived from them.
enum class Status : int {
  Ok = 0,
  InvalidInput = 1,  ///< bad file contents, bad arguments, out-of-range values
  Topology = 2,      ///< the mesh's topology does not allow the operation (closed, non-manifold...)
  Solver = 3,        ///< a numerical solver failed (factorization, NaN), not mere non-convergence
  Io = 4,            ///< missing file, unreadable or unwritable path, disk full
  OutOfMemory = 5,   ///< an allocation failed or a declared size exceeds sensible limits
  Cancelled = 6,     ///< a Progress callback asked to stop
  Internal = 7,      ///< a bug: an invariant of the library did not hold
};

/// Short lower-case name of a status ("invalid_input", ...); "unknown" for values out of range.
std::string_view statusName(Status status) noexcept;

/// Base of every exception the library throws. what() is one line, starting with the file (when
/// there is one): "<file>: line 12: face 3 references vertex 10, but the file has 8 vertices".
class Error : public std::runtime_error {
public:
  Error(Status status, const std::string& message);
  Status status() const noexcept { return m_status; }

private:
  Status m_status;
};

class InvalidInputError : public Error {
public:
  explicit InvalidInputError(const std::string& message) : Error(Status::InvalidInput, message) {}
};
class TopologyError : public Error {
public:
  explicit TopologyError(const std::string& message) : Error(Status::Topology, message) {}
};
class SolverError : public Error {
public:
  explicit SolverError(const std::string& message) : Error(Status::Solver, message) {}
};
class IoError : public Error {
public:
  explicit IoError(const std::string& message) : Error(Status::Io, message) {}
};
class OutOfMemoryError : public Error {
public:
  explicit OutOfMemoryError(const std::string& message) : Error(Status::OutOfMemory, message) {}
};
class CancelledError : public Error {
public:
  explicit CancelledError(const std::string& message) : Error(Status::Cancelled, message) {}
};
class InternalError : public Error {
public:
  explicit InternalError(const std::string& message) : Error(Status::Internal, message) {}
};

/// "<path>: <what>" (path as given, UTF-8).
std::string fileMessage(const std::filesystem::path& path, std::string_view what);
/// "<path>: line <line>: <what>".
std::string lineMessage(const std::filesystem::path& path, std::size_t line, std::string_view what);
/// "<path>: byte <offset>: <what>".
std::string byteMessage(const std::filesystem::path& path, std::uint64_t offset, std::string_view what);

/// The status an arbitrary exception corresponds to: Error → its status, std::bad_alloc →
/// OutOfMemory, std::filesystem::filesystem_error → Io, anything else → Internal.
Status statusOf(const std::exception& error) noexcept;

}  // namespace unfurl
