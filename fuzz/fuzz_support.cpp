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
