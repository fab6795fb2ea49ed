// Flattening benchmark: a scroll-like sheet (1.5 turns of the phantom spiral, gentle waviness and
// 1.5-voxel bumps along the normal, so it is not developable) at
// ~10 k, 100 k and 1 M faces, each method in its own child process (so peak RSS is the method's
// own), plus the 16.7 k-face lion head from ../shared/data when present. Prints time, peak RSS
// and the paper's metrics beside the baselines measured on this machine kind (quoted from the
// flattening issue: those tools are not installed here).
//
//   build/bench/bench_flatten [--max-faces N] [--min-faces N] [--methods abf,abfpp,lscm,isometric,mm]
//                             [--shared DIR] [--developable 1] [--turns T] [--phantom 1]
//                             [--blas-threads LIST]
// --phantom 1 adds the phantom scroll's segments (phantom::makePhantomSegments) first.
// --blas-threads -1,0,1,2 runs every method once per FlattenOptions::blasThreads value (−1: the
// BLAS left alone, the behaviour before that option; 0: automatic, the default); the method column
// then reads e.g. abfpp/b1. User and system seconds are the child's (wait4). ABF/ABF++ rows add a
// line with the time per phase (AbfPhaseSeconds, the reconstruction's) and the BLAS threads used.

#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "flatten_bench_support.hpp"
#include "unfurl/flatten/flatten.hpp"
#include "unfurl/flatten/metrics.hpp"
#include "unfurl/phantom/sheet.hpp"
#include "unfurl/segment/io.hpp"

using namespace unfurl;

namespace {

struct Row {
  double seconds = 0, angleSeconds = 0, reconstructionSeconds = 0, rssMb = 0, userSeconds = 0, systemSeconds = 0;
  flatten::AbfPhaseSeconds phases;
  double reconstructionPhases[3] = {0, 0, 0};  // assembly, factorization, solve
  int blasThreads = 0;
  char blas[32] = {0};
  double l2 = 0, linf = 0, fDeg = 0, e = 0;
  long flips = 0;
  int iterations = 0, converged = 0, fellBack = 0;
  char error[160] = {0};
  char note[400] = {0};  // mm: how each stage ended
};

// Runs one flattening in a child process (bench::runInChild: peak RSS, user and system seconds).
Row runIsolated(const segment::Mesh& mesh, flatten::Method method, int blasThreads) {
  return bench::runInChild<Row>([&](Row& row) {
    flatten::FlattenOptions options;
    options.method = method;
    options.blasThreads = blasThreads;
    const auto t0 = std::chrono::steady_clock::now();
    const flatten::FlattenResult r = flatten::flatten(mesh, options);
    row.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    row.angleSeconds = r.angleSeconds;
    row.reconstructionSeconds = r.reconstructionSeconds;
    row.phases = r.abfPhases;
    row.reconstructionPhases[0] = r.reconstructionAssemblySeconds;
    row.reconstructionPhases[1] = r.reconstructionFactorSeconds;
    row.reconstructionPhases[2] = r.reconstructionSolveSeconds;
    row.blasThreads = r.blasThreads;
    std::snprintf(row.blas, sizeof row.blas, "%s", r.blasLibrary.c_str());
    row.iterations = r.iterations;
    row.converged = r.converged;
    row.fellBack = r.fellBack;
    const flatten::DistortionMetrics m = flatten::computeMetrics(mesh, r.map.uv, {false});
    row.l2 = m.l2;
    row.linf = m.linf;
    row.fDeg = m.fDeg;
    row.e = m.e;
    row.flips = long(m.flips);
    for (const std::string& note : r.notes) {
      if (note.rfind("mm:", 0) == 0) std::snprintf(row.note, sizeof row.note, "%s", note.c_str());
    }
  });
}

void printHeader() {
  std::printf("%-30s %-9s %9s %8s %7s %6s %8s %9s %5s %10s %10s %11s %10s %5s\n", "mesh", "method", "faces", "seconds",
              "user s", "sys s", "RSS MB", "angles s", "iter", "L2", "Linf", "F(M) deg²", "E(M)", "flips");
}

void printRow(const char* name, const char* method, std::size_t faces, const Row& r) {
  if (r.error[0]) {
    std::printf("%-30s %-9s %9zu   failed: %s\n", name, method, faces, r.error);
    return;
  }
  std::printf("%-30s %-9s %9zu %8.2f %7.2f %6.2f %8.0f %9.2f %5d %10.6f %10.5f %11.5g %10.3g %5ld%s\n", name, method,
              faces, r.seconds, r.userSeconds, r.systemSeconds, r.rssMb, r.angleSeconds, r.iterations, r.l2, r.linf,
              r.fDeg, r.e, r.flips, r.fellBack ? "  (fell back to LSCM)" : (r.converged ? "" : "  (not converged)"));
  if (r.note[0]) std::printf("%30s %s\n", "", r.note);
  const flatten::AbfPhaseSeconds& p = r.phases;
  const double newton =
      p.setup + p.assembly + p.analysis + p.factorization + p.solve + p.backSubstitution + p.evaluation;
  if (newton > 0) {
    const double* q = r.reconstructionPhases;
    std::printf(
        "%30s angles (%d Newton systems, %d of them chord steps on an earlier factorization): setup %.2f, assembly "
        "%.2f, analysis %.2f, factorization %.2f, solve %.2f, "
        "back-subst %.2f, "
        "evaluation %.2f, rest %.2f s; reconstruction: assembly %.2f, factorization %.2f, solve %.2f, rest %.2f s; "
        "rest %.2f s; %s, %d BLAS threads\n",
        "", p.systems, p.chordSystems, p.setup, p.assembly, p.analysis, p.factorization, p.solve, p.backSubstitution,
        p.evaluation, r.angleSeconds - newton, q[0], q[1], q[2], r.reconstructionSeconds - q[0] - q[1] - q[2],
        r.seconds - r.angleSeconds - r.reconstructionSeconds, r.blas, r.blasThreads);
  }
}

}  // namespace

int main(int argc, char** argv) {
  double maxFaces = 1.0e6;
  std::string methods = "abf,abfpp,lscm,isometric,mm";
  double minFaces = 0.0;
  bool developable = false;
  bool phantom = false;
  double turns = 1.5;
  std::filesystem::path shared = "../shared/data";
  std::string blasList = "0";
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "-h") || !std::strcmp(argv[i], "--help")) {
      std::printf(
          "usage: bench_flatten [--max-faces N] [--min-faces N] [--methods abf,abfpp,lscm,isometric,mm]\n"
          "                     [--shared DIR] [--developable 1] [--turns T] [--phantom 1] [--blas-threads LIST]\n");
      return 0;
    }
  }
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--min-faces")) minFaces = std::atof(argv[i + 1]);
    if (!std::strcmp(argv[i], "--developable")) developable = std::atoi(argv[i + 1]) != 0;
    if (!std::strcmp(argv[i], "--phantom")) phantom = std::atoi(argv[i + 1]) != 0;
    if (!std::strcmp(argv[i], "--turns")) turns = std::atof(argv[i + 1]);
    if (!std::strcmp(argv[i], "--max-faces")) maxFaces = std::atof(argv[i + 1]);
    if (!std::strcmp(argv[i], "--methods")) methods = argv[i + 1];
    if (!std::strcmp(argv[i], "--shared")) shared = argv[i + 1];
    if (!std::strcmp(argv[i], "--blas-threads")) blasList = argv[i + 1];
  }
  std::vector<int> blasSettings;
  std::stringstream bs(blasList);
  for (std::string b; std::getline(bs, b, ',');) blasSettings.push_back(std::atoi(b.c_str()));
  // One row per method and BLAS setting; the setting is named only when several are compared.
  const auto runAll = [&](const char* name, const segment::Mesh& mesh, flatten::Method m) {
    for (const int b : blasSettings) {
      const std::string label = blasSettings.size() > 1 ? std::string(flatten::methodName(m)) + "/b" + std::to_string(b)
                                                        : flatten::methodName(m);
      printRow(name, label.c_str(), mesh.faceCount(), runIsolated(mesh, m, b));
    }
  };
  std::vector<flatten::Method> list;
  std::stringstream ss(methods);
  for (std::string m; std::getline(ss, m, ',');) list.push_back(flatten::methodFromName(m));

  printHeader();
  if (phantom) {  // the phantom scroll's segments (developable, 3 turns), as `unfurl phantom` cuts them
    const phantom::SpiralSheet sheet{phantom::SpiralSheetParams{}};
    for (const phantom::PhantomSegment& seg : phantom::makePhantomSegments(sheet)) {
      for (flatten::Method m : list) runAll(("phantom " + seg.name).c_str(), seg.mesh, m);
    }
  }
  for (double faces : {1.0e4, 1.0e5, 1.0e6}) {
    if (faces > maxFaces) break;
    if (faces < minFaces) continue;
    const segment::Mesh mesh = bench::bumpySheet(faces, developable, turns);
    char name[64];
    std::snprintf(name, sizeof name, "sheet %g turns, %s", turns, developable ? "developable" : "bumps");
    for (flatten::Method m : list) {
      if (m == flatten::Method::Abf && faces > 1.5e5) {
        std::printf("%-30s %-9s %9zu   skipped (full-KKT sparse LU: minutes at this size; ABF++ solves the same)\n",
                    name, "abf", mesh.faceCount());
        continue;
      }
      if (m == flatten::Method::Mm && faces > 1.5e5) {
        std::printf("%-30s %-9s %9zu   skipped (mass-spring above 150 k faces: minutes of relaxation)\n", name, "mm",
                    mesh.faceCount());
        continue;
      }
      runAll(name, mesh, m);
    }
  }
  const auto lion = shared / "meshes" / "disk" / "cgal_lion-head.off";
  if (std::filesystem::exists(lion)) {
    const segment::Mesh mesh = segment::readMesh(lion).mesh;
    for (flatten::Method m : list) runAll("cgal_lion-head.off", mesh, m);
  } else {
    std::printf("(%s not found: lion-head row skipped)\n", lion.c_str());
  }
  std::printf(
      "\nBaselines QUOTED, not measured by this benchmark: the numbers reported in the flattening issue, measured "
      "there\n(on a machine of this kind, not this run; OpenABF, libigl, Blender and flatboi are not installed here):\n"
      "  [quoted] 1 M-face sheet, ABF++: OpenABF 461 s / 7.0 GB (default solver), 188 s / 3.3 GB (CHOLMOD)\n"
      "  [quoted] 1 M-face sheet, LSCM:  libigl lscm 37 s / 1.27 GB\n"
      "  [quoted] cgal_lion-head.off, ABF++ unwrap: Blender 3.4 1.9 s\n"
      "  [quoted] isometric: libigl SLIM (via flatboi) gives NaNs above ~500 k vertices; users decimate first\n"
      "  [quoted] mm, 100 k-face sheet: 432 folded faces, Linf 46; this code before the untangle pass (8a54211):\n"
      "    1.5 turns developable 292 s, L2 1.000000, Linf 1.00027, 0 flips, 1815 relax iterations (converged)\n"
      "    1.5 turns bumps        96 s, L2 1.000016, Linf 1.01389, 0 flips,  239 relax iterations (converged)\n"
      "    3 turns developable   267 s, L2 1.000000, Linf 1.00074, 0 flips, 2000 relax iterations (not converged)\n"
      "Targets: ABF++ 1 M faces <= 30 s, <= 1.5 GB, L2 <= 1.0001; LSCM 1 M faces <= 6 s, <= 1 GB; lion-head ABF++ <= "
      "0.3 s;\n  isometric 1 M faces <= 60 s, no flips, lower L2 and Linf than ABF++; mm 100 k faces L2 <= 1.05, no "
      "flips\n");
  return 0;
}
