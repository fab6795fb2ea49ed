// Render throughput and memory on the phantom. The segment's ground-truth sheet coordinates serve as
// its flattening, at `scale` output pixels per voxel.
//
// Throughput: composite (max) over 65 trilinear samples per pixel (±32 voxels, step 1) on 1 and 2
// threads, beside the raw sampler limit (one Sampler's samples/s on the same lines ÷ 65). The
// host's speed drifts, so every repeat measures the limit, 1 thread and 2 threads in turn and the
// table shows medians; "of limit" compares each repeat with its own limit measurement.
//
//   build/bench/bench_render [scale=4] [repeats=5]
//
// Memory: peak RSS of a child process rendering the same segment into a tiled TIFF of about N
// megapixels (the scale chosen to give N), for each N, beside the first one's.
//
//   build/bench/bench_render memory [Mpx...=10 100]

#include <sys/wait.h>
#include <tbb/global_control.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "bench_support.hpp"
#include "unfurl/phantom/phantom_volume.hpp"
#include "unfurl/phantom/sheet.hpp"
#include "unfurl/texture/render.hpp"

using namespace unfurl;
using unfurl::bench::now;
using unfurl::bench::peakRssMb;

namespace {

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

struct Setup {
  phantom::PhantomVolume phantom;
  phantom::PhantomSegment seg;
  flatten::UvMap map;
};

Setup makeSetup() {
  phantom::PhantomVolumeParams params;
  const double extent = params.sheet.outerRadius + params.sheet.waviness + 20.0;
  params.sheet.center = {extent, extent, 8.0};
  Setup s{phantom::makePhantomVolume(params), {}, {}};
  const phantom::SpiralSheet sheet(params.sheet);
  s.seg = phantom::makePhantomSegments(sheet)[2];
  s.map.uv = s.seg.sheetCoords;
  s.map.min = {s.seg.s0, s.seg.h0};
  s.map.max = {s.seg.s1, s.seg.h1};
  return s;
}

// The sampler limit: the render's samples through one Sampler, without rasterizing or filtering.
struct Lines {
  std::vector<Vec3d> points, normals;
};
Lines renderLines(const Setup& s, double scale) {
  Lines l;
  const texture::RasterGrid grid = texture::makeRasterGrid(s.map, scale, 256);
  const texture::UvRasterizer raster(s.seg.mesh, s.map, grid);
  texture::TileGeometry g;
  for (int ty = 0; ty < grid.tilesY(); ++ty) {
    for (int tx = 0; tx < grid.tilesX(); ++tx) {
      raster.rasterizeTile(tx, ty, g);
      for (std::size_t i = 0; i < g.face.size(); ++i) {
        if (g.face[i] < 0) continue;
        l.points.push_back(g.point[i]);
        l.normals.push_back(g.normal[i]);
      }
    }
  }
  return l;
}

int throughput(double scale, int repeats) {
  const Setup s = makeSetup();
  texture::RenderOptions options;
  options.radius = 32.0;  // 65 samples
  options.scale = scale;
  std::printf("phantom segment %s, %.0f x %.0f voxels at scale %.1f, composite max, 65 trilinear samples/px\n",
              s.seg.name.c_str(), s.seg.s1 - s.seg.s0, s.seg.h1 - s.seg.h0, scale);
  const Lines lines = renderLines(s, scale);
  volume::Sampler sampler = s.phantom.volume.sampler();
  std::vector<float> line(65);
  double checksum = 0.0, mpx = 0.0;
  std::vector<double> limit, rate[2], ofLimit[2];
  for (int r = 0; r < repeats; ++r) {
    const double t0 = now();
    for (std::size_t i = 0; i < lines.points.size(); ++i) {
      sampler.sampleLine(lines.points[i] - lines.normals[i] * 32.0, lines.normals[i], 65, line.data());
      checksum += line[32];
    }
    limit.push_back(double(lines.points.size()) / (now() - t0) / 1e6);
    for (int t = 0; t < 2; ++t) {
      tbb::global_control control(tbb::global_control::max_allowed_parallelism, std::size_t(t + 1));
      const texture::RenderResult res =
          texture::renderTiles(s.phantom.volume, s.seg.mesh, s.map, options, [](const texture::RenderedTile&) {});
      mpx = double(res.grid.width) * double(res.grid.height) / 1e6;
      rate[t].push_back(mpx / res.seconds);
      ofLimit[t].push_back(rate[t].back() / (limit.back() * (t + 1)));
    }
  }
  std::printf("sampler limit (1 thread): median %.3f Mpx/s = %.1f M samples/s, range %.3f-%.3f (checksum %.0f)\n",
              median(limit), median(limit) * 65.0, *std::min_element(limit.begin(), limit.end()),
              *std::max_element(limit.begin(), limit.end()), checksum);
  std::printf("%8s %8s %12s %12s %16s\n", "threads", "Mpx", "Mpx/s", "range", "of limit x T");
  for (int t = 0; t < 2; ++t) {
    std::printf("%8d %8.2f %12.3f %5.2f-%-6.2f %15.0f%%\n", t + 1, mpx, median(rate[t]),
                *std::min_element(rate[t].begin(), rate[t].end()), *std::max_element(rate[t].begin(), rate[t].end()),
                100.0 * median(ofLimit[t]));
  }
  return 0;
}

// One child's job: render about `megapixels` into a TIFF in `dir` and print "<Mpx> <peak RSS MB>
// <RSS before rendering MB> <seconds>".
int memoryChild(double megapixels, const std::filesystem::path& dir) {
  const Setup s = makeSetup();
  const double before = peakRssMb();
  texture::RenderOptions options;
  options.radius = 4.0;  // memory does not depend on the samples per pixel
  options.scale = std::sqrt(megapixels * 1e6 / ((s.seg.s1 - s.seg.s0) * (s.seg.h1 - s.seg.h0)));
  const texture::RenderResult r =
      texture::renderToImage(s.phantom.volume, s.seg.mesh, s.map, options, dir / "render.tif");
  std::printf("%.1f %.1f %.1f %.2f\n", double(r.grid.width) * double(r.grid.height) / 1e6, peakRssMb(), before,
              r.seconds);
  std::filesystem::remove(dir / "render.tif");
  return 0;
}

int memory(const char* self, std::vector<double> sizes) {
  if (sizes.empty()) sizes = {10.0, 100.0};
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("unfurl-bench-" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  std::printf("peak RSS of a child process rendering the phantom segment into a tiled uint16 TIFF (composite, r 4)\n");
  std::printf("%10s %14s %18s %12s %20s\n", "Mpx", "peak RSS MB", "before render MB", "seconds", "vs first (MB)");
  double first = -1.0;
  for (double mpx : sizes) {
    const std::string command = std::string(self) + " memory-child " + std::to_string(mpx) + " " + dir.string();
    FILE* pipe = popen(command.c_str(), "r");
    double got = 0, rss = 0, before = 0, seconds = 0;
    const int n = pipe ? std::fscanf(pipe, "%lf %lf %lf %lf", &got, &rss, &before, &seconds) : 0;
    if (pipe) pclose(pipe);
    if (n != 4) {
      std::fprintf(stderr, "child for %.1f Mpx failed\n", mpx);
      return 1;
    }
    if (first < 0) first = rss;
    std::printf("%10.1f %14.1f %18.1f %12.2f %20.1f\n", got, rss, before, seconds, rss - first);
  }
  std::filesystem::remove_all(dir);
  return 0;
}
}  // namespace

int main(int argc, char** argv) {
  const std::string mode = argc > 1 ? argv[1] : "";
  if (mode == "memory-child" && argc == 4) return memoryChild(std::atof(argv[2]), argv[3]);
  if (mode == "memory") {
    std::vector<double> sizes;
    for (int i = 2; i < argc; ++i) sizes.push_back(std::atof(argv[i]));
    return memory(argv[0], sizes);
  }
  return throughput(argc > 1 ? std::atof(argv[1]) : 4.0, argc > 2 ? std::max(1, std::atoi(argv[2])) : 5);
}
