// Mesh I/O and diagnostics timings on a phantom-like sheet (~1 M faces by default), printed beside
// a baseline: a straightforward std::ifstream >> OBJ reader, the way many tools read OBJ.
//
//   build/bench/bench_mesh_io [faces] [folder]

#include <sys/resource.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "unfurl/phantom/sheet.hpp"
#include "unfurl/segment/cleanup.hpp"
#include "unfurl/segment/diagnostics.hpp"
#include "unfurl/segment/io.hpp"
#include "unfurl/segment/normals.hpp"

using namespace unfurl;
using namespace unfurl::segment;
using namespace unfurl::phantom;

namespace {

double seconds() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

template <typename F>
double timeBest(F&& f, int repeats = 3) {
  double best = 1e30;
  for (int i = 0; i < repeats; ++i) {
    const double t0 = seconds();
    f();
    best = std::min(best, seconds() - t0);
  }
  return best;
}

// Baseline: iostream tokenizing, the common hand-written OBJ reader (v and f a b c only).
std::size_t baselineIostreamObj(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::string line, tag;
  std::vector<Vec3d> v;
  std::vector<Face> f;
  while (std::getline(in, line)) {
    std::istringstream s(line);
    s >> tag;
    if (tag == "v") {
      Vec3d p;
      s >> p.x >> p.y >> p.z;
      v.push_back(p);
    } else if (tag == "f") {
      Face t;
      s >> t[0] >> t[1] >> t[2];
      f.push_back({t[0] - 1, t[1] - 1, t[2] - 1});
    }
  }
  return f.size();
}

}  // namespace

int main(int argc, char** argv) {
  const double targetFaces = argc > 1 ? std::atof(argv[1]) : 1.0e6;
  const std::filesystem::path dir = argc > 2 ? argv[2] : std::filesystem::temp_directory_path() / "unfurl-bench-io";
  std::filesystem::create_directories(dir);

  // The flattening benchmark's sheet: 1.5 turns of the phantom spiral, gentle waviness.
  SpiralSheetParams params;
  params.turns = 1.5;
  const SpiralSheet sheet(params);
  const double aspect = sheet.length() / params.height;
  const int rows = std::max(2, int(std::sqrt(targetFaces / (2.0 * aspect))) + 1);
  const int columns = std::max(2, int(targetFaces / (2.0 * (rows - 1))) + 1);
  const Mesh mesh = makeSheetMesh(sheet, 0.0, sheet.length(), 0.0, params.height, columns, rows);
  std::printf("sheet: %zu vertices, %zu faces\n\n", mesh.vertexCount(), mesh.faceCount());

  std::printf("%-34s %10s %12s\n", "operation", "seconds", "MB on disk");
  const auto row = [](const char* what, double s, double mb) {
    if (mb > 0) {
      std::printf("%-34s %10.3f %12.1f\n", what, s, mb);
    } else {
      std::printf("%-34s %10.3f %12s\n", what, s, "");
    }
  };
  const auto mbOf = [](const std::filesystem::path& p) { return double(std::filesystem::file_size(p)) / 1e6; };

  for (const char* name : {"sheet.obj", "sheet.ply", "sheet.off", "sheet.stl"}) {
    const auto path = dir / name;
    const double w = timeBest([&] { writeMesh(path, mesh); }, 1);
    std::string label = std::string("write ") + name;
    row(label.c_str(), w, mbOf(path));
    std::size_t faces = 0;
    const double r = timeBest([&] { faces = readMesh(path).mesh.faceCount(); });
    label = std::string("read  ") + name + " (unfurl, best of 3)";
    row(label.c_str(), r, 0);
    if (faces != mesh.faceCount()) std::printf("  !! read %zu faces\n", faces);
    if (std::string(name) == "sheet.obj") {
      // The same repeats as unfurl's read (best of 3): the baseline gets the same warm cache.
      const double b = timeBest([&] { faces = baselineIostreamObj(path); });
      row("read  sheet.obj (iostream baseline, best of 3)", b, 0);
    }
  }
  std::printf("\n");
  MeshDiagnostics d;
  row("diagnose", timeBest([&] { d = diagnose(mesh); }), 0);
  std::printf("  -> %s, %zu boundary loop(s)\n", verdictName(d.verdict), d.boundaryLoops);
  row("cleanup (weld, degenerate, orient)", timeBest([&] {
        Mesh m = mesh;
        cleanup(m);
      }),
      0);
  row("vertex normals (angle weighted)", timeBest([&] {
        Mesh m = mesh;
        computeVertexNormals(m);
      }),
      0);
  row("vertex normals (smoothed, r = 4)",
      timeBest(
          [&] {
            Mesh m = mesh;
            NormalOptions o;
            o.smoothingRadius = 4.0;
            computeVertexNormals(m, o);
          },
          1),
      0);
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  std::printf("\npeak RSS: %.0f MB\n", double(usage.ru_maxrss) / 1024.0);
  std::filesystem::remove_all(dir);
  return 0;
}
