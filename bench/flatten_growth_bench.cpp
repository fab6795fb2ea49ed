// How flattening grows with the mesh: the scroll-like sheet of bench_flatten (1.5 turns, 1.5-voxel
// bumps) at 100 k to 10 M faces; ABF++, LSCM and the isometric solver, each in its own child
// process (wall, user and system seconds, peak RSS, L2 / L∞ / flips, converged), and an OBJ
// write + read of the same mesh. Prints a table with the growth exponent between sizes
// (log time / log faces: 1 is linear), writes it as CSV and draws both on log-log axes into a PNG.
//
//   build/bench/bench_flatten_growth [--sizes 1e5,3e5,1e6,3e6,1e7] [--methods abfpp,lscm,isometric,obj]
//                                    [--csv growth.csv] [--plot growth.png] [--blas-threads N] [--stages]
//   build/bench/bench_flatten_growth --replot growth.csv --plot growth.png [--title TEXT]
//
// Memory: the mesh itself is 12 bytes per face + 24 per vertex (printed); the rest of the peak is
// the method's (the factor of its sparse system dominates: bench_flatten prints ABF++'s phases).
// --stages prints when each progress stage of a flattening began (LSCM: assembling, analyzing,
// factorizing, solving). Run it twice, with and without GLIBC_TUNABLES=glibc.malloc.hugetlb=1, to compare the library's
// default allocation with what the unfurl tools use (apps/huge_pages.hpp).

#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include "flatten_bench_support.hpp"
#include "unfurl/core/image.hpp"
#include "unfurl/core/pixel_font.hpp"
#include "unfurl/flatten/flatten.hpp"
#include "unfurl/flatten/metrics.hpp"
#include "unfurl/phantom/sheet.hpp"
#include "unfurl/segment/io.hpp"

using namespace unfurl;

namespace {

struct Row {
  double seconds = 0, userSeconds = 0, systemSeconds = 0, rssMb = 0, l2 = 0, linf = 0;
  long flips = 0;
  int iterations = 0, converged = 0;
  double fileMb = 0;  // obj
  char error[160] = {0};
  char stages[640] = {0};  // --stages: when each progress stage began, seconds from the start
};

double secondsSince(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

/// One measurement in a child process: `method` is a flattening method name or "obj".
Row runIsolated(const segment::Mesh& mesh, const std::string& method, int blasThreads, bool stages) {
  return bench::runInChild<Row>([&](Row& row) {
    if (method == "obj") {
      const std::filesystem::path path =
          std::filesystem::temp_directory_path() / ("unfurl_growth_" + std::to_string(getpid()) + ".obj");
      const auto t0 = std::chrono::steady_clock::now();
      segment::writeObj(path, mesh);
      const segment::Mesh back = segment::readMesh(path).mesh;
      row.seconds = secondsSince(t0);
      row.fileMb = double(std::filesystem::file_size(path)) / 1e6;
      row.converged = back.faceCount() == mesh.faceCount() && back.vertexCount() == mesh.vertexCount();
      std::filesystem::remove(path);
    } else {
      flatten::FlattenOptions options;
      options.method = flatten::methodFromName(method);
      options.blasThreads = blasThreads;
      const auto t0 = std::chrono::steady_clock::now();
      std::string timeline, last;
      if (stages) {
        options.progress = Progress([&](double, std::string_view stage) {
          if (stage != last) {
            last = stage;
            char at[32];
            std::snprintf(at, sizeof at, " %.2f; ", secondsSince(t0));
            timeline += last + at;
          }
          return true;
        });
      }
      const flatten::FlattenResult r = flatten::flatten(mesh, options);
      row.seconds = secondsSince(t0);
      std::snprintf(row.stages, sizeof row.stages, "%s", timeline.c_str());
      row.iterations = r.iterations;
      row.converged = r.converged;
      const flatten::DistortionMetrics m = flatten::computeMetrics(mesh, r.map.uv, {false});
      row.l2 = m.l2;
      row.linf = m.linf;
      row.flips = long(m.flips);
    }
  });
}

std::vector<std::string> split(const std::string& list) {
  std::vector<std::string> out;
  std::stringstream ss(list);
  for (std::string item; std::getline(ss, item, ',');) {
    if (!item.empty()) out.push_back(item);
  }
  return out;
}

// ---- the plot: two log-log panels (seconds, peak RSS MB against faces), one line per method ----

struct Rgb {
  std::uint8_t r, g, b;
};
constexpr Rgb kColours[] = {{31, 119, 180}, {214, 39, 40}, {44, 160, 44}, {148, 103, 189}, {255, 127, 14}};

void dot(Image8& img, int x, int y, Rgb c) {
  if (x < 0 || y < 0 || x >= img.width() || y >= img.height()) return;
  img.at(x, y, 0) = c.r;
  img.at(x, y, 1) = c.g;
  img.at(x, y, 2) = c.b;
}

void line(Image8& img, double x0, double y0, double x1, double y1, Rgb c, int width) {
  const int steps = int(std::max(std::abs(x1 - x0), std::abs(y1 - y0))) + 1;
  for (int i = 0; i <= steps; ++i) {
    const double t = double(i) / steps;
    const int x = int(std::lround(x0 + t * (x1 - x0))), y = int(std::lround(y0 + t * (y1 - y0)));
    for (int dy = -width / 2; dy <= width / 2; ++dy) {
      for (int dx = -width / 2; dx <= width / 2; ++dx) dot(img, x + dx, y + dy, c);
    }
  }
}

void text(Image8& img, int x, int y, const std::string& s, Rgb c, int scale = 2) {
  for (const char ch : s) {
    for (int row = 0; row < kFontRows; ++row) {
      for (int col = 0; col < kFontColumns; ++col) {
        if (!glyphDot(ch, col, row)) continue;
        for (int dy = 0; dy < scale; ++dy) {
          for (int dx = 0; dx < scale; ++dx) dot(img, x + col * scale + dx, y + row * scale + dy, c);
        }
      }
    }
    x += (kFontColumns + 1) * scale;
  }
}

std::string upper(std::string s) {
  for (char& c : s) c = char(std::toupper(static_cast<unsigned char>(c)));
  return s;
}

/// Decade label: 1e5, 1e6 ... (the font has 'e').
std::string decade(int exponent) { return "1e" + std::to_string(exponent); }

void panel(Image8& img, int left, int top, int width, int height, const std::string& title,
           const std::vector<double>& faces, const std::vector<std::string>& methods,
           const std::vector<std::vector<double>>& values) {
  const Rgb axis{60, 60, 60}, grid{225, 225, 225};
  double lo = 1e300, hi = 0;
  for (const auto& series : values) {
    for (const double v : series) {
      if (v > 0) lo = std::min(lo, v), hi = std::max(hi, v);
    }
  }
  if (!(hi > 0)) return;
  const int yLo = int(std::floor(std::log10(lo))), yHi = int(std::ceil(std::log10(hi)));
  const int xLo = int(std::floor(std::log10(faces.front()) + 0.01)),
            xHi = int(std::ceil(std::log10(faces.back()) - 0.01));
  const auto px = [&](double f) { return left + (std::log10(f) - xLo) / std::max(1, xHi - xLo) * width; };
  const auto py = [&](double v) { return top + height - (std::log10(v) - yLo) / std::max(1, yHi - yLo) * height; };
  for (int e = xLo; e <= xHi; ++e) {
    line(img, px(std::pow(10.0, e)), top, px(std::pow(10.0, e)), top + height, grid, 1);
    text(img, int(px(std::pow(10.0, e))) - 12, top + height + 8, decade(e), axis);
  }
  for (int e = yLo; e <= yHi; ++e) {
    line(img, left, py(std::pow(10.0, e)), left + width, py(std::pow(10.0, e)), grid, 1);
    text(img, left - 50, int(py(std::pow(10.0, e))) - 7, decade(e), axis);
  }
  // A slope-1 guide (linear growth) through the first method's first point.
  if (!values.empty() && !values[0].empty() && values[0][0] > 0) {
    const double v0 = values[0][0], f0 = faces.front(), f1 = faces.back();
    line(img, px(f0), py(v0), px(f1), py(v0 * f1 / f0), {170, 170, 170}, 1);
  }
  line(img, left, top + height, left + width, top + height, axis, 1);
  line(img, left, top, left, top + height, axis, 1);
  text(img, left, top - 26, upper(title), axis);
  text(img, left + width / 2 - 30, top + height + 30, "FACES", axis);
  for (std::size_t m = 0; m < methods.size(); ++m) {
    const Rgb c = kColours[m % 5];
    for (std::size_t i = 0; i + 1 < faces.size(); ++i) {
      if (values[m][i] > 0 && values[m][i + 1] > 0) {
        line(img, px(faces[i]), py(values[m][i]), px(faces[i + 1]), py(values[m][i + 1]), c, 3);
      }
    }
    for (std::size_t i = 0; i < faces.size(); ++i) {
      if (values[m][i] > 0) line(img, px(faces[i]) - 3, py(values[m][i]), px(faces[i]) + 3, py(values[m][i]), c, 7);
    }
  }
}

void plot(const std::filesystem::path& path, const std::vector<double>& faces, const std::vector<std::string>& methods,
          const std::vector<std::vector<Row>>& rows, const std::string& title) {
  const int width = 1200, height = 590;
  Image8 img(width, height, 3, 255);
  std::vector<std::vector<double>> seconds(methods.size()), memory(methods.size());
  for (std::size_t m = 0; m < methods.size(); ++m) {
    for (const Row& r : rows[m]) {
      seconds[m].push_back(r.error[0] ? 0.0 : r.seconds);
      memory[m].push_back(r.error[0] ? 0.0 : r.rssMb);
    }
  }
  text(img, 90, 8, upper(title), {60, 60, 60});
  panel(img, 90, 60, 440, 380, "seconds", faces, methods, seconds);
  panel(img, 690, 60, 440, 380, "peak rss mb", faces, methods, memory);
  for (std::size_t m = 0; m < methods.size(); ++m) {
    const int x = 90 + int(m) * 220;
    line(img, x, 520, x + 30, 520, kColours[m % 5], 3);
    text(img, x + 40, 513,
         upper(methods[m] == "abfpp" ? "abf++"
               : methods[m] == "obj" ? "obj write+read"
                                     : methods[m]),
         {60, 60, 60});
  }
  text(img, 90, 556, "GREY: LINEAR GROWTH FROM THE FIRST POINT", {140, 140, 140});
  writePng(path, img);
}

/// --replot CSV --plot PNG [--title T]: the plot of an earlier run's CSV (no measurement).
int replotCsv(const std::string& csv, const std::string& png, const std::string& title) {
  std::FILE* f = std::fopen(csv.c_str(), "r");
  if (!f || png.empty()) {
    std::fprintf(stderr, "bench_flatten_growth: --replot needs a readable CSV and --plot FILE.png\n");
    if (f) std::fclose(f);
    return 2;
  }
  std::vector<double> faces;
  std::vector<std::string> methods;
  std::vector<std::vector<Row>> rows;
  char line[1024];
  bool header = true;
  while (std::fgets(line, sizeof line, f)) {
    if (header) {
      header = false;
      continue;
    }
    const std::vector<std::string> cell = split(line);
    if (cell.size() < 6) continue;
    const double n = std::atof(cell[0].c_str());
    if (std::find(faces.begin(), faces.end(), n) == faces.end()) faces.push_back(n);
    auto m = std::find(methods.begin(), methods.end(), cell[1]);
    if (m == methods.end()) {
      methods.push_back(cell[1]);
      rows.emplace_back();
      m = methods.end() - 1;
    }
    Row r;
    r.seconds = std::atof(cell[2].c_str());
    r.rssMb = std::atof(cell[5].c_str());
    rows[std::size_t(m - methods.begin())].push_back(r);
  }
  std::fclose(f);
  std::sort(faces.begin(), faces.end());
  plot(png, faces, methods, rows, title);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::string sizeList = "1e5,3e5,1e6,3e6,1e7", methodList = "abfpp,lscm,isometric,obj", csvPath, plotPath, replot,
              title;
  int blasThreads = 0;
  bool stages = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--stages") {
      stages = true;
      continue;
    }
    if (a == "-h" || a == "--help") {
      std::printf(
          "usage: bench_flatten_growth [--sizes LIST] [--methods LIST] [--csv FILE] [--plot FILE.png] "
          "[--blas-threads N] [--stages]\n"
          "       bench_flatten_growth --replot FILE.csv --plot FILE.png [--title TEXT]\n");
      return 0;
    }
    if (i + 1 >= argc) {
      std::fprintf(stderr, "bench_flatten_growth: %s needs a value\n", a.c_str());
      return 2;
    }
    const std::string v = argv[++i];
    if (a == "--sizes")
      sizeList = v;
    else if (a == "--methods")
      methodList = v;
    else if (a == "--csv")
      csvPath = v;
    else if (a == "--plot")
      plotPath = v;
    else if (a == "--blas-threads")
      blasThreads = std::atoi(v.c_str());
    else if (a == "--replot")
      replot = v;
    else if (a == "--title")
      title = v;
    else {
      std::fprintf(stderr, "bench_flatten_growth: unknown option %s\n", a.c_str());
      return 2;
    }
  }
  if (!replot.empty()) return replotCsv(replot, plotPath, title);
  const std::vector<std::string> methods = split(methodList);
  std::vector<double> faces;
  std::vector<std::vector<Row>> rows(methods.size());
  const char* tunables = std::getenv("GLIBC_TUNABLES");
  std::printf(
      "The bumpy scroll sheet (1.5 turns); each run in its own process, one at a time. Growth: the\n"
      "exponent k of time ~ faces^k (and RSS) from the previous size; 1 = linear.\n"
      "Large allocations: %s (the unfurl tools set glibc.malloc.hugetlb=1 for themselves; run\n"
      "with GLIBC_TUNABLES=glibc.malloc.hugetlb=1 to measure what they get).\n\n",
      tunables && std::strstr(tunables, "glibc.malloc.hugetlb=1") ? "transparent huge pages (GLIBC_TUNABLES)"
                                                                  : "glibc's default (4 KiB pages)");
  std::printf("%10s %9s %-10s %9s %8s %7s %9s %6s %6s %10s %9s %6s %5s %s\n", "faces", "mesh MB", "method", "seconds",
              "user s", "sys s", "RSS MB", "k(t)", "k(RSS)", "L2", "Linf", "flips", "iter", "");
  for (const std::string& s : split(sizeList)) {
    const segment::Mesh mesh = bench::bumpySheet(std::atof(s.c_str()));
    faces.push_back(double(mesh.faceCount()));
    const double meshMb = (12.0 * double(mesh.faceCount()) + 24.0 * double(mesh.vertexCount())) / 1e6;
    for (std::size_t m = 0; m < methods.size(); ++m) {
      const Row r = runIsolated(mesh, methods[m], blasThreads, stages);
      rows[m].push_back(r);
      if (r.error[0]) {
        std::printf("%10zu %9.0f %-10s failed: %s\n", mesh.faceCount(), meshMb, methods[m].c_str(), r.error);
        continue;
      }
      char kt[16] = "-", km[16] = "-";
      if (rows[m].size() > 1 && !rows[m][rows[m].size() - 2].error[0]) {
        const Row& p = rows[m][rows[m].size() - 2];
        const double df = std::log(faces.back() / faces[faces.size() - 2]);
        std::snprintf(kt, sizeof kt, "%.2f", std::log(r.seconds / p.seconds) / df);
        std::snprintf(km, sizeof km, "%.2f", std::log(r.rssMb / p.rssMb) / df);
      }
      if (methods[m] == "obj") {
        std::printf("%10zu %9.0f %-10s %9.2f %8.2f %7.2f %9.0f %6s %6s  %.0f MB file, %s\n", mesh.faceCount(), meshMb,
                    "obj w+r", r.seconds, r.userSeconds, r.systemSeconds, r.rssMb, kt, km, r.fileMb,
                    r.converged ? "read back whole" : "READ BACK DIFFERS");
      } else {
        std::printf("%10zu %9.0f %-10s %9.2f %8.2f %7.2f %9.0f %6s %6s %10.6f %9.4f %6ld %5d %s\n", mesh.faceCount(),
                    meshMb, methods[m].c_str(), r.seconds, r.userSeconds, r.systemSeconds, r.rssMb, kt, km, r.l2,
                    r.linf, r.flips, r.iterations, r.converged ? "" : "(not converged)");
        if (r.stages[0]) std::printf("%10s stages (seconds from the start): %s%.2f end\n", "", r.stages, r.seconds);
      }
      std::fflush(stdout);
    }
  }
  if (!csvPath.empty()) {
    FILE* f = std::fopen(csvPath.c_str(), "w");
    if (!f) {
      std::fprintf(stderr, "bench_flatten_growth: cannot write %s\n", csvPath.c_str());
      return 4;
    }
    std::fprintf(
        f, "faces,method,seconds,user_seconds,system_seconds,peak_rss_mb,l2,linf,flips,iterations,converged,error\n");
    for (std::size_t m = 0; m < methods.size(); ++m) {
      for (std::size_t i = 0; i < rows[m].size(); ++i) {
        const Row& r = rows[m][i];
        std::fprintf(f, "%.0f,%s,%.3f,%.3f,%.3f,%.1f,%.8f,%.6f,%ld,%d,%d,\"%s\"\n", faces[i], methods[m].c_str(),
                     r.seconds, r.userSeconds, r.systemSeconds, r.rssMb, r.l2, r.linf, r.flips, r.iterations,
                     r.converged, r.error);
      }
    }
    std::fclose(f);
  }
  if (!plotPath.empty()) {
    const bool huge = tunables && std::strstr(tunables, "glibc.malloc.hugetlb=1");
    plot(plotPath, faces, methods, rows,
         std::string("bumpy scroll sheet, 2 cores; large allocations: ") + (huge ? "huge pages" : "4 kib pages"));
  }
  return 0;
}
