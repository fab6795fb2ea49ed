// Flattening quality on every shared disk mesh (../shared/data/meshes/disk): the isometric solver
// (SLIM from an automatic flip-free start) beside the earlier one (ABF++ start, constant-proxy
// descent), and free-boundary LSCM per pin strategy, beside libigl's figures quoted from issue 19
// (measured on this machine kind; libigl is not installed here). Metrics: Sander L2 / L∞ stretch,
// area-normalized (flatten/src/metrics.cpp).
//
// With --sheet FACES, the scroll-like sheet of bench_flatten (1.5 turns, 1.5-voxel bumps) of about
// that many faces is measured too (the scroll-sheet figures are at 250 k and 1 M faces).
//
//   build/bench/bench_flatten_quality [--shared DIR] [--only NAME_SUBSTRING] [--sheet FACES]

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "unfurl/flatten/flatten.hpp"
#include "unfurl/flatten/metrics.hpp"
#include "unfurl/phantom/sheet.hpp"
#include "unfurl/segment/io.hpp"

using namespace unfurl;

namespace {

struct Quoted {
  double slimL2, slimLinf, lscmL2;
};
// Issue 19's table: libigl SLIM (20 iterations, harmonic start) and libigl LSCM.
const std::map<std::string, Quoted> kLibigl = {
    {"cgal_three_peaks.off", {1.238, 3.22, 282.7}},
    {"cgal_mushroom.off", {1.186, 1.62, 2.585}},
    {"cgal_lion-head.off", {1.333, 3.82, 5.633}},
    {"cgal_nefertiti.off", {1.0063, 1.44, 1.0283}},
};

struct Run {
  double l2 = 0, linf = 0, seconds = 0;
  std::size_t flips = 0;
  bool converged = false;
  int iterations = 0;
  std::string start, solver, stop, pins, error;
};

Run run(const segment::Mesh& mesh, const flatten::FlattenOptions& options) {
  Run r;
  try {
    const auto t0 = std::chrono::steady_clock::now();
    const flatten::FlattenResult f = flatten::flatten(mesh, options);
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const flatten::DistortionMetrics m = flatten::computeMetrics(mesh, f.map.uv, {false});
    r.l2 = m.l2;
    r.linf = m.linf;
    r.flips = m.flips;
    r.converged = f.converged;
    r.iterations = f.iterations;
    r.start = f.isometricStart;
    r.solver = f.isometricSolver;
    r.stop = f.isometricStop;
    r.pins = f.lscmPins;
  } catch (const std::exception& e) {
    r.error = e.what();
  }
  return r;
}

// bench_flatten's sheet (flatten_bench.cpp makeSheet).
segment::Mesh makeSheet(double targetFaces) {
  phantom::SpiralSheetParams params;
  params.turns = 1.5;
  params.bumpAmplitude = 1.5;
  const phantom::SpiralSheet sheet(params);
  const double aspect = sheet.length() / params.height;
  const int rows = std::max(2, int(std::sqrt(targetFaces / (2.0 * aspect))) + 1);
  const int columns = std::max(2, int(targetFaces / (2.0 * (rows - 1))) + 1);
  return phantom::makeSheetMesh(sheet, 0.0, sheet.length(), 0.0, params.height, columns, rows);
}

}  // namespace

int main(int argc, char** argv) {
  std::filesystem::path shared = "../shared/data";
  std::string only;
  double sheetFaces = 0.0;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--shared")) shared = argv[i + 1];
    if (!std::strcmp(argv[i], "--only")) only = argv[i + 1];
    if (!std::strcmp(argv[i], "--sheet")) sheetFaces = std::atof(argv[i + 1]);
  }
  const auto dir = shared / "meshes" / "disk";
  if (!std::filesystem::is_directory(dir)) {
    std::printf("%s not found: nothing to measure\n", dir.c_str());
    return 0;
  }
  std::vector<std::filesystem::path> files;
  for (const auto& e : std::filesystem::directory_iterator(dir)) files.push_back(e.path());
  std::sort(files.begin(), files.end());
  if (sheetFaces > 0.0) files.push_back("sheet");

  const flatten::LscmPins strategies[] = {flatten::LscmPins::Farthest3d,   flatten::LscmPins::Geodesic,
                                          flatten::LscmPins::ArcHalfway,   flatten::LscmPins::ArcHalfwayOther,
                                          flatten::LscmPins::CountHalfway, flatten::LscmPins::Rotated};
  std::printf(
      "Isometric (symmetric Dirichlet). old = ABF++ start + constant-proxy descent (the earlier default);\n"
      "new = automatic flip-free start + SLIM (the constant proxy above 50 k faces, marked). libigl SLIM: 20 "
      "iterations, harmonic start, quoted from issue 19,\n"
      "measured on this machine kind.\n\n");
  std::printf("%-34s %7s | %-28s | %-44s | %-14s | %s\n", "mesh", "faces", "old L2 / Linf flips s conv",
              "new L2 / Linf flips s conv iters start", "libigl L2/Linf", "new/libigl L2, Linf");
  struct LscmRow {
    std::string name;
    std::vector<Run> runs;
    Run best;
  };
  std::vector<LscmRow> lscmRows;
  for (const auto& path : files) {
    const std::string name = path.filename().string();
    if (!only.empty() && name.find(only) == std::string::npos) continue;
    segment::Mesh mesh;
    try {
      mesh = path == "sheet" ? makeSheet(sheetFaces) : segment::readMesh(path).mesh;
    } catch (const std::exception& e) {
      std::printf("%-34s read failed: %s\n", name.c_str(), e.what());
      continue;
    }
    flatten::FlattenOptions oldOptions;
    oldOptions.method = flatten::Method::Isometric;
    oldOptions.isometricStart = flatten::IsometricStart::AbfPlusPlus;
    oldOptions.isometricSolver = flatten::IsometricSolver::ConstantProxy;
    oldOptions.lscm.pinChoice = flatten::LscmPins::Farthest3d;
    flatten::FlattenOptions newOptions;
    newOptions.method = flatten::Method::Isometric;
    const Run o = run(mesh, oldOptions), n = run(mesh, newOptions);
    char oldText[80], newText[128], quoted[32] = "-", ratio[32] = "-";
    if (o.error.empty()) {
      std::snprintf(oldText, sizeof oldText, "%.6f / %.3f %zu %.2f %s", o.l2, o.linf, o.flips, o.seconds,
                    o.converged ? "y" : "n");
    } else {
      std::snprintf(oldText, sizeof oldText, "error");
    }
    if (n.error.empty()) {
      std::snprintf(newText, sizeof newText, "%.6f / %.3f %zu %.2f %s %d %s%s", n.l2, n.linf, n.flips, n.seconds,
                    n.converged ? "y" : "n", n.iterations, n.start.c_str(),
                    n.solver == "slim" ? "" : " (constant-proxy)");
    } else {
      std::snprintf(newText, sizeof newText, "error: %.80s", n.error.c_str());
    }
    const auto q = kLibigl.find(name);
    if (q != kLibigl.end()) {
      std::snprintf(quoted, sizeof quoted, "%.4f / %.2f", q->second.slimL2, q->second.slimLinf);
      if (n.error.empty())
        std::snprintf(ratio, sizeof ratio, "%.3f, %.3f", n.l2 / q->second.slimL2, n.linf / q->second.slimLinf);
    }
    std::printf("%-34s %7zu | %-28s | %-44s | %-14s | %s\n", name.c_str(), mesh.faceCount(), oldText, newText, quoted,
                ratio);
    std::fflush(stdout);

    LscmRow row;
    row.name = name;
    for (const flatten::LscmPins s : strategies) {
      flatten::FlattenOptions lo;
      lo.method = flatten::Method::Lscm;
      lo.lscm.pinChoice = s;
      row.runs.push_back(run(mesh, lo));
    }
    flatten::FlattenOptions best;
    best.method = flatten::Method::Lscm;
    row.best = run(mesh, best);
    lscmRows.push_back(std::move(row));
  }

  std::printf(
      "\nLSCM (free boundary), L2 (flips) per pin strategy; best = the default (keeps the lowest flip-free L2).\n"
      "libigl LSCM quoted from issue 19, measured on this machine kind (its pins: boundary vertex 0 and the\n"
      "one half-way round the loop).\n\n");
  std::printf("%-34s", "mesh");
  for (const flatten::LscmPins s : strategies) std::printf(" %18s", flatten::lscmPinsName(s));
  std::printf(" | %-30s | %8s | %s\n", "best (pins) s", "libigl", "best/libigl");
  for (const LscmRow& row : lscmRows) {
    std::printf("%-34s", row.name.c_str());
    for (const Run& r : row.runs) {
      char text[40];
      if (r.error.empty()) {
        std::snprintf(text, sizeof text, "%.5g (%zu)", r.l2, r.flips);
      } else {
        std::snprintf(text, sizeof text, "error");
      }
      std::printf(" %18s", text);
    }
    char bestText[64];
    std::snprintf(bestText, sizeof bestText, "%.5g (%zu) %s %.2f", row.best.l2, row.best.flips, row.best.pins.c_str(),
                  row.best.seconds);
    const auto q = kLibigl.find(row.name);
    char quoted[24] = "-", ratio[24] = "-";
    if (q != kLibigl.end()) {
      std::snprintf(quoted, sizeof quoted, "%.4g", q->second.lscmL2);
      std::snprintf(ratio, sizeof ratio, "%.4f", row.best.l2 / q->second.lscmL2);
    }
    std::printf(" | %-30s | %8s | %s\n", bestText, quoted, ratio);
  }
  std::printf(
      "\nOur earlier figures (issue 19, before this change): isometric L2/Linf three_peaks 2.96/12.0, mushroom\n"
      "1.239/1.79, lion-head 3.29/10.1, nefertiti 1.0077/1.27 (all unconverged); LSCM three_peaks 9392 (30 flips),\n"
      "mushroom 2.600, lion-head 5.735, nefertiti 1.0243.\n");
  return 0;
}
