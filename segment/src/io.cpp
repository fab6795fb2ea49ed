#include "unfurl/segment/io.hpp"

#include <algorithm>
#include <cctype>
#include <string>

#include "unfurl/core/error.hpp"

namespace unfurl::segment {

const char* formatName(MeshFormat format) noexcept {
  switch (format) {
    case MeshFormat::Auto: return "auto";
    case MeshFormat::Obj: return "obj";
    case MeshFormat::Ply: return "ply";
    case MeshFormat::Off: return "off";
    case MeshFormat::Stl: return "stl";
    case MeshFormat::Tifxyz: return "tifxyz";
  }
  return "unknown";
}

MeshFormat formatFromPath(const std::filesystem::path& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) return MeshFormat::Tifxyz;
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  if (ext == ".obj") return MeshFormat::Obj;
  if (ext == ".ply") return MeshFormat::Ply;
  if (ext == ".off") return MeshFormat::Off;
  if (ext == ".stl") return MeshFormat::Stl;
  if (!std::filesystem::exists(path, ec)) throw IoError(fileMessage(path, "no such file or folder"));
  throw InvalidInputError(
      fileMessage(path, "unknown mesh format '" + ext + "' (expected .obj, .ply, .off, .stl or a tifxyz folder)"));
}

ReadResult readMesh(const std::filesystem::path& path, const ReadOptions& options) {
  const MeshFormat format = options.format == MeshFormat::Auto ? formatFromPath(path) : options.format;
  switch (format) {
    case MeshFormat::Obj: return readObj(path, options);
    case MeshFormat::Ply: return readPly(path, options);
    case MeshFormat::Off: return readOff(path, options);
    case MeshFormat::Stl: return readStl(path, options);
    case MeshFormat::Tifxyz: return readTifxyz(path, options);
    case MeshFormat::Auto: break;
  }
  throw InternalError(fileMessage(path, "no reader for the format"));
}

void writeMesh(const std::filesystem::path& path, const Mesh& mesh) {
  switch (formatFromPath(path)) {
    case MeshFormat::Obj: return writeObj(path, mesh);
    case MeshFormat::Ply: return writePly(path, mesh);
    case MeshFormat::Off: return writeOff(path, mesh);
    case MeshFormat::Stl: return writeStl(path, mesh);
    default: break;
  }
  throw InvalidInputError(fileMessage(path, "cannot write this format by extension (use .obj, .ply, .off or .stl)"));
}

}  // namespace unfurl::segment
