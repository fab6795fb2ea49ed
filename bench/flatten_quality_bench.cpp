// Flattening quality on every shared disk mesh (../shared/data/meshes/disk): the isometric solver
// (SLIM from an automatic flip-free start) beside the earlier one (ABF++ start, constant-proxy
// descent), and free-boundary LSCM per pin strategy, beside libigl's figures quoted from issue 19
// (measured on this machine kind; libigl is not installed here). Metrics: Sander L2 / L∞ stretch,
// area-normalized (flatten/src/metrics.cpp).
//
// With --sheet FACES, the scroll-like sheet of bench_flatten (1.5 turns, 1.5-voxel bumps) of about
// that many faces is measured too (the scroll-sheet figures are at 250 k and 1 M faces).
// With --lscm-only 1 the isometric table is skipped. The LSCM table has one row per mesh and pin
// choice (the spectral map among them, and Best with and without its spectral candidate).
//
//   build/bench/bench_flatten_quality [--shared DIR] [--only NAME_SUBSTRING] [--sheet FACES] [--lscm-only 1]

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

#include "flatten_bench_support.hpp"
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
  int iterations = 0, newtonSteps = 0;
  std::string start, solver, stop, pins, error;
  flatten::LscmSpectralSolve spectral;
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
    r.newtonSteps = f.isometricNewtonSteps;
    r.start = f.isometricStart;
    r.solver = f.isometricSolver;
    r.stop = f.isometricStop;
    r.pins = f.lscmPins;
    r.spectral = f.lscmSpectral;
  } catch (const std::exception& e) {
    r.error = e.what();
  }
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  std::filesystem::path shared = "../shared/data";
  std::string only;
  double sheetFaces = 0.0;
  bool lscmOnly = false;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--lscm-only")) lscmOnly = std::atoi(argv[i + 1]) != 0;
    if (!std::strcmp(argv[i], "--shared")) shared = argv[i + 1];
    if (!std::strcmp(argv[i], "--only")) only = argv[i + 1];
    if (!std::strcmp(argv[i], "--sheet")) sheetFaces = std::atof(argv[i + 1]);
  }
  const auto dir = shared / "meshes" / "disk";
  std::vector<std::filesystem::path> files;
  if (std::filesystem::is_directory(dir)) {
    for (const auto& e : std::filesystem::directory_iterator(dir)) files.push_back(e.path());
    std::sort(files.begin(), files.end());
  } else {
    std::printf("%s not found: no shared meshes measured\n", dir.c_str());
    if (sheetFaces <= 0.0) return 0;
  }
  if (sheetFaces > 0.0) files.push_back("sheet");

  const flatten::LscmPins strategies[] = {flatten::LscmPins::Farthest3d,   flatten::LscmPins::Geodesic,
                                          flatten::LscmPins::ArcHalfway,   flatten::LscmPins::ArcHalfwayOther,
                                          flatten::LscmPins::CountHalfway, flatten::LscmPins::Rotated,
                                          flatten::LscmPins::Spectral};
  if (!lscmOnly)
    std::printf(
        "Isometric (symmetric Dirichlet). old = ABF++ start + constant-proxy descent (the earlier default);\n"
        "new = automatic flip-free start + SLIM (refactored every 4th iteration), projected Newton steps in its slow\n"
        "tail (the constant proxy, marked, only above slimMaxFaces). libigl SLIM: 20 "
        "iterations, harmonic start, quoted from issue 19,\n"
        "measured on this machine kind.\n\n");
  if (!lscmOnly)
    std::printf("%-34s %7s | %-28s | %-47s | %-14s | %s\n", "mesh", "faces", "old L2 / Linf flips s conv",
                "new L2 / Linf flips s conv iters/newton start", "libigl L2/Linf", "new/libigl L2, Linf");
  struct LscmRow {
    std::string name;
    std::size_t faces = 0;
    std::vector<Run> runs;
    Run best, bestWithoutSpectral;
  };
  std::vector<LscmRow> lscmRows;
  for (const auto& path : files) {
    const std::string name = path.filename().string();
    if (!only.empty() && name.find(only) == std::string::npos) continue;
    segment::Mesh mesh;
    try {
      mesh = path == "sheet" ? bench::bumpySheet(sheetFaces) : segment::readMesh(path).mesh;
    } catch (const std::exception& e) {
      std::printf("%-34s read failed: %s\n", name.c_str(), e.what());
      continue;
    }
    if (!lscmOnly) {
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
        std::snprintf(newText, sizeof newText, "%.6f / %.3f %zu %.2f %s %d/%d %s%s", n.l2, n.linf, n.flips, n.seconds,
                      n.converged ? "y" : "n", n.iterations, n.newtonSteps, n.start.c_str(),
                      n.solver == "constant-proxy" ? " (constant-proxy)" : "");
      } else {
        std::snprintf(newText, sizeof newText, "error: %.80s", n.error.c_str());
      }
      const auto q = kLibigl.find(name);
      if (q != kLibigl.end()) {
        std::snprintf(quoted, sizeof quoted, "%.4f / %.2f", q->second.slimL2, q->second.slimLinf);
        if (n.error.empty())
          std::snprintf(ratio, sizeof ratio, "%.3f, %.3f", n.l2 / q->second.slimL2, n.linf / q->second.slimLinf);
      }
      std::printf("%-34s %7zu | %-28s | %-47s | %-14s | %s\n", name.c_str(), mesh.faceCount(), oldText, newText, quoted,
                  ratio);
      std::fflush(stdout);
    }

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
    best.lscm.bestTriesSpectral = false;
    row.bestWithoutSpectral = run(mesh, best);
    row.faces = mesh.faceCount();
    lscmRows.push_back(std::move(row));
  }

  std::printf(
      "\nLSCM (free boundary) per pin choice: area-normalized Sander L2 / Linf, flipped faces, seconds of\n"
      "flatten() (incl. normalization); spectral: inverse-iteration steps and whether they converged. best =\n"
      "the default (every candidate incl. spectral, the lowest flip-free L2 kept; above 50 k faces the first\n"
      "three pin pairs + spectral), best-pairs = best without the spectral candidate. libigl LSCM quoted from\n"
      "issue 19 (its pins: boundary vertex 0 and the one half-way round the loop).\n\n");
  std::printf("%-34s %7s %-18s %12s %10s %6s %8s  %s\n", "mesh", "faces", "choice", "L2", "Linf", "flips", "s",
              "notes");
  const auto print = [](const std::string& mesh, std::size_t faces, const std::string& choice, const Run& r,
                        const std::string& extra) {
    if (!r.error.empty()) {
      std::printf("%-34s %7zu %-18s error: %.80s\n", mesh.c_str(), faces, choice.c_str(), r.error.c_str());
      return;
    }
    std::string notes = extra;
    if (r.spectral.ran) {
      char text[80];
      std::snprintf(text, sizeof text, "%sspectral %d it %s", notes.empty() ? "" : "; ", r.spectral.iterations,
                    r.spectral.converged ? "conv" : "NOT conv");
      notes += text;
    }
    std::printf("%-34s %7zu %-18s %12.6g %10.5g %6zu %8.2f  %s\n", mesh.c_str(), faces, choice.c_str(), r.l2, r.linf,
                r.flips, r.seconds, notes.c_str());
  };
  for (const LscmRow& row : lscmRows) {
    for (std::size_t k = 0; k < row.runs.size(); ++k)
      print(row.name, row.faces, flatten::lscmPinsName(strategies[k]), row.runs[k], "");
    const auto q = kLibigl.find(row.name);
    char extra[96];
    std::snprintf(extra, sizeof extra, "kept %s", row.best.pins.c_str());
    std::string bestExtra = extra;
    if (q != kLibigl.end() && row.best.error.empty()) {
      std::snprintf(extra, sizeof extra, "; libigl %.4g, ratio %.4f", q->second.lscmL2, row.best.l2 / q->second.lscmL2);
      bestExtra += extra;
    }
    print(row.name, row.faces, "best", row.best, bestExtra);
    print(row.name, row.faces, "best-pairs", row.bestWithoutSpectral, "kept " + row.bestWithoutSpectral.pins);
    if (row.best.error.empty() && row.bestWithoutSpectral.error.empty() && row.bestWithoutSpectral.seconds > 0.0) {
      std::printf("%-34s %7s %-18s time best / best-pairs = %.2f\n", "", "", "",
                  row.best.seconds / row.bestWithoutSpectral.seconds);
    }
    std::fflush(stdout);
  }
  std::printf(
      "\nOur earlier figures (issue 19, before this change): isometric L2/Linf three_peaks 2.96/12.0, mushroom\n"
      "1.239/1.79, lion-head 3.29/10.1, nefertiti 1.0077/1.27 (all unconverged); LSCM three_peaks 9392 (30 flips),\n"
      "mushroom 2.600, lion-head 5.735, nefertiti 1.0243.\n");
  return 0;
}
