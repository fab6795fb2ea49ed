#include "unfurl/core/error.hpp"

#include <filesystem>
#include <new>
#include <string>

namespace unfurl {

std::string_view statusName(Status status) noexcept {
  switch (status) {
    case Status::Ok: return "ok";
    case Status::InvalidInput: return "invalid_input";
    case Status::Topology: return "topology";
    case Status::Solver: return "solver";
    case Status::Io: return "io";
    case Status::OutOfMemory: return "out_of_memory";
    case Status::Cancelled: return "cancelled";
    case Status::Internal: return "internal";
  }
  return "unknown";
}

Error::Error(Status status, const std::string& message) : std::runtime_error(message), m_status(status) {}

std::string fileMessage(const std::filesystem::path& path, std::string_view what) {
  std::string message = path.string();
  message += ": ";
  message += what;
  return message;
}

std::string lineMessage(const std::filesystem::path& path, std::size_t line, std::string_view what) {
  return fileMessage(path, "line " + std::to_string(line) + ": " + std::string(what));
}

std::string byteMessage(const std::filesystem::path& path, std::uint64_t offset, std::string_view what) {
  return fileMessage(path, "byte " + std::to_string(offset) + ": " + std::string(what));
}

Status statusOf(const std::exception& error) noexcept {
  if (const auto* e = dynamic_cast<const Error*>(&error)) return e->status();
  if (dynamic_cast<const std::bad_alloc*>(&error)) return Status::OutOfMemory;
  if (dynamic_cast<const std::filesystem::filesystem_error*>(&error)) return Status::Io;
  return Status::Internal;
}

}  // namespace unfurl
