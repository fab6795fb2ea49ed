#include "test_support.hpp"

#include <unistd.h>

#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "unfurl/core/math.hpp"

namespace unfurl::test {

std::optional<std::filesystem::path> sharedDataDir() {
  std::filesystem::path dir = UNFURL_SHARED_DATA_DIR;
  if (const char* env = std::getenv("UNFURL_SHARED_DATA")) dir = env;
  std::error_code ec;
  if (std::filesystem::is_directory(dir / "meshes", ec)) return dir;
  return std::nullopt;
}

TempDir::TempDir() {
  static std::atomic<int> counter{0};
  m_path = std::filesystem::temp_directory_path() /
           ("unfurl-test-" + std::to_string(::getpid()) + "-" + std::to_string(counter++));
  std::filesystem::remove_all(m_path);
  std::filesystem::create_directories(m_path);
}

TempDir::~TempDir() {
  std::error_code ec;
  std::filesystem::remove_all(m_path, ec);
}

void writeFile(const std::filesystem::path& path, std::string_view bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), std::streamsize(bytes.size()));
  if (!out) throw std::runtime_error("cannot write " + path.string());
}

std::string vmFlagsAt(const void* p) {
  std::ifstream smaps("/proc/self/smaps");
  const auto address = reinterpret_cast<std::uintptr_t>(p);
  bool inside = false;
  std::string line;
  while (std::getline(smaps, line)) {
    unsigned long long begin = 0, end = 0;
    if (std::sscanf(line.c_str(), "%llx-%llx ", &begin, &end) == 2 && line.find(' ') > line.find('-')) {
      inside = address >= begin && address < end;
    } else if (inside && line.rfind("VmFlags:", 0) == 0) {
      return line.substr(8);
    }
  }
  return "";
}

bool advisedForHugePages(const void* p) { return (vmFlagsAt(p) + " ").find(" hg ") != std::string::npos; }

std::map<std::string, std::string> storeFiles(const std::filesystem::path& root) {
  std::map<std::string, std::string> files;
  for (const auto& e : std::filesystem::recursive_directory_iterator(root)) {
    if (e.is_regular_file()) files[std::filesystem::relative(e.path(), root).string()] = readFile(e.path());
  }
  return files;
}

std::string readFile(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read " + path.string());
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

segment::Mesh makeGrid(int nx, int ny, double h) {
  segment::Mesh mesh;
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= nx; ++i) mesh.positions.push_back({i * h, j * h, 0.0});
  const auto id = [nx](int i, int j) { return std::uint32_t(j * (nx + 1) + i); };
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      mesh.faces.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      mesh.faces.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  }
  return mesh;
}

segment::Mesh makeCylinderPatch(int nu, int nv, double radius, double angle, double height) {
  segment::Mesh mesh = makeGrid(nu, nv, 1.0);
  for (auto& p : mesh.positions) {
    const double theta = angle * p.x / nu, y = height * p.y / nv;
    p = {radius * std::sin(theta), y, radius * (1.0 - std::cos(theta))};
  }
  return mesh;
}

segment::Mesh makeSphericalCap(int n, double radius, double extent) {
  segment::Mesh mesh = makeGrid(n, n, 1.0);
  for (auto& p : mesh.positions) {
    const double x = -extent + 2.0 * extent * p.x / n, y = -extent + 2.0 * extent * p.y / n;
    p = {x, y, std::sqrt(radius * radius - x * x - y * y)};
  }
  return mesh;
}

segment::Mesh submesh(const segment::Mesh& mesh, const std::function<bool(const Vec3d&)>& keep) {
  segment::Mesh out;
  std::map<std::uint32_t, std::uint32_t> index;
  for (const segment::Face& f : mesh.faces) {
    const Vec3d c = (mesh.positions[f[0]] + mesh.positions[f[1]] + mesh.positions[f[2]]) / 3.0;
    if (!keep(c)) continue;
    segment::Face g{};
    for (std::size_t k = 0; k < 3; ++k) {
      auto [it, inserted] = index.try_emplace(f[k], std::uint32_t(out.positions.size()));
      if (inserted) out.positions.push_back(mesh.positions[f[k]]);
      g[k] = it->second;
    }
    out.faces.push_back(g);
  }
  return out;
}

segment::Mesh makeTetrahedron() {
  segment::Mesh mesh;
  mesh.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  mesh.faces = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
  return mesh;
}

segment::Mesh makeMoebiusStrip(int n) {
  segment::Mesh mesh;
  for (int i = 0; i < n; ++i) {
    const double t = 2 * kPi * i / n;
    for (double s : {0.5, -0.5}) {
      const double r = 2 + s * std::cos(t / 2);
      mesh.positions.push_back({r * std::cos(t), r * std::sin(t), s * std::sin(t / 2)});
    }
  }
  for (int i = 0; i < n; ++i) {
    const std::uint32_t top = 2 * i, bottom = 2 * i + 1;
    std::uint32_t nextTop = 2 * ((i + 1) % n), nextBottom = nextTop + 1;
    if (i == n - 1) std::swap(nextTop, nextBottom);  // the half twist
    mesh.faces.push_back({top, bottom, nextBottom});
    mesh.faces.push_back({top, nextBottom, nextTop});
  }
  return mesh;
}

}  // namespace unfurl::test
