// unfurl compare MESH... [--methods abf,abfpp,lscm,mm,isometric] -o DIR: the seed paper's Tables A.1-A.4
// (L2, L∞, F(M), E(M); meshes as rows, methods as columns) plus time and peak memory, with the
// flattened OBJs, error images and a wireframe view per mesh and method.

#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <sstream>

#include "cli.hpp"
#include "unfurl/core/atomic_file.hpp"
#include "unfurl/core/image.hpp"
#include "unfurl/flatten/error_images.hpp"
#include "unfurl/flatten/flatten.hpp"
#include "unfurl/flatten/metrics.hpp"
#include "unfurl/flatten/metrics_json.hpp"
#include "unfurl/segment/io.hpp"

namespace unfurl::cli {
namespace {

namespace fs = std::filesystem;

struct Cell {
  bool ok = false;
  double l2 = 0, linf = 0, fDeg = 0, e = 0, seconds = 0, rssMb = 0;
  long flips = 0;
  int iterations = 0, converged = 0, fellBack = 0;
  char usedMethod[16] = {0};
  char fallbackReason[400] = {0};
  char metrics[1024] = {0};  // flatten::metricsJson of the flattening
  char error[240] = {0};
};

// The UV mesh's edges drawn black on white, one pixel per voxel, the longer side kept in
// [512, 2048] pixels.
void writeWireframe(const fs::path& path, const segment::Mesh& mesh, const std::vector<Vec2d>& uv) {
  Vec2d lo{INFINITY, INFINITY}, hi{-INFINITY, -INFINITY};
  for (const auto& p : uv) {
    lo = {std::min(lo.x, p.x), std::min(lo.y, p.y)};
    hi = {std::max(hi.x, p.x), std::max(hi.y, p.y)};
  }
  const double extent = std::max(hi.x - lo.x, hi.y - lo.y);
  const double scale = std::clamp(extent, 512.0, 2048.0) / std::max(extent, 1e-12);
  const int w = std::max(1, int(std::ceil((hi.x - lo.x) * scale)) + 1);
  const int h = std::max(1, int(std::ceil((hi.y - lo.y) * scale)) + 1);
  Image8 image(w, h, 1, 255);
  const auto toPixel = [&](Vec2d p) { return Vec2d{(p.x - lo.x) * scale, (hi.y - p.y) * scale}; };
  for (const auto& t : mesh.faces) {
    for (int k = 0; k < 3; ++k) {
      const Vec2d a = toPixel(uv[t[k]]), b = toPixel(uv[t[(k + 1) % 3]]);
      const int steps = std::max(1, int(std::ceil(std::max(std::abs(b.x - a.x), std::abs(b.y - a.y)))));
      for (int s = 0; s <= steps; ++s) {
        const Vec2d p = a + (b - a) * (double(s) / steps);
        const int x = std::clamp(int(p.x), 0, w - 1), y = std::clamp(int(p.y), 0, h - 1);
        image.at(x, y) = 0;
      }
    }
  }
  writePng(path, image);
}

// Flattens in a child process (its own peak RSS; a crash or error stays in its cell) and writes
// the OBJ, the error images and the wireframe into `dir`.
Cell runCell(const segment::Mesh& mesh, flatten::Method method, const fs::path& dir) {
  int fds[2];
  if (pipe(fds) != 0) throw IoError("compare: cannot create a pipe");
  std::fflush(nullptr);
  const pid_t pid = fork();
  if (pid < 0) throw IoError("compare: cannot fork");
  if (pid == 0) {
    close(fds[0]);
    Cell cell;
    try {
      flatten::FlattenOptions options;
      options.method = method;
      const double start = nowSeconds();
      const flatten::FlattenResult r = flatten::flatten(mesh, options);
      cell.seconds = nowSeconds() - start;
      segment::Mesh measured = mesh;
      if (!r.orientedFaces.empty()) measured.faces = r.orientedFaces;
      const flatten::DistortionMetrics m = flatten::computeMetrics(measured, r.map.uv);
      cell.l2 = m.l2;
      cell.linf = m.linf;
      cell.fDeg = m.fDeg;
      cell.e = m.e;
      cell.flips = long(m.flips);
      std::snprintf(cell.metrics, sizeof cell.metrics, "%s", flatten::metricsJson(m).c_str());
      cell.iterations = r.iterations;
      cell.converged = r.converged;
      cell.fellBack = r.fellBack;
      std::snprintf(cell.usedMethod, sizeof cell.usedMethod, "%s", flatten::methodName(r.usedMethod));
      std::snprintf(cell.fallbackReason, sizeof cell.fallbackReason, "%s", r.fallbackReason.c_str());
      fs::create_directories(dir);
      flatten::writeUvObj(dir / "flattened.obj", measured, r.map);
      flatten::writeErrorImages(dir, measured, r.map.uv, m);
      writeWireframe(dir / "wireframe.png", measured, r.map.uv);
      cell.ok = true;
    } catch (const std::exception& e) {
      std::snprintf(cell.error, sizeof cell.error, "%s", e.what());
    }
    const ssize_t written = write(fds[1], &cell, sizeof cell);
    _exit(written == ssize_t(sizeof cell) ? 0 : 2);
  }
  close(fds[1]);
  Cell cell;
  if (read(fds[0], &cell, sizeof cell) != ssize_t(sizeof cell)) {
    std::snprintf(cell.error, sizeof cell.error, "the flattening process died");
  }
  close(fds[0]);
  int status = 0;
  rusage usage{};
  wait4(pid, &status, 0, &usage);
  cell.rssMb = double(usage.ru_maxrss) / 1024.0;
  return cell;
}

std::string number(double v, const char* format = "%.6g") {
  if (std::isinf(v)) return "inf";
  char text[64];
  std::snprintf(text, sizeof text, format, v);
  return text;
}

}  // namespace

int runCompare(const std::vector<std::string>& arguments) {
  Args args("compare", "MESH... [--methods abf,abfpp,lscm,mm,isometric] -o DIR",
            {{"methods", 0, "LIST", "comma-separated methods (default abf,abfpp,lscm,mm,isometric)"}});
  if (!args.parse(arguments, 1, 1000)) return kExitOk;
  if (!args.has("output")) throw UsageError("missing -o DIR");
  const Output out{args.json(), args.quiet()};
  const fs::path dir = args.value("output");
  std::vector<flatten::Method> methods;
  std::stringstream list(args.value("methods", "abf,abfpp,lscm,mm,isometric"));
  for (std::string name; std::getline(list, name, ',');) {
    try {
      methods.push_back(flatten::methodFromName(name));
    } catch (const InvalidInputError& e) {
      throw UsageError(e.what());
    }
  }
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw IoError(fileMessage(dir, "cannot create the output folder: " + ec.message()));

  ProgressBar bar(!args.quiet());
  const Progress progress = bar.progress();
  const auto& meshes = args.positional();
  std::vector<std::vector<Cell>> cells(meshes.size());
  Json report;
  report["methods"] = Json::array();
  for (auto m : methods) report["methods"].push_back(flatten::methodName(m));
  report["meshes"] = Json::array();
  report["warnings"] = Json::array();
  for (std::size_t i = 0; i < meshes.size(); ++i) {
    const fs::path path = meshes[i];
    segment::ReadResult read = segment::readMesh(path);
    for (const auto& w : read.warnings) {
      out.warn(path.string() + ": " + w);
      report["warnings"].push_back(path.string() + ": " + w);
    }
    const segment::Mesh mesh = std::move(read.mesh);
    Json entry{{"path", path.string()}, {"faces", mesh.faceCount()}, {"results", Json::object()}};
    for (std::size_t j = 0; j < methods.size(); ++j) {
      progress.report((double(i) * methods.size() + j) / double(meshes.size() * methods.size()),
                      path.filename().string() + " " + flatten::methodName(methods[j]));
      const fs::path cellDir = dir / path.stem() / flatten::methodName(methods[j]);
      const Cell c = runCell(mesh, methods[j], cellDir);
      cells[i].push_back(c);
      Json r;
      if (c.ok) {
        r = Json::parse(c.metrics);
        r.update(Json{{"iterations", c.iterations},
                      {"converged", bool(c.converged)},
                      {"fallback", c.fellBack ? Json(c.usedMethod) : Json(nullptr)},
                      {"fallback_reason", c.fellBack ? Json(c.fallbackReason) : Json(nullptr)},
                      {"used_method", c.usedMethod},
                      {"seconds", c.seconds},
                      {"peak_rss_mb", c.rssMb},
                      {"output", (cellDir / "flattened.obj").string()}});
      } else {
        r = {{"error", c.error}, {"seconds", nullptr}, {"peak_rss_mb", c.rssMb}};
      }
      entry["results"][flatten::methodName(methods[j])] = r;
    }
    report["meshes"].push_back(entry);
  }
  bar.finish();

  // tables.md and tables.csv: one table per quantity, meshes as rows, methods as columns; a failed
  // method shows "—" and its reason is listed under the table. A cell whose map another method
  // produced (a fallback, a skipped isometric) is marked ‡, one that did not converge †, in the
  // cell itself, with the reason under the table (tables.md) or as a "note" row (tables.csv).
  const auto marks = [](const Cell& c) {
    std::string m;
    if (c.ok && c.fellBack) m += " ‡";
    if (c.ok && !c.converged) m += " †";
    return m;
  };
  const auto markReason = [](const Cell& c) {
    std::string r;
    if (c.ok && c.fellBack) r += std::string("‡ the map is ") + c.usedMethod + "'s: " + c.fallbackReason;
    if (c.ok && !c.converged) {
      r += std::string(r.empty() ? "" : "; ") + "† did not converge (" + std::to_string(c.iterations) + " iterations)";
    }
    return r;
  };
  const auto csvQuote = [](const std::string& text) {
    std::string q = "\"";
    for (char ch : text) q += ch == '"' ? std::string("\"\"") : std::string(1, ch);
    return q + "\"";
  };
  struct Quantity {
    const char* title;
    const char* key;
    double Cell::*field;
    const char* format;
  };
  const Quantity quantities[] = {{"L2 stretch (Table A.1)", "L2", &Cell::l2, "%.6f"},
                                 {"L-infinity stretch (Table A.2)", "Linf", &Cell::linf, "%.5f"},
                                 {"F(M), degrees squared (Table A.3)", "F_deg", &Cell::fDeg, "%.5g"},
                                 {"E(M) area error (Table A.4)", "E", &Cell::e, "%.5g"},
                                 {"time, seconds", "seconds", &Cell::seconds, "%.3f"},
                                 {"peak memory, MiB", "peak_rss_mb", &Cell::rssMb, "%.0f"}};
  std::string md = "# Distortion of flattening methods\n\n", csv = "quantity,mesh", notes;
  for (auto m : methods) csv += std::string(",") + flatten::methodName(m);
  csv += "\n";
  for (const auto& q : quantities) {
    md += std::string("## ") + q.title + "\n\n| mesh |";
    for (auto m : methods) md += std::string(" ") + flatten::methodName(m) + " |";
    md += "\n|---|";
    for (std::size_t j = 0; j < methods.size(); ++j) md += "---|";
    md += "\n";
    std::string reasons, marked;
    for (std::size_t i = 0; i < meshes.size(); ++i) {
      const std::string name = fs::path(meshes[i]).filename().string();
      md += "| " + name + " |";
      csv += std::string(q.key) + "," + name;
      for (std::size_t j = 0; j < methods.size(); ++j) {
        const Cell& c = cells[i][j];
        const bool show = c.ok || q.field == &Cell::rssMb;
        const std::string v = show ? number(c.*(q.field), q.format) : "—";
        const std::string mark = show ? marks(c) : std::string();
        md += " " + v + mark + (c.ok && c.flips > 0 ? " (" + std::to_string(c.flips) + " flips)" : "") + " |";
        csv += "," + (show ? v + mark : std::string());
        if (!c.ok) {
          reasons += "- " + name + ", " + flatten::methodName(methods[j]) + ": " + c.error + "\n";
        } else if (!mark.empty()) {
          marked += "- " + name + ", " + flatten::methodName(methods[j]) + ": " + markReason(c) + "\n";
          if (q.field == &Cell::l2)
            notes += "note," + name + "," + flatten::methodName(methods[j]) + "," + csvQuote(markReason(c)) + "\n";
        }
      }
      md += "\n";
      csv += "\n";
    }
    if (!reasons.empty()) md += "\nFailed (—):\n" + reasons;
    if (!marked.empty()) md += "\nMarked (‡ another method produced the map, † not converged):\n" + marked;
    md += "\n";
  }
  csv += notes;
  writeTextFile(dir / "tables.md", md);
  writeTextFile(dir / "tables.csv", csv);
  writeTextFile(dir / "report.json", report.dump(2) + "\n");
  if (args.json()) {
    report["output"] = dir.string();
    printJson(report);
  } else {
    out.say(md);
    out.say("wrote " + (dir / "tables.md").string() + ", tables.csv, report.json and one folder per mesh and method");
  }
  return kExitOk;
}

}  // namespace unfurl::cli
