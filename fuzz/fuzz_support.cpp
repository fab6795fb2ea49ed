#include "fuzz_support.hpp"

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <system_error>

#include "unfurl/segment/mesh.hpp"

namespace unfurl::fuzz {
namespace {

namespace fs = std::filesystem;

fs::path makeScratch() {
  std::error_code ec;
  fs::path base = "/dev/shm";
  if (!fs::is_directory(base, ec) || ::access(base.c_str(), W_OK) != 0) base = fs::temp_directory_path();
  const fs::path dir = base / ("unfurl-fuzz-" + std::to_string(::getpid()));
  fs::remove_all(dir, ec);
  fs::create_directories(dir, ec);
  if (ec) fail("cannot create the scratch folder");
  return dir;
}

void removeScratch() {
  std::error_code ec;
  fs::remove_all(scratchDir(), ec);
}

}  // namespace

const fs::path& scratchDir() {
  static const fs::path dir = [] {
    fs::path d = makeScratch();
    std::atexit(removeScratch);
    return d;
  }();
  return dir;
}

void clearScratch() {
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(scratchDir(), ec)) fs::remove_all(entry.path(), ec);
}

void writeFile(const fs::path& path, std::string_view bytes) {
  std::FILE* file = std::fopen(path.c_str(), "wb");
  if (!file) fail("cannot create a scratch file");
  const bool ok = std::fwrite(bytes.data(), 1, bytes.size(), file) == bytes.size();
  if (std::fclose(file) != 0 || !ok) fail("cannot write a scratch file");
}

std::vector<std::string_view> splitParts(std::string_view input, std::size_t maxParts) {
  std::vector<std::string_view> parts;
  while (parts.size() + 1 < maxParts) {
    const std::size_t at = input.find(kSeparator);
    if (at == std::string_view::npos) break;
    parts.push_back(input.substr(0, at));
    input.remove_prefix(at + kSeparator.size());
  }
  parts.push_back(input);
  return parts;
}

fs::path writeTifxyzInput(std::string_view input) {
  static const char* const kNames[] = {"meta.json", "x.tif", "y.tif", "z.tif", "mask.tif"};
  clearScratch();
  const fs::path folder = scratchDir() / "surface";
  std::error_code ec;
  fs::create_directories(folder, ec);
  const auto parts = splitParts(input, 5);
  for (std::size_t i = 0; i < parts.size(); ++i) writeFile(folder / kNames[i], parts[i]);
  return folder;
}

fs::path writeVolumeInput(std::string_view input, VolumeFormat format) {
  const fs::path dir = scratchDir();
  clearScratch();
  if (format == VolumeFormat::Nrrd || format == VolumeFormat::MetaImage) {
    const auto parts = splitParts(input, 2);
    const bool nrrd = format == VolumeFormat::Nrrd;
    if (parts.size() == 1) {
      const fs::path path = dir / (nrrd ? "volume.nrrd" : "volume.mha");
      writeFile(path, parts[0]);
      return path;
    }
    const fs::path path = dir / (nrrd ? "volume.nhdr" : "volume.mhd");
    writeFile(path, parts[0]);
    writeFile(dir / "data.raw", parts[1]);
    writeFile(dir / (nrrd ? "data.raw.gz" : "data.zraw"), parts[1]);
    return path;
  }
  const auto parts = splitParts(input, 8);
  if (parts.size() == 1) {
    const fs::path path = dir / "volume.tif";
    writeFile(path, parts[0]);
    return path;
  }
  const fs::path folder = dir / "slices";
  fs::create_directories(folder);
  std::size_t first = 0;
  if (!parts[0].empty() && parts[0][0] == '{') {
    writeFile(folder / "meta.json", parts[0]);
    first = 1;
  }
  for (std::size_t i = first; i < parts.size(); ++i) {
    char name[32];
    std::snprintf(name, sizeof(name), "slice_%04zu.tif", i - first);
    writeFile(folder / name, parts[i]);
  }
  return folder;
}

void checkMesh(const segment::Mesh& mesh) {
  if (mesh.faces.empty()) fail("a reader accepted a mesh without faces");
  if (!mesh.normals.empty() && mesh.normals.size() != mesh.positions.size()) fail("normals of the wrong count");
  if (!mesh.uvs.empty() && mesh.uvs.size() != mesh.positions.size()) fail("uvs of the wrong count");
  for (const auto& face : mesh.faces)
    for (const std::uint32_t v : face)
      if (v >= mesh.positions.size()) fail("a face index is out of range");
  for (const auto& p : mesh.positions)
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) fail("a non-finite position");
  for (const auto& n : mesh.normals)
    if (!std::isfinite(n.x) || !std::isfinite(n.y) || !std::isfinite(n.z)) fail("a non-finite normal");
  for (const auto& t : mesh.uvs)
    if (!std::isfinite(t.x) || !std::isfinite(t.y)) fail("a non-finite uv");
}

void fail(const char* what) {
  std::fprintf(stderr, "unfurl fuzz: invariant violated: %s\n", what);
  std::abort();
}

}  // namespace unfurl::fuzz
